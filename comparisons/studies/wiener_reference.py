"""How much of P_sp a heart-rate recording can give back: the Wiener filter of the linearised model.

:mod:`baroinv.baroreflex.estimators.wiener` deconvolves heart rate through the model linearised at
the
recording's operating point, with a set-point spectrum S_x estimated from the data (the
registered method ``wiener``). Here the same filter is also given the *true* spectrum:

    genie   the periodogram of the true P_sp of *this* recording averaged over
            ``smoothing_hz``, with the true noise level: a method that knew the spectrum of the
            answer to that resolution could at best do this well;
    data    the spectrum estimated from the recording itself, (<|Y|^2> - a S_n) / |G|^2
            (floored at 0; <.> the average over ``smoothing_hz``), with the estimated noise
            level (an empirical-Bayes estimator: no truth). The over-subtraction a
            (``oversubtract``, 1.5) zeroes the bins where the averaged power is noise alone;
            at a = 1 their scatter passes noise above 0.5 Hz (measured on fast, seeds
            530-550: SMAPE 0.0064 at a = 1, 0.0054 at a = 1.5 and 2, 0.1 Hz resolution).

The genie is smoothed because the even extension used before the FFT (no jump at the wrap)
is not a response of the model in its mirrored half, and a bin-by-bin spectrum makes the
filter exact there and wrong elsewhere.

The references are linear and time-invariant. A nonlinear method can do better where the
linearisation is poor or where the prior is not Gaussian (a total-variation prior recovers
steps that a linear filter smears), so the genie is a reference point, not a bound. It is
informative for the ``fast`` class (white noise; most of the estimators' error there is in
the Mayer and respiratory bands, where the set-point moves a few mmHg and the linearisation
holds); on ``slow`` (bumps of tens of mmHg, far from one operating point) and
on ``beats`` (noise held over each beat, not white) the nonlinear methods beat it. The
recording is extended evenly before the FFT (no jump at the wrap). Used by
``python -m baroinv.comparisons.studies.wiener_reference`` to put the inverse methods'
fast-scenario errors
next to what the linearised problem's information allows.

    python -m baroinv.comparisons.studies.wiener_reference [--scenarios fast] [--seeds 530] [--n 4]
        [--methods static,algebraic,ocp] [--smoothing 0.05,0.1] [--oversubtract 1.5]

(the ``data`` columns are the ``wiener`` method's filter; pass ``--methods wiener`` to run the
method itself, with its preprocessing, beside them)
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from baroinv.baroreflex.estimators.metrics import scored_mask, smape
from baroinv.baroreflex.estimators.noise import estimate_noise_bpm
from baroinv.baroreflex.estimators.wiener import (
    band_average,
    deconvolve,
    linearise,
    operating_setpoint,
)
from baroinv.baroreflex.model.parameters import Parameters

SPECTRA = ("genie", "data")


def wiener_setpoint(t: np.ndarray, H_bpm: np.ndarray, sigma_bpm: float, *,
                    spectrum: str = "data", Psp_true: np.ndarray | None = None,
                    smoothing_hz: float = 0.1, oversubtract: float = 1.5,
                    params: Parameters | None = None) -> np.ndarray:
    """P_sp [mmHg] on ``t`` [s] by Wiener deconvolution of heart rate ``H_bpm`` [bpm].

    ``spectrum`` is one of :data:`SPECTRA`; the genie needs ``Psp_true``. The operating
    point is the equilibrium whose heart rate is the mean of ``H_bpm``, or, for the genie,
    that of the true mean set-point.
    """
    if spectrum not in SPECTRA:
        raise ValueError(f"spectrum must be one of {SPECTRA}, got {spectrum!r}")
    if spectrum != "data" and Psp_true is None:
        raise ValueError(f"spectrum {spectrum!r} needs the true set-point")
    Psp0 = float(np.mean(Psp_true)) if spectrum != "data" else operating_setpoint(H_bpm, params)
    lin = linearise(Psp0, params)
    S_x = None
    if spectrum == "genie":
        N, dt = len(H_bpm), float(t[1] - t[0])
        x = np.r_[Psp_true, Psp_true[::-1]] - Psp0
        S_x = band_average(np.abs(np.fft.rfft(x)) ** 2, 1.0 / (2 * N * dt), smoothing_hz)
    return deconvolve(t, H_bpm, sigma_bpm, lin, S_x, smoothing_hz=smoothing_hz,
                      oversubtract=oversubtract)["Psp"]


#: bands [Hz] of the error breakdown: below the Mayer band, Mayer, respiratory, above
BANDS_HZ = {"<0.04 Hz": (0.0, 0.04), "Mayer": (0.04, 0.15), "resp": (0.15, 0.5),
            ">0.5 Hz": (0.5, np.inf)}


def _method_setpoints(rec, methods) -> dict:
    """P_sp [mmHg] on the recording's grid of each method's default (NaN where it failed)."""
    from baroinv.baroreflex.run.pipeline import estimate_recording

    out = {}
    for name in methods:
        est = estimate_recording(rec, name)
        out[name] = np.interp(rec.t, est.t, est.Psp) if est.ok else np.full(rec.t.size, np.nan)
    return out


def _error_summary(rec, Psp_hat: np.ndarray) -> dict:
    """P_sp SMAPE and the error's RMS [mmHg] in each of :data:`BANDS_HZ`, scored samples."""
    from baroinv.neural.context import band_rms

    m = scored_mask(rec.t)
    if not np.all(np.isfinite(Psp_hat[m])):
        return {"smape": np.nan, **{b: np.nan for b in BANDS_HZ}}
    err = Psp_hat[m] - rec.Psp[m]
    dt = float(rec.t[1] - rec.t[0])
    return {"smape": smape(rec.Psp[m], Psp_hat[m]),
            **{b: band_rms(err, dt, band) for b, band in BANDS_HZ.items()}}


