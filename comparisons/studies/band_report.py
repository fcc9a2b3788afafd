"""The credible-band part of ``baroinv compare``: per method and scenario, coverage and width.

:func:`band_row` adds to a recording's row (for estimates that carry a band) the coverage of
the truth by the P and P_sp bands [fraction of scored samples], the median widths and the
RMSE [mmHg]; :func:`band_section` tabulates them per method and scenario (the recording's
``scenario`` metadata from a scenario folder's manifest, else "all").
"""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.estimators.bands import coverage
from baroinv.baroreflex.estimators.metrics import scored_mask


def band_row(est, rec) -> dict:
    if not est.bands:
        return {}
    out = {"band_level": float(est.extra.get("band", {}).get("level", float("nan"))),
           "scenario": (rec.metadata or {}).get("scenario", "all")}
    m = scored_mask(est.t, None, est.flags)
    for name in ("P", "Psp"):
        lo, hi = est.bands.get(f"{name}_lo"), est.bands.get(f"{name}_hi")
        if lo is None:
            continue
        out[f"band_{name}_median_width"] = float(np.median((hi - lo)[m]))
        truth = getattr(rec, name)
        if truth is None:
            continue
        on_grid = np.interp(est.t, rec.t, truth)
        out[f"band_{name}_coverage"] = coverage(est.t, on_grid, lo, hi, est.flags)
        out[f"band_{name}_rmse"] = float(np.sqrt(np.mean((getattr(est, name) - on_grid)[m]
                                                         ** 2)))
    return out


def band_section(rows) -> list[str]:
    rows = [r for r in rows if not r.get("failed") and "band_level" in r]
    if not rows:
        return []
    lines = ["", "## Credible bands", "",
             "Central band of each method that computes one (level as run); coverage: fraction "
             "of scored samples whose truth lies inside (mean over recordings); width: median "
             "[mmHg]; RMSE pooled over recordings [mmHg]; Gaussian errors give width / RMSE "
             "= 3.29 at 90 %.", "",
             "| method | scenario | n | level | coverage P_sp | width P_sp | RMSE P_sp | "
             "width / RMSE | coverage P | width P |", "|---|---|---|---|---|---|---|---|---|---|"]
    for m in dict.fromkeys(r["method"] for r in rows):
        for s in dict.fromkeys(r["scenario"] for r in rows if r["method"] == m):
            rs = [r for r in rows if r["method"] == m and r["scenario"] == s]

            def mean(k, rs=rs):
                x = [r[k] for r in rs if k in r]
                return float(np.mean(x)) if x else float("nan")

            width = float(np.median([r["band_Psp_median_width"] for r in rs]))
            errors = [r["band_Psp_rmse"] for r in rs if "band_Psp_rmse" in r]
            rmse = float(np.sqrt(np.mean(np.square(errors)))) if errors else float("nan")
            lines.append(f"| {m} | {s} | {len(rs)} | {mean('band_level'):g} | "
                         f"{mean('band_Psp_coverage'):.3f} | {width:.2f} | {rmse:.3f} | "
                         f"{width / rmse:.2f} | {mean('band_P_coverage'):.3f} | "
                         f"{float(np.median([r['band_P_median_width'] for r in rs])):.2f} |")
    return lines
