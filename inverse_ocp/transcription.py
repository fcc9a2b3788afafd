"""Direct collocation of the inverse problem on a recording's grid, as a CasADi/IPOPT NLP.

Decision variables (scaled to O(1)):
    h = H / 100 bpm and p = P / 100 mmHg at the N samples (nodes);
    q = (P - P_sp) / 100 mmHg at every collocation point, so s = sigma(alpha_sp * 100 q) and
        the A_stab bound eps_sat <= s <= 1 - eps_sat is a simple bound on q;
    for "radau" also h, p at the collocation points inside each interval;
    slacks for the total variations (|dP_sp| <= z; "tv2+tv" has a pair for the slope changes
        and one for the steps) and for the Huber split.

Schemes:
    trapezoidal   collocation points = nodes; x_{k+1} - x_k = dt/2 (f_k + f_{k+1})
    radau(d)      d Radau IIA points per interval; the collocation polynomial through the node
                  and the d points matches f at each point; degree 1 is implicit Euler.

The data (H_m, weights), sigma, lambda, lambda_tv (the weight of the steps in "tv2+tv"), dt
and the prior mean m of P_sp (the regulariser acts on P_sp - m; :mod:`baroinv.inverse_ocp.prior`)
are NLP parameters: one build serves every
recording (or window) with the same number of samples, structure and model parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from baroinv.baroreflex.model.equations import baroreflex_activation, logit, rates
from baroinv.baroreflex.model.left_inverse import D as D_of
from baroinv.baroreflex.model.left_inverse import Y_of, admissible_s_interval
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.units import PLAUSIBLE_HR_BPM, bpm_to_hz
from baroinv.inverse_ocp.problem import OCPProblem, SolverOptions, TranscriptionConfig

SCALE_H = 100.0  # bpm
SCALE_P = 100.0  # mmHg


def radau_matrices(degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Radau IIA points tau_1..tau_d and C with C[r, j] = l_r'(tau_j), r = 0..d (tau_0 = 0)."""
    tau = np.r_[0.0, ca.collocation_points(degree, "radau")]
    C = np.zeros((degree + 1, degree + 1))
    for r in range(degree + 1):
        others = np.delete(tau, r)
        lagrange = np.poly1d(np.poly(others) / np.prod(tau[r] - others))
        C[r] = np.polyder(lagrange)(tau)
    return tau[1:], C[:, 1:]


@dataclass
class Layout:
    """Where each block of the decision vector sits."""

    N: int
    n_coll: int
    blocks: dict

    def take(self, x, name):
        a, b = self.blocks[name]
        return x[a:b]


