"""The OCP's registry record (joins through the ``baroinv.methods`` entry point). Importing
this module imports nothing heavy: the solver loads when the method first runs."""

from baroinv.baroreflex.estimators.registry import Method

OCP = Method("ocp", "baroinv.inverse_ocp.solve:estimate", "baroinv.inverse_ocp.problem:OCPConfig",
             "ocp", "joint state-input recovery, IPOPT over collocation points, hard C_LI/A_stab")
