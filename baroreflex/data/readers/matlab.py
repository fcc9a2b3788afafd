"""MATLAB files: LabChart exports (scipy.io) and CRSIDLab objects (mat-io)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.recording import RecordingError

ECG_TITLES = ("ekg", "ecg")
HR_TITLES = ("hjertefrekvens", "heart rate", "hr")
BP_TITLES = ("blodtryk", "blodtryk finger", "bp", "abp", "finger pressure")


def read_mat(path: Path):
    import scipy.io

    try:
        d = scipy.io.loadmat(path, squeeze_me=True)
    except (NotImplementedError, ValueError, OSError):
        d = None
    if d is not None and {"data", "datastart", "dataend", "titles"} <= set(d):
        return _labchart(path, d)
    return _crsidlab(path)


def _labchart(path: Path, d: dict):
    from baroinv.baroreflex.data.readers import RawSource

    titles = [str(t).strip().lower() for t in np.atleast_1d(d["titles"])]
    start = np.atleast_1d(d["datastart"]).astype(int)
    end = np.atleast_1d(d["dataend"]).astype(int)
    fs = np.atleast_1d(d["samplerate"]).astype(float)
    data = np.asarray(d["data"]).astype(float).ravel()

    def channel(names):
        for i, title in enumerate(titles):
            if title in names:
                x = data[start[i] - 1:end[i]]
                if np.isfinite(x).mean() > 0.5:
                    return x, fs[i]
        return None, None

    ecg, fs_ecg = channel(ECG_TITLES)
    hr, fs_hr = channel(HR_TITLES)
    bp, fs_bp = channel(BP_TITLES)
    if ecg is None:
        raise RecordingError(path, f"LabChart file without an ECG channel (channels: "
                             f"{', '.join(titles)})")
    hr_channel = None if hr is None else (np.arange(hr.size) / fs_hr, hr)
    return RawSource(f"valsalva_{path.stem}", str(path), "labchart", ecg=ecg, fs_ecg=fs_ecg,
                     bp=bp, fs_bp=fs_bp, hr_channel=hr_channel,
                     metadata={"channels": titles})


def _crsidlab(path: Path):
    from baroinv.baroreflex.data.readers import RawSource

    try:
        import matio

        p = matio.load_from_mat(str(path))["patient"].properties
        sig = p["sig"].properties
        ecg = sig["ecg"].properties["raw"].properties
        abp = sig["bp"].properties["raw"].properties
        rri = sig["ecg"].properties["rri"].properties
    except Exception as err:  # any failure here means: not a file this reader knows
        raise RecordingError(path, f"not a LabChart export nor a CRSIDLab patient object "
                             f"({type(err).__name__})") from None
    t = np.asarray(ecg["time"], float).ravel()
    fs = float(np.asarray(ecg["fs"]).ravel()[0])
    rr_t = np.asarray(rri["time"], float).ravel()
    return RawSource(f"cves_{path.stem}", str(path), "crsidlab",
                     ecg=np.asarray(ecg["data"], float).ravel(), fs_ecg=fs,
                     bp=np.asarray(abp["data"], float).ravel(),
                     fs_bp=float(np.asarray(abp["fs"]).ravel()[0]),
                     reference_beats=rr_t - t[0], metadata={"t0_s": float(t[0])})
