"""Unit conversion at the model boundary.

The model works in seconds and beats per second (s^-1); files and users see bpm.
Pressures are mmHg everywhere, so they need no conversion.
"""

from __future__ import annotations

SECONDS_PER_MINUTE = 60.0
#: Heart rates [bpm] a recording may hold and an estimator may return: the one plausible range
#: of the project (recording validation, the OCP's bounds on H, reference channels).
PLAUSIBLE_HR_BPM = (20.0, 300.0)
#: All of a recording's values below this [bpm] mean it was written in Hz (beats/s).
HZ_SUSPECT_BPM = 5.0


def bpm_to_hz(h_bpm):
    """Heart rate in beats/min -> beats/s (the model's unit)."""
    return h_bpm / SECONDS_PER_MINUTE


def hz_to_bpm(h_hz):
    """Heart rate in beats/s -> beats/min."""
    return h_hz * SECONDS_PER_MINUTE


def rr_to_bpm(rr_s):
    """Instantaneous heart rate [bpm] of RR intervals [s]."""
    return SECONDS_PER_MINUTE / rr_s
