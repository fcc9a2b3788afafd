"""The neural estimators' registry records (they join through the ``baroinv.methods`` entry
points). Importing this module imports nothing heavy: PyTorch loads when a method runs."""

from baroinv.baroreflex.estimators.registry import Method

PIISNE = Method("piisne", "baroinv.neural.solve:estimate", "baroinv.neural.solve:PIISNESolveConfig",
                "piisne", "physics-informed neural estimator: the shipped amortized network, "
                "or --weights (either kind)", (("weights", "weights"),))
PIISNE_AMORTIZED = Method(
    "piisne_amortized", "baroinv.neural.solve:estimate_amortized",
    "baroinv.neural.solve:PIISNESolveConfig", "piisne_amortized",
    "amortized PIISNE (windowed network trained on simulations, parameters as inputs), the "
    "shipped weights unless [piisne_amortized] weights", (("weights", "weights"),))
