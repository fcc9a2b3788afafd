"""Recordings with gaps: estimate each gap-free segment on its own, never interpolate over.

A gap is a step between samples longer than ``recording.gap_limit`` (max(5 s, 5 median
steps)). :func:`estimate_in_segments` wraps any estimator with the common call shape
``fn(recording, params=..., config=...) -> Estimate``:

* a recording without gaps goes to ``fn`` unchanged;
* otherwise it is split at its gaps; every segment with at least ``MIN_SEGMENT_SAMPLES``
  samples is estimated separately (each has its own start-up transient and filter edges,
  like a recording of its own) and the estimates are joined, in time order, with nothing in
  the gaps. The last sample before and the first after each gap carry ``FLAG_GAP``;
* shorter segments, and segments whose estimate failed, are left out and listed under
  ``segments`` in the JSON; the recording fails only when no segment could be estimated;
* metrics are computed again over the joined estimate by ``metrics.score_estimate``, which
  trims every segment and never scores a ``FLAG_GAP`` sample.
"""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.data.recording import MIN_SAMPLES, Recording, gap_limit, gap_starts
from baroinv.baroreflex.estimators.metrics import score_estimate
from baroinv.baroreflex.estimators.result import (
    FLAG_GAP,
    STATUS_FAILED,
    STATUS_FLAGGED,
    Estimate,
    fail_if_not_finite,
)

#: Segments with fewer samples are not estimated (too short for any smoothing window).
MIN_SEGMENT_SAMPLES = max(MIN_SAMPLES, 20)
_ARRAYS = ("t", "H", "P", "Psp", "s", "Y", "D", "flags")


def split_at_gaps(rec: Recording) -> list[tuple[int, int]]:
    """``(start, stop)`` sample ranges of the gap-free segments of ``rec``."""
    cuts = gap_starts(rec.t) + 1
    bounds = [0, *cuts.tolist(), len(rec)]
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def estimate_in_segments(fn, recording: Recording, params=None, config=None) -> Estimate:
    """``fn`` applied to every gap-free segment of ``recording``; see the module docstring."""
    ranges = split_at_gaps(recording)
    if len(ranges) == 1:
        return fail_if_not_finite(fn(recording, params=params, config=config))
    limit = gap_limit(recording.t)
    parts: list[Estimate] = []
    report = []
    for k, (a, b) in enumerate(ranges):
        entry = {"segment": k, "t_start": float(recording.t[a]),
                 "t_end": float(recording.t[b - 1]), "samples": b - a}
        if b - a < MIN_SEGMENT_SAMPLES:
            report.append(entry | {"status": "not estimated",
                                   "message": f"fewer than {MIN_SEGMENT_SAMPLES} samples"})
            continue
        est = fail_if_not_finite(fn(recording.slice(a, b), params=params, config=config))
        report.append(entry | {"status": est.status, "message": est.message})
        if est.ok:
            parts.append(est)
    gaps = [{"after_t": float(recording.t[i]), "length_s": float(recording.t[i + 1]
                                                                 - recording.t[i])}
            for i in gap_starts(recording.t)]
    where = (f"{len(gaps)} gap(s) longer than {limit:g} s (longest "
             f"{max(g['length_s'] for g in gaps):.1f} s) split the recording into "
             f"{len(ranges)} segments, estimated separately")
    if not parts:
        failures = "; ".join(f"segment {r['segment']} ({r['t_start']:g}-{r['t_end']:g} s): "
                             f"{r['message']}" for r in report)
        first = recording.t[:1]
        nan = np.full(1, np.nan)
        return Estimate(t=first, H=nan, P=nan, Psp=nan, s=nan, Y=nan, D=nan,
                        flags=np.full(1, FLAG_GAP), method=_method(fn), status=STATUS_FAILED,
                        message=f"{where}; none could be estimated: {failures}",
                        extra={"segments": report, "gaps": gaps})
    joined = {name: np.concatenate([getattr(e, name) for e in parts]) for name in _ARRAYS}
    flags = joined["flags"].astype(int)
    edges = np.cumsum([e.t.size for e in parts])[:-1]
    flags[edges - 1] |= FLAG_GAP  # the last sample of a segment before a gap ...
    flags[edges] |= FLAG_GAP  # ... and the first after it
    flags[0] |= FLAG_GAP if parts[0].t[0] > recording.t[0] else 0
    flags[-1] |= FLAG_GAP if parts[-1].t[-1] < recording.t[-1] else 0
    joined["flags"] = flags
    skipped = [r for r in report if r["status"] in ("not estimated", STATUS_FAILED)]
    message = where + (f"; {len(skipped)} left out ("
                       + "; ".join(f"{r['t_start']:g}-{r['t_end']:g} s: {r['message']}"
                                   for r in skipped) + ")" if skipped else "")
    message += "; " + "; ".join(dict.fromkeys(e.message for e in parts))
    first = parts[0]
    est = Estimate(
        **joined,
        method=first.method,
        status=STATUS_FLAGGED,
        message=message,
        seconds=float(sum(e.seconds for e in parts)),
        iterations=(None if any(e.iterations is None for e in parts)
                    else int(sum(e.iterations for e in parts))),
        admissibility=_pooled_admissibility(parts),
        config=first.config,
        params=first.params,
        extra={**first.extra, "segments": report, "gaps": gaps,
               "segment_extras": [e.extra for e in parts]},
    )
    est.metrics = score_estimate(recording, est, getattr(config, "metrics", None))
    _join_bands(est, parts, recording, config)
    return est


def _join_bands(est: Estimate, parts: list[Estimate], recording, config) -> None:
    """The segments' credible bands joined like their estimates (only when every segment has
    the same band columns), with the summary computed again over the joined band."""
    from baroinv.baroreflex.estimators.bands import band_summary

    names = [tuple(sorted(e.bands)) for e in parts]
    if not names[0] or any(n != names[0] for n in names):
        return
    est.bands = {c: np.concatenate([e.bands[c] for e in parts]) for c in names[0]}
    first = parts[0].extra.get("band", {})
    details = {k: v for k, v in first.items()
               if k not in ("level", "method") and "width" not in k and "coverage" not in k}
    details["seconds"] = float(sum(e.extra.get("band", {}).get("seconds", 0.0) for e in parts))
    est.extra["band"] = band_summary(est, recording, level=first.get("level", float("nan")),
                                     method=first.get("method", "unknown"),
                                     metrics_config=getattr(config, "metrics", None),
                                     **details)


def _method(fn) -> str:
    return getattr(fn, "__module__", "estimator").rsplit(".", 1)[-1]


def _pooled_admissibility(parts: list[Estimate]) -> dict:
    """Fractions weighted by samples, longest violation over segments, the rest of the
    first segment's report (margins, reachable band: the same for every segment)."""
    weights = np.array([e.t.size for e in parts], float)
    pooled = dict(parts[0].admissibility)
    for key in parts[0].admissibility:
        values = [e.admissibility.get(key) for e in parts]
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
            continue
        if key.startswith("frac_"):
            pooled[key] = float(np.average(values, weights=weights))
        elif key == "n_samples":
            pooled[key] = int(sum(values))
    longest = [e.admissibility.get("longest_violation_s") for e in parts]
    if all(isinstance(v, int | float) for v in longest) and longest:
        k = int(np.argmax(longest))
        pooled["longest_violation_s"] = float(longest[k])
        if "longest_violation_start_s" in parts[k].admissibility:
            pooled["longest_violation_start_s"] = parts[k].admissibility[
                "longest_violation_start_s"]
    return pooled
