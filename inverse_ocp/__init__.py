"""Joint state-input recovery as an IPOPT nonlinear program over collocation points.

    problem.py        what is solved: objective, constraints, bounds (OCPConfig)
    transcription.py  how: direct collocation of the model on the recording's grid (CasADi)
    solve.py          per-recording solve: checks, warm start, windows, the Estimate
    diagnostics.py    why data cannot be explained, in time ranges a user can act on
"""
