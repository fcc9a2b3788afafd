"""Commands that fit something and write it to one file: ``train``, ``train-amortized``,
``smo-calibrate``."""

from __future__ import annotations

from baroinv.baroreflex.data.recording import read_recording_csv
from baroinv.cli.common import (
    EXIT_OK,
    CLIError,
    add_inputs,
    collect_inputs,
    load_config,
    params_from,
    section_config,
)

#: quasi-static virtual points of ``--transfer`` (train, cross-eval)
TRANSFER_VIRTUAL_POINTS = 2000


def cmd_smo_calibrate(args) -> int:
    from baroinv.baroreflex.estimators.smo import calibrate_gains, save_gains

    config = load_config(args.config)
    recs = [read_recording_csv(p) for p in collect_inputs(args.inputs)]
    gains, info = calibrate_gains(recs, params_from(config), maxiter=args.maxiter,
                                  progress=lambda k, n: print(f"  generation {k}/{n}",
                                                              flush=True))
    save_gains(args.out, gains, info)
    print(f"gains {gains.to_dict()}; mean H NRMSE {info['objective_mean_H_nrmse']:.4f} over "
          f"{len(recs)} recordings ({info['seconds']:.1f} s); wrote {args.out}")
    return EXIT_OK


def cmd_train(args) -> int:
    from baroinv.neural.estimator import PIISNE
    from baroinv.neural.train import PIISNEConfig, TrainingCollapsed

    config = load_config(args.config)
    params = params_from(config)
    flags = {} if args.seed is None else {"seed": args.seed}
    if args.no_li:
        flags["use_li_loss"] = False
    if args.transfer:
        flags["virtual_points"] = TRANSFER_VIRTUAL_POINTS
    cfg = section_config(config, "piisne_train", PIISNEConfig, params=params, **flags,
                         base=PIISNEConfig.paper() if args.recipe == "paper" else None)
    recordings = [read_recording_csv(p) for p in collect_inputs(args.inputs)]
    model = PIISNE(cfg, params)
    try:
        model.fit(recordings, progress=not args.no_progress)
    except TrainingCollapsed as err:
        raise CLIError(f"{err}; no checkpoint written") from None
    model.save(args.out)
    info = model.info
    print(f"trained on {info['n_train']} samples ({len(recordings)} recording(s)) in "
          f"{info['seconds']:.1f} s on {info['device']}; best validation monitor "
          f"{info['best_monitor']:.4g} at step {info['best_step']}")
    for rec in recordings:
        if rec.P is None and rec.Psp is None or len(rec) <= cfg.train_samples + 20:
            continue
        held = rec.slice(cfg.train_samples, len(rec))
        m = model.estimate(held).metrics
        print(f"  held-out {rec.name}: " + ", ".join(
            f"{v} SMAPE {m[v]['smape']:.4f} NRMSE {m[v]['nrmse']:.4f}" for v in m))
    print(f"wrote {args.out}")
    return EXIT_OK


def cmd_train_amortized(args) -> int:
    from baroinv.neural.amortized import AmortizedPIISNE
    from baroinv.neural.windowed_train import AmortizedConfig, train_amortized

    config = load_config(args.config)
    flags = {"seed": args.seed} if args.device is None else \
        {"seed": args.seed, "device": args.device}
    cfg = section_config(config, "amortized_train", AmortizedConfig, **flags)
    try:
        net, info = train_amortized(cfg, progress=not args.no_progress)
    except ValueError as err:
        raise CLIError(str(err)) from None
    model = AmortizedPIISNE(net, cfg.data.prior, cfg.to_dict(), info)
    model.save(args.out)
    print(f"trained on {info['n_train_recordings']} simulated recordings in "
          f"{info['seconds']:.0f} s ({info['simulation_seconds']:.0f} s simulating) on "
          f"{info['device']}, {info['threads']} thread(s); best validation L_sup "
          f"{info['best_val_sup']:.4g} at step {info['best_step']}")
    print(f"wrote {args.out}")
    return EXIT_OK




def add_smo_calibrate(sub, shared) -> None:
    """``baroinv smo-calibrate``"""
    p = sub.add_parser("smo-calibrate", help="calibrate the sliding-mode observer's gains",
                       description="One set of SMO gains for all inputs, by bounded global "
                       "optimisation (differential evolution) of the mean H NRMSE.")
    add_inputs(p)
    p.add_argument("--out", required=True, metavar="GAINS.json")
    p.add_argument("--maxiter", type=int, default=30, help="generations (default 30)")
    p.add_argument("--config", help="TOML file with [params]")
    p.set_defaults(func=cmd_smo_calibrate, out_kind="file")


def add_train(sub, shared) -> None:
    """``baroinv train``"""
    p = sub.add_parser("train", parents=[shared["progress"]],
                       help="train the PIISNE neural estimator",
                       description="Train PIISNE on the first train_samples (7500) samples of "
                       "each recording and write one checkpoint file.")
    add_inputs(p)
    p.add_argument("--out", required=True, metavar="MODEL.pt", help="checkpoint to write")
    p.add_argument("--config", help="TOML file ([params], [piisne_train])")
    p.add_argument("--recipe", choices=["adam_lbfgs", "paper"], default="adam_lbfgs",
                   help="default Adam->L-BFGS recipe, or the paper's protocol verbatim")
    p.add_argument("--seed", type=int, help="random seed (default 0)")
    p.add_argument("--no-li", action="store_true", help="train without L_ID (ablation)")
    p.add_argument("--transfer", action="store_true",
                   help="for use on other subjects: add quasi-static virtual points over the "
                   "reachable band (10/10 seeds transferred vs 8/10; less accurate in-subject)")
    p.set_defaults(func=cmd_train, out_kind="file")


def add_train_amortized(sub, shared) -> None:
    """``baroinv train-amortized``"""
    p = sub.add_parser("train-amortized", parents=[shared["progress"]],
                       help="train the amortized PIISNE on simulations (the shipped weights)",
                       description="Simulate the domain-randomised training set and train the "
                       "windowed network; with the defaults this reproduces the checkpoint "
                       "shipped in neural/weights/amortized.pt. Uses a GPU when present "
                       "(--device auto), never needs one.")
    p.add_argument("--out", required=True, metavar="MODEL.pt", help="checkpoint to write")
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    p.add_argument("--config", help="TOML file ([amortized_train]: AmortizedConfig fields)")
    p.add_argument("--device", default=None, help="auto (default), cpu or cuda[:k]")
    p.set_defaults(func=cmd_train_amortized)
