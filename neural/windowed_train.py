"""Training the amortized network on domain-randomised simulations.

Loss on a batch of crops (all terms means over samples; units in brackets are the scales that
make each term dimensionless):

    L_sup   = ((P_hat - P) / 5)^2 + ((Psp_hat - Psp) / 5)^2 + ((H_hat - H) / 2)^2
              against the simulated truth                              [mmHg, mmHg, bpm]
    L_dyn   = ((dP_hat/dt - f_P) / 5)^2 + ((dH_hat/dt - f_H) / 2)^2
              total time derivatives along the window (``WindowedNet.forward_with_tangent``)
              against the model's right-hand side at the outputs      [mmHg/s, bpm/s]
    L_INQ, L_sat, L_degen   the paper's terms (``baroinv.neural.losses``) at the outputs' Y, s, D,
              with each recording's own parameters
    L = L_sup + w_dyn L_dyn + w_id (L_INQ + L_sat + L_degen)

The truth satisfies L_dyn = 0 exactly, so the physics terms pull towards the supervised
target's manifold rather than against it. Optimiser: Adam with a cosine-decayed learning
rate and gradient clipping, a fixed number of steps (so a run is reproducible: same seed,
same thread count, same device -> the same weights); the weights with the lowest validation
L_sup (seen every ``eval_every`` steps on a held-out simulated set) are kept
(``keep_best``).

Seeds: training data use seed ``cfg.seed``, validation ``cfg.seed + VALIDATION_OFFSET``;
the benchmark's test sets use the suite's own generators and seeds
``baroinv.comparisons.bench.amortized.TEST_SEEDS``, disjoint from these (and different streams).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import torch
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.neural import losses as L
from baroinv.neural.context import N_CONTEXT
from baroinv.neural.context import NAMES as CONTEXT_NAMES
from baroinv.neural.prior import NAMES, ParameterPrior
from baroinv.neural.train import pick_device
from baroinv.neural.windowed import (
    TorchParams,
    WindowedNet,
    conditioning,
    features_with_tangent,
    to_physical,
)
from baroinv.neural.windowed_data import DataConfig, TrainingSet, simulate_training_set

VALIDATION_OFFSET = 10_000


@dataclass(frozen=True)
class AmortizedConfig:
    """Everything that determines the shipped weights (recorded in the checkpoint)."""

    seed: int = 0
    data: DataConfig = field(default_factory=DataConfig)
    n_validation: int = 24
    width: int = 32
    dilations: tuple[int, ...] = (1, 2, 4, 8, 16, 32)
    causal: bool = False
    context: bool = True  # condition on the recording-level context (``baroinv.neural.context``)
    steps: int = 3000
    batch_size: int = 8
    crop: int = 384
    lr: float = 3e-3
    lr_final: float = 3e-5
    clip: float = 1.0
    w_dyn: float = 0.3
    w_id: float = 0.01
    margins: Margins = field(default_factory=Margins)
    eval_every: int = 125
    keep_best: bool = True  # False: the last step's weights
    device: str = "auto"
    threads: int = 2

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Tensors:
    """A training set as padded network inputs and targets."""

    x: torch.Tensor  # (N, 4, T + pad) features, padded
    dx: torch.Tensor  # (N, 4, T + pad) their time derivatives [1/s]
    theta: torch.Tensor  # (N, 10 + n_context) normalised parameters and context
    values: torch.Tensor  # (N, 10) parameters in their units
    H: torch.Tensor  # (N, T) bpm
    P: torch.Tensor
    Psp: torch.Tensor


def to_tensors(ts: TrainingSet, net: WindowedNet, prior: ParameterPrior, device) -> Tensors:
    f = torch.float32
    tp = TorchParams.of(ts.params, device=device)
    H_in = torch.as_tensor(ts.H_in, dtype=f, device=device)
    dH_in = torch.as_tensor(ts.dH_in, dtype=f, device=device)
    x, dx = features_with_tangent(H_in, dH_in, tp)
    theta = conditioning(net, prior, ts.params, ts.context, device)
    values = torch.tensor([[getattr(p, k) for k in NAMES] for p in ts.params], dtype=f,
                          device=device)
    return Tensors(net.pad(x), net.pad(dx), theta, values,
                   *(torch.as_tensor(a, dtype=f, device=device) for a in (ts.H, ts.P, ts.Psp)))


def loss_terms(net: WindowedNet, x, dx, theta, values, H, P, Psp, margins: Margins) -> dict:
    """Every loss term on a batch: padded inputs (B, 4, T + pad), targets (B, T)."""
    o, do = net.forward_with_tangent(x, dx, theta)
    out = to_physical(o, do, net.unpadded(x), net.unpadded(dx))
    tp = TorchParams(values, NAMES)
    ph = L.physics(out["H"], out["P"], out["Psp"], out["dH"], tp)
    terms = {
        "sup": torch.mean(((out["P"] - P) / 5.0) ** 2) + torch.mean(((out["Psp"] - Psp) / 5.0)
                                                                    ** 2)
        + torch.mean(((out["H"] - H) / 2.0) ** 2),
        "dyn": torch.mean(((out["dP"] - ph["fP"]) / 5.0) ** 2)
        + torch.mean(((out["dH"] - ph["fH_bpm"]) / 2.0) ** 2),
        "inq": L.loss_inq(ph["Y"], tp),
        "sat": L.loss_sat(ph["s"], margins.eps_sat),
        "degen": L.loss_degen(ph["D"], margins.eps_deg),
        "Psp_mae": torch.mean(torch.abs(out["Psp"] - Psp)).detach(),
    }
    return terms


def total_loss(terms: dict, cfg: AmortizedConfig):
    return terms["sup"] + cfg.w_dyn * terms["dyn"] + cfg.w_id * (
        terms["inq"] + terms["sat"] + terms["degen"])


def _crops(data: Tensors, rows, starts, length: int, pad: int):
    sl = [slice(int(a), int(a) + length) for a in starts]
    x = torch.stack([data.x[r, :, s.start:s.stop + pad] for r, s in zip(rows, sl, strict=True)])
    dx = torch.stack([data.dx[r, :, s.start:s.stop + pad]
                      for r, s in zip(rows, sl, strict=True)])
    tg = [torch.stack([getattr(data, k)[r, s] for r, s in zip(rows, sl, strict=True)])
          for k in ("H", "P", "Psp")]
    return x, dx, data.theta[rows], data.values[rows], *tg


def train_amortized(cfg: AmortizedConfig, progress: bool = True,
                    training_set: TrainingSet | None = None) -> tuple[WindowedNet, dict]:
    """Simulate the training set (unless given), train, return (net, info)."""
    from tqdm import tqdm

    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    device = pick_device(cfg.device)
    start = time.perf_counter()
    net = WindowedNet(cfg.width, cfg.dilations, cfg.causal,
                      N_CONTEXT if cfg.context else 0).to(device)
    prior = cfg.data.prior
    with tqdm(total=cfg.data.n_recordings + cfg.n_validation, desc="simulate training set",
              unit="rec", disable=not progress, leave=False) as bar:
        ts = training_set or simulate_training_set(cfg.data, cfg.seed, bar.update)
        val_cfg = DataConfig(**{**asdict(cfg.data), "prior": prior,
                                "n_recordings": cfg.n_validation})
        vs = simulate_training_set(val_cfg, cfg.seed + VALIDATION_OFFSET, bar.update)
    sim_seconds = time.perf_counter() - start
    train, val = to_tensors(ts, net, prior, device), to_tensors(vs, net, prior, device)
    pad = sum(net.receptive_padding())
    n, T = train.H.shape
    crop = min(cfg.crop, T)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda k: (cfg.lr_final / cfg.lr) + (
        1 - cfg.lr_final / cfg.lr) * 0.5 * (1 + math.cos(math.pi * min(k, cfg.steps)
                                                          / cfg.steps)))
    g = torch.Generator().manual_seed(cfg.seed)
    history, best = [], {"sup": math.inf, "state": None, "step": 0}

    def evaluate(step):
        net.eval()
        with torch.no_grad():
            sums = {}
            for a in range(0, val.H.shape[0], 16):
                b = slice(a, a + 16)
                t = loss_terms(net, val.x[b], val.dx[b], val.theta[b], val.values[b],
                               val.H[b], val.P[b], val.Psp[b], cfg.margins)
                for k, v in t.items():
                    sums[k] = sums.get(k, 0.0) + float(v) * val.H[b].shape[0]
        net.train()
        row = {"step": step, "seconds": time.perf_counter() - start,
               **{k: v / val.H.shape[0] for k, v in sums.items()}}
        history.append(row)
        if row["sup"] < best["sup"]:
            best.update(sup=row["sup"], step=step,
                        state={k: v.detach().clone() for k, v in net.state_dict().items()})
        return row

    evaluate(0)
    bar = tqdm(total=cfg.steps, desc="train amortized piisne", unit="step",
               disable=not progress)
    for step in range(1, cfg.steps + 1):
        rows = torch.randint(0, n, (cfg.batch_size,), generator=g)
        starts = torch.randint(0, T - crop + 1, (cfg.batch_size,), generator=g)
        batch = _crops(train, rows, starts, crop, pad)
        terms = loss_terms(net, *batch, cfg.margins)
        loss = total_loss(terms, cfg)
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.clip)
        opt.step()
        sched.step()
        bar.update(1)
        if step % cfg.eval_every == 0 or step == cfg.steps:
            row = evaluate(step)
            bar.set_postfix(loss=f"{float(loss.detach()):.3g}", val_sup=f"{row['sup']:.3g}",
                            val_Psp_mae=f"{row['Psp_mae']:.3g}")
    bar.close()
    if cfg.keep_best and best["state"] is not None:
        net.load_state_dict(best["state"])
    net.eval()
    info = {"history": history, "best_step": best["step"], "best_val_sup": best["sup"],
            "seconds": time.perf_counter() - start, "simulation_seconds": sim_seconds,
            "device": str(device), "threads": cfg.threads,
            "n_train_recordings": int(n), "dropped_draws": int(ts.dropped),
            "n_weights": int(sum(p.numel() for p in net.parameters()))}
    if net.n_context:
        info["context_range"] = {"names": list(CONTEXT_NAMES),
                                 "low": ts.context.min(axis=0).tolist(),
                                 "high": ts.context.max(axis=0).tolist()}
    return net, info
