"""Benchmark scripts, one per question, each run as ``python -m baroinv.comparisons.bench.NAME``.
Scripts only: nothing in the library imports them."""
