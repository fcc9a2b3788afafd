"""Physics core of baroinv: the Ottesen baroreflex model without delay and its left-inverse.

Units: time in seconds. Inside the model H is in beats per second; every file and
user-facing number is in bpm and mmHg (see :mod:`baroinv.baroreflex.model.units`).
"""

from baroinv.baroreflex.model.parameters import Parameters

__all__ = ["Parameters"]