def main(argv=None):
    from baroinv.baroreflex.data.synthetic import scenario

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenarios", default="fast")
    ap.add_argument("--seeds", default="530")
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--methods", default="static,algebraic,ocp")
    ap.add_argument("--smoothing", default="0.05,0.1", help="spectral resolution [Hz]")
    ap.add_argument("--oversubtract", type=float, default=1.5,
                    help="noise power subtracted from the data spectrum, in units of S_n")
    args = ap.parse_args(argv)
    widths = [float(w) for w in args.smoothing.split(",")]
    methods = [m for m in args.methods.split(",") if m]
    cols = [f"genie/{w:g}Hz" for w in widths] + [f"data/{w:g}Hz" for w in widths] + methods
    start = time.perf_counter()
    print("P_sp of the Wiener references of the linearised model (genie: knows the true "
          "P_sp's spectrum; data: estimates it) beside the methods' defaults; mean ± std "
          "over recordings")
    for name in args.scenarios.split(","):
        rows = {c: [] for c in cols}
        for seed in (int(s) for s in args.seeds.split(",")):
            for rec in scenario(name).recordings(args.n, seed):
                sigma = float(rec.metadata.get("noise_realised_bpm") or rec.metadata["noise_bpm"])
                sigma_hat = estimate_noise_bpm(rec.H, float(rec.t[1] - rec.t[0]))
                found = {}
                for w in widths:
                    found[f"genie/{w:g}Hz"] = wiener_setpoint(
                        rec.t, rec.H, sigma, spectrum="genie", Psp_true=rec.Psp, smoothing_hz=w)
                    found[f"data/{w:g}Hz"] = wiener_setpoint(
                        rec.t, rec.H, sigma_hat, spectrum="data", smoothing_hz=w,
                        oversubtract=args.oversubtract)
                found |= _method_setpoints(rec, methods)
                for c in cols:
                    rows[c].append(_error_summary(rec, found[c]))
        print(f"\n{name}, seeds {args.seeds}, {args.n} recordings each")
        print(f"{'':14} {'SMAPE P_sp':>17} " + " ".join(f"{'RMS ' + b:>14}" for b in BANDS_HZ)
              + "   (error RMS per band [mmHg])")
        for c in cols:
            cells = [f"{np.nanmean([r[k] for r in rows[c]]):.4f} ± "
                     f"{np.nanstd([r[k] for r in rows[c]]):.4f}" for k in ("smape",)]
            cells += [f"{np.nanmean([r[b] for r in rows[c]]):.3f} ± "
                      f"{np.nanstd([r[b] for r in rows[c]]):.3f}" for b in BANDS_HZ]
            print(f"{c:14} {cells[0]:>17} " + " ".join(f"{x:>14}" for x in cells[1:]),
                  flush=True)
    print(f"\nsigma: the genie knows each recording's realised noise level; the data "
          f"reference estimates it (baroinv.baroreflex.estimators.noise); "
          f"{time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
