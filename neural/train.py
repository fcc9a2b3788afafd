"""Training PIISNE: the paper's protocol verbatim, and the default recipe.

    recipe "paper":       Adam lr 0.1, batch 1500, <= 95 epochs, early stopping on the
                          validation monitor (improvement > 1e-2 relative, patience 20)
    recipe "adam_lbfgs":  ``adam_epochs`` epochs of Adam (lr 1e-2, batch 1500), then
                          full-batch L-BFGS (strong Wolfe) for up to ``lbfgs_iterations``,
                          checked every ``check_every`` iterations. A line search needs a
                          fixed objective (with w_phys recomputed at every evaluation the
                          value is identically 2 L_data), so w_phys is computed by the paper's
                          rule once, after the Adam warm-up, and held ("frozen"). Refreshing
                          it between blocks ("refresh") makes it grow like 1 / L_dyn and
                          drives H_hat to a constant: measured, every run collapsed.

Virtual quasi-static points (``virtual_points``, time_input "none" only, off by default):
heart rates spread over the model's reachable band with dh_norm/dt = 0, where the data term
asks H_hat = H and the physics terms apply as everywhere. For a constant H the model has
exactly one equilibrium (P, P_sp), so these points pin the learned map to it where the
recording has no data. Measured (README, "PIISNE"): they remove the worst cross-subject
outliers but cost accuracy inside the training range; placing them only outside the
training range was worse still. Hence off by default.

The monitor for early stopping and checkpoint selection is the unweighted sum
L_data + L_dyn + L_ID on the validation samples (with w_phys detached the weighted total is
just 2 L_data, which ignores the physics). Samples are the first ``train_samples`` of the
recording; the rest is held out (validation); a recording without a rest uses its last
10 % for validation. A run whose H_hat collapses to a constant (std below 20 % of the data's,
which satisfies the ODE residual while L_data stays at var(H)) raises
:class:`TrainingCollapsed`.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Literal, get_args

import torch
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.neural import losses as L
from baroinv.neural.inputs import Inputs, Normalisation, make_inputs, normalisation_from
from baroinv.neural.network import P_SCALE, PIISNENet, to_physical

Recipe = Literal["adam_lbfgs", "paper"]
RECIPES = get_args(Recipe)


class TrainingCollapsed(RuntimeError):
    """H_hat collapsed to a constant; ``info`` holds the training history."""

    def __init__(self, message: str, info: dict):
        super().__init__(message)
        self.info = info


@dataclass(frozen=True)
class PIISNEConfig:
    """Settings of the neural estimator (see module docstrings for each piece)."""

    recipe: Recipe = "adam_lbfgs"
    seed: int = 0
    train_samples: int = 7500
    time_input: Literal["none", "normalised"] = "none"
    filter_window_s: float = 12.0
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    margins: Margins = field(default_factory=Margins)
    P_min: float | None = 60.0
    use_li_loss: bool = True
    virtual_points: int = 0
    lambda_sat: float = 1.0
    sat_form: Literal["two_sided", "printed"] = "two_sided"
    lambda_std: float = 0.0
    batch_size: int = 1500
    adam_lr: float = 1e-2
    adam_epochs: int = 1
    lbfgs_iterations: int = 500
    lbfgs_w_phys: Literal["frozen", "refresh"] = "frozen"
    check_every: int = 25
    paper_lr: float = 0.1
    paper_max_epochs: int = 95
    paper_patience: int = 20
    paper_min_rel_improvement: float = 1e-2
    device: str = "auto"
    threads: int = 1

    def __post_init__(self):
        if self.recipe not in RECIPES:
            raise ValueError(f"recipe must be one of {RECIPES}")
        if self.time_input not in ("none", "normalised"):
            raise ValueError("time_input must be 'none' or 'normalised'")
        if self.sat_form not in ("two_sided", "printed"):
            raise ValueError("sat_form must be 'two_sided' or 'printed'")
        if self.lbfgs_w_phys not in ("frozen", "refresh"):
            raise ValueError("lbfgs_w_phys must be 'frozen' or 'refresh'")
        if self.train_samples < 50:
            raise ValueError("train_samples must be >= 50")
        for name in ("batch_size", "check_every", "threads", "paper_max_epochs"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("adam_lr", "paper_lr", "filter_window_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")

    @classmethod
    def paper(cls, **changes) -> PIISNEConfig:
        """The paper's configuration verbatim (time input, printed L_sat, Adam protocol).

        The paper gives no value for lambda_std; 0.01 is used.
        """
        return cls(**{"recipe": "paper", "time_input": "normalised", "sat_form": "printed",
                      "lambda_std": 0.01, **changes})

    def to_dict(self) -> dict:
        return asdict(self)


def pick_device(name: str) -> torch.device:
    """"auto" (CUDA when present, else CPU), "cpu", or "cuda[:k]" (must be available)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {name!r} requested but this torch sees no CUDA device; "
                         "use 'auto' or 'cpu'")
    return device


