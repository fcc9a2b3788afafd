"""Baselines, benchmarks, studies, figures and reports comparing the estimators."""
