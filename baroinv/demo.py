"""End-to-end demo: simulate -> check -> solve -> figures, then one real recording.

Run with ``make demo``; results go to ``demo-output/``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from baroinv.cli import main as cli
from baroreflex.data_paths import shared_data_dir

OUT = Path("demo-output")


def step(title: str, argv: list[str]) -> None:
    print(f"\n=== {title}\n$ baroinv {' '.join(argv)}", flush=True)
    code = cli(argv)
    if code != 0:
        raise SystemExit(f"demo step failed ({title}), exit status {code}")


def metrics_table(outdir: Path) -> None:
    rows = [json.loads(p.read_text()) for p in sorted(outdir.glob("*.json"))]
    print(f"\n{'':10} {'SMAPE P':>8} {'SMAPE Psp':>10} {'NRMSE P':>8} {'NRMSE Psp':>10}")
    for label, key in (("estimate", ""), ("constant", "constant_")):
        vals = [np.mean([r["metrics"][v][f"{key}{m}"] for r in rows])
                for m in ("smape", "nrmse") for v in ("P", "Psp")]
        print(f"{label:10} {vals[0]:8.4f} {vals[1]:10.4f} {vals[2]:8.4f} {vals[3]:10.4f}")
    print(f"(mean over {len(rows)} recordings; compute {np.mean([r['seconds'] for r in rows]):.3f}"
          " s per recording)")


def real_recording() -> Path | None:
    data = shared_data_dir()
    if data is None:
        print("\n(../shared/data is absent: skipping the real recording)")
        return None
    from baroreflex.readers import read_empatica_hr
    from baroreflex.recording import write_recording_csv

    rec = read_empatica_hr(data / "stress_predict" / "S02" / "HR.csv", name="stress_S02")
    path = OUT / "real" / "stress_S02.csv"
    write_recording_csv(rec, path)
    print(f"\nconverted {rec.metadata['source']} (Empatica E4 wrist HR, {rec.duration / 60:.0f} "
          f"min) to {path}")
    return path


def main() -> int:
    sim = OUT / "simulated"
    step("simulate 4 recordings (600 s at 5 Hz, 1 bpm white noise)",
         ["simulate", "--n", "4", "--seed", "1", "--duration", "600", "--fs", "5",
          "--noise-bpm", "1", "--out", str(sim)])
    step("left-invertibility check", ["check", str(sim / "sim_1_0000.csv")])
    step("algebraic left-inverse on every recording",
         ["solve", str(sim), "--method", "algebraic", "--out", str(OUT / "algebraic"),
          "--plot", "--force"])
    metrics_table(OUT / "algebraic")

    real = real_recording()
    if real is not None:
        cli(["check", str(real)])
        step("algebraic left-inverse on the real recording",
             ["solve", str(real), "--method", "algebraic", "--out", str(OUT / "real"),
              "--plot", "--force"])
        print("note: with nominal parameters a resting heart rate of 60-75 bpm sits near the "
              "saturated end of the baroreflex (s ~ 0.9), so absolute P and P_sp levels of real "
              "data are only as good as H0 and DeltaV (see README, 'Identifiability').")

    print(f"\nDone. Results: {OUT.resolve()}")
    print(f"  figures: {OUT / 'algebraic'}/*.png" + (f", {OUT / 'real'}/*.png" if real else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