def _tensors(inp: Inputs, device):
    f = torch.float32
    return (torch.as_tensor(inp.x, dtype=f, device=device),
            torch.as_tensor(inp.dx_dt, dtype=f, device=device),
            torch.as_tensor(inp.H, dtype=f, device=device))


def loss_terms(net, x, v, H, norm: Normalisation, cfg: PIISNEConfig, p: Parameters) -> dict:
    """Every loss term on one batch (see losses.py)."""
    out, dout = net.forward_with_tangent(x, v)
    H_hat, P_hat, Psp_hat = to_physical(out, norm.H_mean, norm.H_std)
    dH = norm.H_std * dout[:, 0]
    dP = P_SCALE * dout[:, 1]
    ph = L.physics(H_hat, P_hat, Psp_hat, dH, p)
    zero = H_hat.new_zeros(())
    use = cfg.use_li_loss
    terms = {
        "data": L.loss_data(H_hat, H),
        "dyn": L.loss_dyn(dH, dP, ph["fH_bpm"], ph["fP"]),
        "inq": L.loss_inq(ph["Y"], p) if use else zero,
        "sat": L.loss_sat(ph["s"], cfg.margins.eps_sat, cfg.lambda_sat, cfg.sat_form)
        if use else zero,
        "degen": L.loss_degen(ph["D"], cfg.margins.eps_deg) if use else zero,
        "P": L.loss_pressure_floor(P_hat, cfg.P_min) if use else zero,
        "std": L.std_logit(ph["s"]) if cfg.lambda_std else zero,
    }
    terms["ID"] = terms["inq"] + terms["sat"] + terms["degen"] + terms["P"]
    return terms


def adaptive_weight(terms: dict) -> torch.Tensor:
    """w_phys = L_data / (L_dyn + L_ID), detached."""
    return (terms["data"] / (terms["dyn"] + terms["ID"] + 1e-12)).detach()


def total_loss(terms: dict, cfg: PIISNEConfig, w_phys=None):
    """L_data + w_phys (L_dyn + L_ID) - lambda_std std(logit s); w_phys adaptive if None."""
    w = adaptive_weight(terms) if w_phys is None else w_phys
    return terms["data"] + w * (terms["dyn"] + terms["ID"]) - cfg.lambda_std * terms["std"]


def monitor(terms: dict) -> float:
    return float(terms["data"] + terms["dyn"] + terms["ID"])


def split(rec: Recording, n_train: int) -> tuple[Recording, Recording | None]:
    """First ``n_train`` samples for training, the rest (if any) held out."""
    if len(rec) > n_train + 20:
        return rec.slice(0, n_train), rec.slice(n_train, len(rec), rec.name + "_heldout")
    return rec, None


