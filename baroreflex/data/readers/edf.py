"""EDF / EDF+ / BDF files with an ECG channel, read through pyedflib (extra ``[readers]``).

The ECG channel is the first whose label contains ECG or EKG (case-insensitive); a channel
with a heart-rate label (HR, "heart rate", pulse) is kept as the recorder's channel to check
against, one with a blood-pressure label (BP, ABP, ART, "finger pressure") as the pressure
waveform (physical unit mmHg required). The header's start date-time gives the absolute start
(EDF stores local time without a zone: it is recorded as given, ``start_local``); EDF+
annotations become events.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.recording import RecordingError

ECG_LABELS = ("ecg", "ekg")
HR_LABELS = ("heart rate", "hr", "pulse rate", "pulse")
BP_LABELS = ("abp", "bp", "art", "finger pressure", "blood pressure", "fin")


def read_edf(path: Path):
    from baroinv.baroreflex.data.readers import RawSource

    try:
        import pyedflib
    except ImportError:
        raise RecordingError(path, "reading EDF/BDF needs pyedflib: pip install "
                             "'baroinv[readers]' (or pip install pyedflib)") from None
    try:
        f = pyedflib.EdfReader(str(path))
    except OSError as err:  # pyedflib raises OSError for every malformed file
        raise RecordingError(path, f"not a readable EDF/BDF file ({err})") from None
    try:
        labels = [lab.strip() for lab in f.getSignalLabels()]
        low = [lab.lower() for lab in labels]

        def find(names, exclude=()):
            for i, lab in enumerate(low):
                words = lab.replace("-", " ").replace("_", " ").split()
                if i not in exclude and (any(n in lab for n in names if " " in n)
                                         or any(w in names for w in words)
                                         or any(lab.startswith(n) for n in names
                                                if len(n) > 2)):
                    return i
            return None

        i_ecg = find(ECG_LABELS)
        if i_ecg is None:
            raise RecordingError(path, f"no ECG channel (channels: {', '.join(labels)})")
        i_hr = find(HR_LABELS, exclude=(i_ecg,))
        i_bp = find(BP_LABELS, exclude=(i_ecg,))
        ecg = f.readSignal(i_ecg)
        fs_ecg = float(f.getSampleFrequency(i_ecg))
        hr_channel = bp = fs_bp = None
        if i_hr is not None:
            hr = f.readSignal(i_hr)
            hr_channel = (np.arange(hr.size) / f.getSampleFrequency(i_hr), hr)
        if i_bp is not None and f.getPhysicalDimension(i_bp).strip().lower() == "mmhg":
            bp, fs_bp = f.readSignal(i_bp), float(f.getSampleFrequency(i_bp))
        onsets, _durations, texts = f.readAnnotations()
        start = f.getStartdatetime()
    finally:
        f.close()
    events = [(float(t), str(label)) for t, label in zip(onsets, texts, strict=True)]
    return RawSource(path.stem, str(path), "edf", ecg=ecg, fs_ecg=fs_ecg, bp=bp, fs_bp=fs_bp,
                     hr_channel=hr_channel, events=events,
                     metadata={"channels": labels, "ecg_channel": labels[i_ecg],
                               "start_local": start.isoformat()})
