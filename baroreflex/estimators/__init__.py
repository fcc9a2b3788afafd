"""Estimators: the result record (Estimate, Status, Flag), the registry, the classical
estimators (static, algebraic, wiener, smo, ukf) and the tuning they share (preprocessing,
noise, adaptive choices, bands, scoring)."""
