"""Benchmarks: ``python -m core.bench {planner,constraints,execution} [--json]``.

Speed is measured here (medians of several runs), never asserted in tests.
"""
