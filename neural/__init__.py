"""PIISNE: the paper's physics-informed input-state neural estimator (sections VI, VIII.A).

    network.py     the MLP [2, 10, 25, 40, 20, 10, 3] with GELU and its output scalings
    inputs.py      (t_norm, h_norm) and dh_norm/dt from a recording, normalisation constants
    losses.py      L_data, L_dyn (total derivatives), L_INQ, L_sat, L_degen, L_P, std term
    train.py       the paper's protocol and the default Adam -> L-BFGS recipe; fit()
    checkpoint.py  one file: weights, normalisation, parameters, config, history
    estimator.py   PIISNE: fit(recordings) -> self, estimate(recording) -> Estimate
"""