class Transcription:
    """The NLP for ``N`` samples; call :meth:`solve` with data, weights, sigma, lambda, dt."""

    def __init__(self, N: int, problem: OCPProblem, transcription: TranscriptionConfig,
                 solver: SolverOptions, params: Parameters):
        self.N, self.params = N, params
        self.problem, self.scheme, self.solver_options = problem, transcription, solver
        self.radau = transcription.scheme == "radau"
        d = transcription.degree if self.radau else 0
        cfg = problem
        self.n_coll = (N - 1) * d if self.radau else N
        sizes = {"h": N, "p": N, "q": self.n_coll}
        if self.radau:
            sizes |= {"hc": self.n_coll, "pc": self.n_coll}
        if cfg.regularizer in ("tv", "tv2", "tv2+tv"):
            n_z = self.n_coll - (1 if cfg.regularizer == "tv" else 2)
            sizes |= {"z_up": n_z, "z_down": n_z}
        if cfg.regularizer == "tv2+tv":
            sizes |= {"y_up": self.n_coll - 1, "y_down": self.n_coll - 1}
        if cfg.loss == "huber":
            sizes |= {"v": N, "a": N}
        blocks, start = {}, 0
        for name, n in sizes.items():
            blocks[name] = (start, start + n)
            start += n
        self.layout = Layout(N, self.n_coll, blocks)
        self.n_x = start
        self._build()

    # ------------------------------------------------------------------ the mathematics
    def _build(self):
        cfg, p, L = self.problem, self.params, self.layout
        x = ca.MX.sym("x", self.n_x)
        Hm = ca.MX.sym("H_m", self.N)  # bpm
        w = ca.MX.sym("w", self.N)  # data weights (0 = artefact)
        sigma, lam, dt = ca.MX.sym("sigma"), ca.MX.sym("lambda"), ca.MX.sym("dt")
        lam_tv = ca.MX.sym("lambda_tv")  # weight of the TV term of "tv2+tv"
        mean = ca.MX.sym("mean", self.n_coll)  # prior mean of P_sp [mmHg]
        h, pn, q = L.take(x, "h"), L.take(x, "p"), L.take(x, "q")

        # states and input at the collocation points, in model units (s^-1, mmHg)
        if self.radau:
            hc, pc = L.take(x, "hc"), L.take(x, "pc")
        else:
            hc, pc = h, pn
        H = bpm_to_hz(SCALE_H * hc)
        P = SCALE_P * pc
        Psp = P - SCALE_P * q
        fH, fP = rates(H, P, Psp, p, xp=ca)
        fh, fp = fH * 60.0 / SCALE_H, fP / SCALE_P  # scaled rates

        g, lbg, ubg = [], [], []

        def constrain(expr, lo, hi):
            g.append(expr)
            n = expr.shape[0]
            lbg.append(np.full(n, lo))
            ubg.append(np.full(n, hi))

        # dynamics, hard: collocation defects = 0
        if self.radau:
            d = self.scheme.degree
            tau, C = radau_matrices(d)
            for node, col, f in ((h, hc, fh), (pn, pc, fp)):
                Z = ca.vertcat(ca.reshape(node[:-1], 1, self.N - 1),
                               ca.reshape(col, d, self.N - 1))
                slope = ca.mtimes(C.T, Z)  # d x (N-1): polynomial derivative * dt
                constrain(ca.vec(slope - dt * ca.reshape(f, d, self.N - 1)), 0.0, 0.0)
                constrain(node[1:] - ca.reshape(col, d, self.N - 1)[d - 1, :].T, 0.0, 0.0)
            gaps = np.diff(np.r_[0.0, tau])
            spacing = dt * ca.DM(np.tile(gaps, self.N - 1)[1:])  # between collocation points
        else:
            constrain(h[1:] - h[:-1] - dt / 2 * (fh[1:] + fh[:-1]), 0.0, 0.0)
            constrain(pn[1:] - pn[:-1] - dt / 2 * (fp[1:] + fp[:-1]), 0.0, 0.0)
            spacing = dt * ca.DM.ones(self.N - 1)

        # left-invertibility: -V_H <= Y <= beta_H, D(s, Y) >= eps_deg
        s = baroreflex_activation(P, Psp, p, xp=ca)
        Y = Y_of(H, fH, p)
        if self.scheme.li_constraints == "explicit":
            constrain(Y, -p.V_H, p.beta_H)
            constrain(D_of(s, Y, p), cfg.margins.eps_deg, np.inf)
        if cfg.M_sdot is not None:
            constrain((s[1:] - s[:-1]) / spacing, -cfg.M_sdot, cfg.M_sdot)
        if cfg.M_Ydot is not None:
            constrain((Y[1:] - Y[:-1]) / spacing, -cfg.M_Ydot, cfg.M_Ydot)

        # data fidelity: 1/2 int w rho(r) dt, r = (H - H_m) / sigma at the samples
        r = (SCALE_H * h - Hm) / sigma
        if cfg.loss == "huber":
            v, a = L.take(x, "v"), L.take(x, "a")  # r = (r - v) + v, a >= |v|
            constrain(a - v, 0.0, np.inf)
            constrain(a + v, 0.0, np.inf)
            J_data = dt * ca.sum1(0.5 * w * (r - v) ** 2 + cfg.huber_delta * a)
        else:
            J_data = dt * ca.sum1(0.5 * w * r**2)

        # regularisation of P_sp - m along the collocation points (mmHg, s)
        dev = Psp - mean
        dPsp = dev[1:] - dev[:-1]
        if cfg.regularizer in ("tv2", "tv2+tv"):
            # slope change between consecutive intervals, |d(dP_sp/dt)| summed = TV of slope
            slope = dPsp / spacing
            dslope = slope[1:] - slope[:-1]
            z_up, z_down = L.take(x, "z_up"), L.take(x, "z_down")
            constrain(dslope / SCALE_P - (z_up - z_down), 0.0, 0.0)
            J_reg = lam * SCALE_P * ca.sum1(z_up + z_down)
            if cfg.regularizer == "tv2+tv":
                # plus the total variation of P_sp itself: flat where the data allow
                y_up, y_down = L.take(x, "y_up"), L.take(x, "y_down")
                constrain(dPsp / SCALE_P - (y_up - y_down), 0.0, 0.0)
                J_reg = J_reg + lam_tv * SCALE_P * ca.sum1(y_up + y_down)
        elif cfg.regularizer == "tv":
            # dP_sp = z_up - z_down with z_up, z_down >= 0: at the optimum one of them is 0,
            # so sum(z_up + z_down) is the total variation
            z_up, z_down = L.take(x, "z_up"), L.take(x, "z_down")
            constrain(dPsp / SCALE_P - (z_up - z_down), 0.0, 0.0)
            J_reg = lam * SCALE_P * ca.sum1(z_up + z_down)
        else:
            J_reg = lam * ca.sum1(dPsp**2 / spacing)

        self.g_lb, self.g_ub = np.concatenate(lbg), np.concatenate(ubg)
        nlp = {"x": x, "p": ca.vertcat(Hm, w, sigma, lam, dt, mean, lam_tv), "f": J_data + J_reg,
               "g": ca.vertcat(*g)}
        opt = self.solver_options
        opts = {
            "print_time": opt.verbose,
            "ipopt.print_level": 5 if opt.verbose else 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": opt.max_iter,
            "ipopt.tol": opt.tol,
            "ipopt.linear_solver": "mumps",
            "ipopt.mumps_pivot_order": 0,  # AMD: near-linear factorisation cost in N
            "ipopt.min_refinement_steps": opt.min_refinement_steps,
            "ipopt.constr_mult_init_max": opt.constr_mult_init_max,
        }
        self.solver = ca.nlpsol("inverse_ocp", "ipopt", nlp, opts)
        #: (x, p) -> (f, g): the NLP's objective and constraint rows, for checks of the
        #: Laplace bands (:mod:`baroinv.inverse_ocp.uncertainty`) against finite differences
        self.objective_and_constraints = ca.Function("f_g", [x, nlp["p"]],
                                                     [nlp["f"], nlp["g"]])
        self.expressions = ca.Function("expressions", [x, nlp["p"]],
                                       [H, P, Psp, s, Y, D_of(s, Y, p), J_data, J_reg])
        self._bounds()

    def _bounds(self):
        cfg, p, L = self.problem, self.params, self.layout
        lbx, ubx = np.full(self.n_x, -np.inf), np.full(self.n_x, np.inf)

        def bound(name, lo, hi):
            if name in L.blocks:
                a, b = L.blocks[name]
                lbx[a:b], ubx[a:b] = lo, hi

        P_lo = (cfg.P_min if cfg.P_min is not None else 1.0) / SCALE_P
        for name in ("h", "hc"):
            bound(name, PLAUSIBLE_HR_BPM[0] / SCALE_H, PLAUSIBLE_HR_BPM[1] / SCALE_H)
        for name in ("p", "pc"):
            bound(name, P_lo, 400.0 / SCALE_P)
        bound("z_up", 0.0, np.inf)
        bound("z_down", 0.0, np.inf)
        bound("y_up", 0.0, np.inf)
        bound("y_down", 0.0, np.inf)
        eps = max(cfg.margins.eps_sat, 1e-9)
        s_lo, s_hi = eps, 1.0 - eps
        if self.scheme.li_constraints == "bounds":
            interval = admissible_s_interval(p, eps, cfg.margins.eps_deg)
            if interval is None:
                raise ValueError(f"A_stab is empty for eps_deg = {cfg.margins.eps_deg:g}")
            s_lo, s_hi = interval
        self.s_bounds = (s_lo, s_hi)
        bound("q", logit(s_lo) / p.alpha_sp / SCALE_P, logit(s_hi) / p.alpha_sp / SCALE_P)
        self.lbx, self.ubx = lbx, ubx

    # ------------------------------------------------------------------ solving
    def initial_guess(self, H_bpm, P, Psp, dt: float, mean=None) -> np.ndarray:
        """Decision vector from node trajectories (e.g. the algebraic inverse), step dt [s];
        ``mean`` the prior mean of P_sp at the nodes (the slacks start at R(P_sp - m))."""
        L, x0 = self.layout, np.zeros(self.n_x)
        x0[slice(*L.blocks["h"])] = H_bpm / SCALE_H
        x0[slice(*L.blocks["p"])] = P / SCALE_P
        q_nodes = (P - Psp) / SCALE_P
        if self.radau:
            x0[slice(*L.blocks["q"])] = self._to_collocation_points(q_nodes)
            x0[slice(*L.blocks["hc"])] = self._to_collocation_points(H_bpm) / SCALE_H
            x0[slice(*L.blocks["pc"])] = self._to_collocation_points(P) / SCALE_P
        else:
            x0[slice(*L.blocks["q"])] = q_nodes
        if "z_up" in L.blocks:
            dev = self._at_collocation_points(x0) - self.mean_at_collocation_points(mean)
            step = np.diff(dev) / SCALE_P
            if "y_up" in L.blocks:
                x0[slice(*L.blocks["y_up"])] = np.maximum(step, 0.0) + 1e-6
                x0[slice(*L.blocks["y_down"])] = np.maximum(-step, 0.0) + 1e-6
            if self.problem.regularizer in ("tv2", "tv2+tv"):
                step = np.diff(step / (dt * self._spacing_fraction(step.size)))
            x0[slice(*L.blocks["z_up"])] = np.maximum(step, 0.0) + 1e-6
            x0[slice(*L.blocks["z_down"])] = np.maximum(-step, 0.0) + 1e-6
        if "a" in L.blocks:
            x0[slice(*L.blocks["a"])] = 1e-6
        return np.clip(x0, self.lbx, self.ubx)

    def _spacing_fraction(self, n: int) -> np.ndarray:
        """Spacing of the first ``n`` consecutive collocation-point pairs, in units of dt."""
        if not self.radau:
            return np.ones(n)
        tau, _ = radau_matrices(self.scheme.degree)
        return np.tile(np.diff(np.r_[0.0, tau]), self.N)[1 : n + 1]

    def _at_collocation_points(self, x):
        L = self.layout
        P = (x[slice(*L.blocks["pc"])] if self.radau else x[slice(*L.blocks["p"])]) * SCALE_P
        return P - x[slice(*L.blocks["q"])] * SCALE_P

    def _to_collocation_points(self, node_values) -> np.ndarray:
        """Node values interpolated linearly to the Radau collocation points."""
        tau, _ = radau_matrices(self.scheme.degree)
        t_nodes = np.arange(self.N, dtype=float)
        return np.interp((t_nodes[:-1, None] + tau[None, :]).ravel(), t_nodes, node_values)

    def mean_at_collocation_points(self, mean_nodes) -> np.ndarray:
        """The prior mean [mmHg] at the collocation points from its node values (None: 0)."""
        if mean_nodes is None:
            return np.zeros(self.n_coll)
        mean_nodes = np.asarray(mean_nodes, float)
        return self._to_collocation_points(mean_nodes) if self.radau else mean_nodes

    def parameters(self, H_m_bpm, weights, sigma_bpm, lam, dt, mean=None,
                   lam_tv=0.0) -> np.ndarray:
        """The NLP's parameter vector; ``mean`` is the prior mean of P_sp at the nodes,
        ``lam_tv`` the weight of the TV term of "tv2+tv" (unused by the others)."""
        return np.r_[H_m_bpm, weights, sigma_bpm, lam, dt,
                     self.mean_at_collocation_points(mean), lam_tv]

    def solve(self, H_m_bpm, weights, sigma_bpm, lam, dt, x0, mean=None, lam_tv=0.0) -> dict:
        par = self.parameters(H_m_bpm, weights, sigma_bpm, lam, dt, mean, lam_tv)
        res = self.solver(x0=x0, p=par, lbx=self.lbx, ubx=self.ubx, lbg=self.g_lb, ubg=self.g_ub)
        stats = self.solver.stats()
        x = np.asarray(res["x"]).ravel()
        H, P, Psp, s, Y, D, J_data, J_reg = (np.asarray(v).ravel() for v in
                                            self.expressions(x, par))
        out = {
            "x": x,
            "lam_g": np.asarray(res["lam_g"]).ravel(),  # multipliers: for credible bands
            "lam_x": np.asarray(res["lam_x"]).ravel(),
            "success": bool(stats["success"]),
            "return_status": stats["return_status"],
            "iterations": int(stats["iter_count"]),
            "objective_data": float(J_data[0]),
            "objective_reg": float(J_reg[0]),
            "H_bpm": SCALE_H * x[slice(*self.layout.blocks["h"])],
            "P": SCALE_P * x[slice(*self.layout.blocks["p"])],
            "coll": {"P": P, "Psp": Psp, "s": s, "Y": Y, "D": D},
            "mean": None if mean is None else np.asarray(mean, float),  # None: m = 0
        }
        out.update(self.at_nodes(out["coll"]))
        return out

    def at_nodes(self, coll: dict) -> dict:
        """Collocation-point quantities (Psp, s, Y, D) at the nodes."""
        if not self.radau:
            return {k: coll[k] for k in ("Psp", "s", "Y", "D")}
        d = self.scheme.degree
        # node k+1 is the last Radau point of interval k; node 0 takes interval 0's first
        out = {}
        for k in ("Psp", "s", "Y", "D"):
            m = coll[k].reshape(self.N - 1, d)
            out[k] = np.r_[m[0, 0], m[:, d - 1]]
        return out

    def active_fractions(self, sol: dict, tol: float = 1e-6) -> dict:
        """Fraction of collocation points where each inequality is (nearly) active."""
        cfg, p, c = self.problem, self.params, sol["coll"]
        s_lo, s_hi = self.s_bounds
        out = {
            "s_lower_bound": float(np.mean(c["s"] <= s_lo * (1 + 1e-3) + tol)),
            "s_upper_bound": float(np.mean(c["s"] >= 1 - (1 - s_hi) * (1 + 1e-3) - tol)),
            "Y_lower_-V_H": float(np.mean(c["Y"] <= -p.V_H + 1e-6)),
            "Y_upper_beta_H": float(np.mean(c["Y"] >= p.beta_H - 1e-6)),
            "D_lower_eps_deg": float(np.mean(c["D"] <= cfg.margins.eps_deg + 1e-6)),
        }
        if cfg.P_min is not None:
            out["P_lower_P_min"] = float(np.mean(c["P"] <= cfg.P_min + 1e-4))
        return out


_CACHE: dict = {}


def transcription_for(N: int, cfg, params: Parameters) -> tuple[Transcription, bool]:
    """The NLP for ``N`` samples of ``cfg`` (an OCPConfig) and ``params``, built once per
    process and keyed on exactly what it is built from. Returns (nlp, was_cached)."""
    nlp_parts = cfg.nlp_key()
    key = (N, *nlp_parts, params)
    if key in _CACHE:
        return _CACHE[key], True
    if len(_CACHE) > 8:
        _CACHE.clear()
    _CACHE[key] = Transcription(N, *nlp_parts, params)
    return _CACHE[key], False
