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
PIISNE_PER_RECORDING = Method(
    "piisne_per_recording", "baroinv.neural.per_recording:estimate",
    "baroinv.neural.per_recording:PerRecordingConfig", "piisne_per_recording",
    "the paper's protocol: a PIISNE trained within each recording on its first half, then "
    "applied to all of it (comparisons score the second half)")
PIISNE_NO_LI = Method(
    "piisne_no_li", "baroinv.neural.per_recording:estimate_without_li",
    "baroinv.neural.per_recording:PerRecordingConfig", "piisne_no_li",
    "piisne_per_recording trained without the left-invertibility loss L_ID (the ablation)")
