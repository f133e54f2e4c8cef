"""taskrelax studio: plan co-safe LTL tasks and watch the Jaco execute them, in the browser (viser).

``python -m studio`` (or ``taskrelax-studio``) starts the server; see :mod:`studio.__main__`.
Modules: :mod:`studio.app` (state, callbacks, stream loop), :mod:`studio.panels` (GUI layout),
:mod:`studio.scene_view` / :mod:`studio.robot_view` / :mod:`studio.primitives` (3D view),
:mod:`studio.automaton_view` (automaton as SVG), :mod:`studio.plots` (live uPlot charts),
:mod:`studio.planning` (planner thread), :mod:`studio.execution` / :mod:`studio.sim_runner`
(MuJoCo run thread over ``core.execution.executor``), :mod:`studio.run_state` (Run/Pause/Step/Reset state
machine), :mod:`studio.measure` (in-browser frame rate and planning latency).
``studio`` imports ``core`` and ``scenes`` only; nothing imports ``studio``.
"""