def fit_network(recordings: list[Recording], cfg: PIISNEConfig, p: Parameters,
                progress: bool = True) -> tuple[PIISNENet, Normalisation, dict]:
    """Train one network on ``recordings`` (their first ``train_samples`` each)."""
    from tqdm import tqdm

    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    device = pick_device(cfg.device)
    train_parts, val_parts = [], []
    for rec in recordings:
        tr, held = split(rec, cfg.train_samples)
        if held is None:
            k = int(0.9 * len(tr))
            tr, held = tr.slice(0, k), tr.slice(k, len(tr), tr.name + "_val")
        train_parts.append(tr)
        val_parts.append(held)
    norm = normalisation_from(train_parts, cfg.preprocess, cfg.filter_window_s)

    def cat(parts):
        ins = [make_inputs(r, norm, cfg.preprocess, cfg.filter_window_s, cfg.time_input)
               for r in parts]
        return tuple(torch.cat(z) for z in zip(*(_tensors(i, device) for i in ins),
                                                 strict=True))

    xt, vt, Ht = cat(train_parts)
    xv, vv, Hv = cat(val_parts)
    if cfg.virtual_points and cfg.time_input == "none":
        lo, hi = p.reachable_band_bpm()
        Hq = torch.linspace(lo + 0.5, hi - 0.5, cfg.virtual_points, device=device)
        xq = torch.stack([torch.zeros_like(Hq), (Hq - norm.H_mean) / norm.H_std], 1)
        xt, vt, Ht = (torch.cat([xt, xq]), torch.cat([vt, torch.zeros_like(xq)]),
                      torch.cat([Ht, Hq]))
    net = PIISNENet().to(device)
    history = []
    best = {"monitor": math.inf, "state": None, "step": 0}
    start = time.perf_counter()

    def evaluate(step, phase):
        with torch.no_grad():
            tv = loss_terms(net, xv, vv, Hv, norm, cfg, p)
        m = monitor(tv)
        row = {"step": step, "phase": phase, "monitor": m, "seconds": time.perf_counter() - start,
               **{k: float(v) for k, v in tv.items()}}
        history.append(row)
        if m < best["monitor"]:
            best.update(monitor=m, step=step,
                        state={k: v.detach().clone() for k, v in net.state_dict().items()})
        return row

    bar = tqdm(desc="train piisne", unit="step", disable=not progress, leave=False)

    def show(row):
        bar.set_postfix(data=f"{row['data']:.3g}", dyn=f"{row['dyn']:.3g}",
                        ID=f"{row['ID']:.3g}", val=f"{row['monitor']:.4g}")

    def adam_epochs(lr, epochs, patience=None, min_rel=None):
        opt = torch.optim.Adam(net.parameters(), lr=lr)
        n = xt.shape[0]
        g = torch.Generator(device="cpu").manual_seed(cfg.seed)
        stale, ref = 0, math.inf
        for epoch in range(epochs):
            order = torch.randperm(n, generator=g)
            for a in range(0, n, cfg.batch_size):
                idx = order[a:a + cfg.batch_size].to(device)
                opt.zero_grad()
                total_loss(loss_terms(net, xt[idx], vt[idx], Ht[idx], norm, cfg, p),
                           cfg).backward()
                opt.step()
                bar.update(1)
            row = evaluate(epoch + 1, "adam")
            show(row)
            if patience is not None:
                if row["monitor"] < ref * (1 - min_rel):
                    ref, stale = row["monitor"], 0
                else:
                    stale += 1
                    if stale >= patience:
                        break

    if cfg.recipe == "paper":
        adam_epochs(cfg.paper_lr, cfg.paper_max_epochs, cfg.paper_patience,
                    cfg.paper_min_rel_improvement)
    else:
        adam_epochs(cfg.adam_lr, cfg.adam_epochs)
        opt = torch.optim.LBFGS(net.parameters(), lr=1.0, max_iter=cfg.check_every,
                                history_size=50, line_search_fn="strong_wolfe",
                                tolerance_grad=1e-9, tolerance_change=1e-12)

        w_block = [None]

        def closure():
            opt.zero_grad()
            loss = total_loss(loss_terms(net, xt, vt, Ht, norm, cfg, p), cfg, w_block[0])
            loss.backward()
            return loss

        done = 0
        while done < cfg.lbfgs_iterations:
            if w_block[0] is None or cfg.lbfgs_w_phys == "refresh":
                with torch.no_grad():
                    w_block[0] = adaptive_weight(loss_terms(net, xt, vt, Ht, norm, cfg, p))
            before = opt.state[opt._params[0]].get("n_iter", 0)
            opt.step(closure)
            after = opt.state[opt._params[0]].get("n_iter", 0)
            done += cfg.check_every
            bar.update(after - before)
            show(evaluate(cfg.adam_epochs + done, "lbfgs"))
            if after - before == 0:  # no progress possible at this weight: converged
                break
    bar.close()
    if best["state"] is not None:
        net.load_state_dict(best["state"])
    with torch.no_grad():
        out = net(xt)
        H_hat = to_physical(out, norm.H_mean, norm.H_std)[0]
    ratio = float(H_hat.std() / (Ht.std() + 1e-9))
    info = {"history": history, "best_step": best["step"], "best_monitor": best["monitor"],
            "seconds": time.perf_counter() - start, "H_std_ratio": ratio,
            "device": str(device), "n_train": int(xt.shape[0]), "n_val": int(xv.shape[0])}
    if not ratio > 0.2:
        raise TrainingCollapsed(
            f"training collapsed: H_hat is nearly constant (std {ratio:.2f} x that of the data; "
            f"seed {cfg.seed}); try another seed or the default recipe", info)
    return net, norm, info
