"""baroinv: reconstruct arterial pressure and the baroreflex set-point from heart rate."""

__version__ = "0.1.0"
