"""The model: parameters and units, the equations (numpy / CasADi / torch), simulation, the
algebraic left-inverse with its conditions C_LI and A_stab, and the stability constant."""
