"""End-to-end demo: simulate -> check -> every estimator -> report, then real recordings.

Run with ``make demo`` (about 1.5 minutes on 2 cores); results go to ``demo-output/``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from baroinv.baroreflex.data.paths import shared_data_dir
from baroinv.cli import main as cli

OUT = Path("demo-output")


def step(title: str, argv: list[str], allow_failure: bool = False) -> int:
    print(f"\n=== {title}\n$ baroinv {' '.join(argv)}", flush=True)
    code = cli(argv)
    if code != 0 and not allow_failure:
        raise SystemExit(f"demo step failed ({title}), exit status {code}")
    return code


def main() -> int:
    sim = OUT / "simulated"
    step("simulate 4 recordings (600 s at 5 Hz, 1 bpm white noise)",
         ["simulate", "--n", "4", "--seed", "1", "--duration", "600", "--fs", "5",
          "--noise-bpm", "1", "--out", str(sim), "--no-progress"])
    step("left-invertibility check", ["check", str(sim / "sim_1_0000.csv")])
    step("inverse OCP (IPOPT) on every recording, with figures",
         ["solve", str(sim), "--method", "ocp", "--out", str(OUT / "ocp"), "--plot"])
    step("train PIISNE on one recording, for use on the others (--transfer)",
         ["train", str(sim / "sim_1_0000.csv"), "--out", str(OUT / "piisne.pt"), "--transfer",
          "--no-progress"])
    step("compare every estimator: algebraic, OCP, PIISNE (trained above), SMO, and the "
         "quasi-static floor and UKF + RTS peer",
         ["compare", str(sim), "--out", str(OUT / "compare"), "--methods",
          "algebraic,ocp,piisne,smo,static,ukf,wiener", "--weights", str(OUT / "piisne.pt"),
          "--no-progress"])

    data = shared_data_dir()
    if data is None:
        print("\n(../shared/data is absent: skipping the real recordings)")
    else:
        real = OUT / "real"
        step("ingest real recordings: ECG + finger BP (CVES) and wrist heart rate (Empatica)",
             ["ingest", str(data / "cves_crsidlab" / "c0154.mat"),
              str(data / "stress_predict" / "S02"), "--out", str(real), "--no-progress"])
        step("check the real recordings against the model's reachable band",
             ["check", str(real)])
        step("OCP on the CVES recording, H0 and DeltaV calibrated on its first 60 s of MAP",
             ["solve", str(real / "cves_c0154.csv"), "--method", "ocp", "--calibrate", "bp",
              "--out", str(real / "ocp"), "--plot"])
        code = step("OCP on the wrist recording, H0 from its resting heart rate (no pressure)",
                    ["solve", str(real / "S02.csv"), "--method", "ocp", "--calibrate", "rest",
                     "--out", str(real / "ocp"), "--plot"], allow_failure=True)
        if code != 0:
            print("(expected: this subject's heart rate leaves the 70 bpm wide band the model "
                  "can hold for over two minutes; the OCP says where and writes no estimate. "
                  "`baroinv solve --method algebraic` would return a flagged estimate.)")
        step("P_hat against the measured MAP", ["validate-bp", str(real / "cves_c0154.csv"),
                                               "--out", str(real / "validation")])

    print(f"\nDone. Results in {OUT.resolve()}:")
    print(f"  {OUT / 'compare' / 'report.md'} (tables and figures of every estimator)")
    print(f"  {OUT / 'ocp'}/*.png, {OUT / 'real'}/ocp/*.png (reconstructions)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
