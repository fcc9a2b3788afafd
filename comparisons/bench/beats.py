"""Ectopic / missed-beat correction: today's beat rule against Lipponen & Tarvainen (2019)
as implemented by neurokit2 (``signal_fixpeaks(method="Kubios")``), on the shared ECG
recordings, scored against the recorders' own heart-rate channels (LabChart's Hjertefrekvens,
valsalva_ncsu) and the CRSIDLab author's RR series (cves_crsidlab).

Both start from the same R peaks (``detect_r_peaks``). "rule": intervals failing the rule are
dropped and H is interpolated across them (``baroinv.baroreflex.data.extract``). "lipponen2019":
the peak
list is corrected (extra peaks removed, missed ones inserted, ectopic ones moved) and every
corrected interval inside 0.3-2.0 s is used. Score: median |H - H_reference| [bpm] on the 5 Hz
grid, per recording and pooled (median of the per-recording medians).

    python -m baroinv.comparisons.bench.beats [DATA_DIR]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.extract import (
    RR_RANGE_S,
    BeatSeries,
    clean_beats,
    detect_r_peaks,
    uniform_grid,
)
from baroinv.baroreflex.data.paths import shared_data_dir
from baroinv.baroreflex.data.readers import read_sources
from baroinv.baroreflex.model.units import PLAUSIBLE_HR_BPM, rr_to_bpm

FS = 5.0


def lipponen2019(peaks: np.ndarray, fs: float) -> BeatSeries:
    try:
        import neurokit2 as nk
    except ImportError:
        raise SystemExit("bench_beats needs neurokit2: pip install 'baroinv[bench]'") from None

    _, fixed = nk.signal_fixpeaks(peaks, sampling_rate=int(round(fs)), iterative=True,
                                  method="Kubios")
    t = np.unique(np.asarray(fixed, float)) / fs
    rr = np.diff(t)
    ok = (rr >= RR_RANGE_S[0]) & (rr <= RR_RANGE_S[1])
    return BeatSeries(t, ok, {"accepted_intervals": int(ok.sum())})


def score(beats: BeatSeries, t_ref, hr_ref) -> float:
    from baroinv.baroreflex.run.ingest import _agreement

    end = beats.beat_times[1:][beats.accepted]
    grid = uniform_grid(np.ceil(end[0] * FS) / FS, end[-1], FS)
    H = np.interp(grid, end, rr_to_bpm(beats.rr[beats.accepted]))
    return _agreement(grid, H, t_ref, hr_ref)["median_abs_diff"]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    data = Path(argv[0]) if argv else shared_data_dir()
    if data is None:
        print("shared data folder not found (give it as the argument)")
        return 1
    files = sorted((data / "valsalva_ncsu").glob("*.mat")) + sorted(
        (data / "cves_crsidlab").glob("*.mat"))
    rows = []
    for f in files:
        (raw,) = read_sources(f)
        peaks = detect_r_peaks(raw.ecg, raw.fs_ecg)
        if raw.hr_channel is not None:
            t_ref, hr_ref = raw.hr_channel
            lo, hi = PLAUSIBLE_HR_BPM
            ok = np.isfinite(hr_ref) & (hr_ref > lo) & (hr_ref < hi)
            t_ref, hr_ref, ref = t_ref[ok], hr_ref[ok], "recorder HR channel"
        else:
            # the author's intervals as given (only the 0.3-2.0 s range), so that neither
            # correction is scored against its own rule
            rr = np.diff(raw.reference_beats)
            ok = (rr >= RR_RANGE_S[0]) & (rr <= RR_RANGE_S[1])
            t_ref, hr_ref = raw.reference_beats[1:][ok], rr_to_bpm(rr[ok])
            ref = "author's RR series"
        t0 = time.perf_counter()
        rule = score(clean_beats(peaks / raw.fs_ecg), t_ref, hr_ref)
        t1 = time.perf_counter()
        lt = score(lipponen2019(peaks, raw.fs_ecg), t_ref, hr_ref)
        t2 = time.perf_counter()
        rows.append((raw.name, ref, rule, lt, t1 - t0, t2 - t1))
    print("| recording | reference | rule: median abs dH bpm | Lipponen-Tarvainen 2019 | "
          "rule s | L-T s |")
    print("|---|---|---|---|---|---|")
    for name, ref, a, b, ta, tb in rows:
        print(f"| {name} | {ref} | {a:.3f} | {b:.3f} | {ta:.2f} | {tb:.2f} |")
    a = np.array([r[2] for r in rows])
    b = np.array([r[3] for r in rows])
    print(f"\npooled (median of per-recording medians): rule {np.median(a):.3f} bpm, "
          f"Lipponen-Tarvainen {np.median(b):.3f} bpm; L-T better on {(b < a).sum()} of "
          f"{len(rows)} recordings")
    return 0


if __name__ == "__main__":
    sys.exit(main())
