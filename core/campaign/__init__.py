"""Campaigns: the whole loop (plan with Spot, execute in MuJoCo) on many randomized scenes.

``python -m core.campaign --scene assistive --runs N --seed S --out DIR [options]`` (see
:mod:`core.campaign.__main__`). A run is fixed by (scene, seed, index):

* :mod:`~core.campaign.variants` - region centres jittered, placement shuffled, region shape;
* :mod:`~core.campaign.tasks` - formulas of a tasks file, or random satisfiable co-safe formulas;
* :mod:`~core.campaign.spec` - the campaign's options and the set-up of run ``index``;
* :mod:`~core.campaign.runner` - one run through :func:`core.run.run` into a results row;
* :mod:`~core.campaign.engines` - local worker processes or a Ray cluster;
* :mod:`~core.campaign.results`, :mod:`~core.campaign.campaign` - the directory, resuming, ``--only``;
* :mod:`~core.campaign.summary`, :mod:`~core.campaign.plots`, :mod:`~core.campaign.progress` - the report.
"""
