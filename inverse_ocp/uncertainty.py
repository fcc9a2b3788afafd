"""Laplace credible bands of the OCP estimate: the KKT system at the solution, a banded factor
and its selected inverse.

The OCP minimises F = J_data + J_reg subject to the collocated dynamics c(v) = 0 and bounds.
Read ``exp(-F / dt)`` as a posterior (the data term is then exactly the Gaussian likelihood
sum w (H - H_m)^2 / (2 sigma^2); the regulariser is the prior) restricted to the manifold
c(v) = 0 and to the active bounds. Its Laplace approximation at the optimum v* is the Gaussian
whose covariance is the reduced inverse

    Sigma = Z (Z^T W Z)^{-1} Z^T,  W = Hessian of the Lagrangian (F + mu^T c) / dt,

with Z a basis of the null space of the Jacobian of the active constraints (dynamics rows and
the bounds that hold at v*). It is computed without forming Z: ``(W + rho A^T A)^{-1}`` tends
to Sigma as rho grows (error O(1 / rho)), and with the nodes' variables ordered by time,
(h_k, p_k, q_k), that matrix is banded (upper bandwidth 8 for the second-difference prior).
A banded Cholesky factor and the Takahashi recursion give exactly the entries of its inverse
inside the band, which hold every marginal needed here: var(P_k) = 100^2 Sigma_pp and
var(P_sp,k) = 100^2 (Sigma_pp - 2 Sigma_pq + Sigma_qq); cost O(N), no dense matrix.

The TV / TV2 prior is not smooth: at a TV2 optimum most slope changes are exactly zero, where
|d| has no curvature and the Laplace approximation does not exist. It is replaced by its
locally quadratic majoriser at v* (the iteratively-reweighted-least-squares surrogate):
|d| ~ d^2 / (2 max(|d*|, eps)) + const, i.e. a Gaussian prior of weight
lambda / max(|d*_k|, eps) on each slope change, eps = ``tv_smoothing`` x RMS(d*)
(the RMS slope change of the solution itself, so eps has the units and scale of the data).
The resulting spread is multiplied by ``scale`` (a calibration factor fitted on simulations,
:mod:`baroinv.comparisons.bench.bands`) before the Gaussian quantile is applied.

Only the trapezoidal scheme with least-squares data (the defaults) is supported; any other
transcription returns None and the estimate says that it carries no band.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from baroinv.baroreflex.model.equations import rates
from baroinv.baroreflex.model.units import bpm_to_hz
from baroinv.inverse_ocp.transcription import SCALE_H, SCALE_P, Transcription
from scipy import sparse
from scipy.linalg import LinAlgError, cholesky_banded
from scipy.stats import norm

#: upper bandwidth of the banded precision with (h, p, q) per node and a 3-node prior stencil
BANDWIDTH = 8
#: a bound is active when its multiplier exceeds this fraction of the largest multiplier
ACTIVE_BOUND_TOL = 1e-6


def band_supported(nlp: Transcription) -> str | None:
    """None when bands can be computed for ``nlp``, else the reason they cannot."""
    if nlp.radau:
        return "credible bands are implemented for the trapezoidal scheme only"
    if nlp.problem.loss != "least_squares":
        return "credible bands are implemented for the least-squares loss only"
    return None


def node_derivatives(nlp: Transcription):
    """CasADi Function of one node's scaled (h, p, q) -> (f, df, d2f_h, d2f_p): the scaled
    rates (fh, fp), their 2x3 Jacobian and each rate's 3x3 Hessian; mapped over N nodes."""
    cached = getattr(nlp, "_band_node_fn", None)
    if cached is not None:
        return cached
    z = ca.SX.sym("z", 3)
    H = bpm_to_hz(SCALE_H * z[0])
    P = SCALE_P * z[1]
    fH, fP = rates(H, P, P - SCALE_P * z[2], nlp.params, xp=ca)
    f = ca.vertcat(fH * 60.0 / SCALE_H, fP / SCALE_P)
    fn = ca.Function("node", [z], [f, ca.jacobian(f, z), ca.hessian(f[0], z)[0],
                                   ca.hessian(f[1], z)[0]])
    nlp._band_node_fn = fn.map(nlp.N, "serial")
    return nlp._band_node_fn


def _block_diagonal(blocks: np.ndarray):
    """Sparse block-diagonal matrix of the N x 3 x 3 array ``blocks`` (node k's block at
    rows and columns 3k .. 3k + 2)."""
    N = blocks.shape[0]
    base = 3 * np.arange(N)[:, None, None]
    i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    rows, cols = np.broadcast_to(base + i, blocks.shape), np.broadcast_to(base + j, blocks.shape)
    return sparse.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())),
                             shape=(3 * N, 3 * N))


def _difference_rows(N: int, order: int, dt: float):
    """The P_sp differences the NLP's regulariser weighs, as a sparse matrix over the 3N node
    variables (P_sp = 100 (p - q)): order 1 the steps dP_sp [mmHg], order 2 the slope changes
    (P_sp,k+2 - 2 P_sp,k+1 + P_sp,k) / dt [mmHg/s]."""
    stencil = np.array([-1.0, 1.0]) if order == 1 else np.array([1.0, -2.0, 1.0]) / dt
    n_rows = N - order
    rows, cols, vals = [], [], []
    for j, c in enumerate(stencil):
        k = np.arange(n_rows)
        for offset, sign in ((1, 1.0), (2, -1.0)):  # p (+), q (-)
            rows.append(k)
            cols.append(3 * (k + j) + offset)
            vals.append(np.full(n_rows, sign * c * SCALE_P))
    return sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                     np.concatenate(cols))),
                             shape=(n_rows, 3 * N))


def _mean_differences(mean, order: int, dt: float):
    """The prior mean's differences in the regulariser's units (0 without a mean)."""
    if mean is None:
        return 0.0
    d = np.diff(np.asarray(mean, float), order)
    return d if order == 1 else d / dt


def precision_parts(nlp: Transcription, sol: dict, H_m, weights, sigma, lam, dt,
                    tv_smoothing: float, curvature: bool = True, lam_tv: float = 0.0):
    """(W, A, active): the Hessian of the Lagrangian / dt over the node variables (with the
    locally quadratic prior), the Jacobian of the dynamics rows, and the indices of the
    node variables on an active bound. ``lam`` is the NLP's lambda parameter (R's weight),
    ``lam_tv`` its weight of the TV term of "tv2+tv"."""
    N, L = nlp.N, nlp.layout
    x = sol["x"]
    V = np.column_stack([x[slice(*L.blocks[k])] for k in ("h", "p", "q")])  # N x 3
    f, df, d2h, d2p = (np.asarray(m) for m in node_derivatives(nlp)(V.T))
    df = df.reshape(2, N, 3).transpose(1, 0, 2)  # N x 2 x 3: node k's Jacobian
    n = 3 * N

    # data term / dt: w (100 h - H_m)^2 / (2 sigma^2)
    diag = np.zeros(n)
    diag[0::3] = np.asarray(weights, float) * (SCALE_H / sigma) ** 2
    W = sparse.diags(diag)

    # constraint curvature: rows h_{k+1} - h_k - dt/2 (f_k + f_{k+1}); multipliers / dt
    if curvature:
        mu = np.asarray(sol["lam_g"], float)[: 2 * (N - 1)] / dt
        blocks = []
        for m, d2 in ((mu[: N - 1], d2h), (mu[N - 1:], d2p)):
            node_mu = np.r_[0.0, m] + np.r_[m, 0.0]
            hess = d2.reshape(3, N, 3).transpose(1, 0, 2)  # N x 3 x 3
            blocks.append(-0.5 * dt * node_mu[:, None, None] * hess)
        W = W + _block_diagonal(blocks[0] + blocks[1])

    # the prior, locally quadratic at the solution
    reg = nlp.problem.regularizer
    terms = {"tv2": ((2, lam),), "tv2+tv": ((2, lam), (1, lam_tv))}.get(reg, ((1, lam),))
    for order, weight_of_term in terms:
        R = _difference_rows(N, order, dt)
        d = R @ V.ravel() - _mean_differences(sol.get("mean"), order, dt)
        if reg == "quadratic":
            weight = np.full(d.size, 2.0 * weight_of_term / dt / dt)  # lam sum dP^2 / dt, / dt
        else:
            eps = max(tv_smoothing * float(np.sqrt(np.mean(d**2))), 1e-12)
            weight = weight_of_term / dt / np.maximum(np.abs(d), eps)
        W = W + R.T @ sparse.diags(weight) @ R

    # Jacobian of the dynamics rows over the node variables
    rows, cols, vals = [], [], []
    k = np.arange(N - 1)
    for r, state in enumerate((0, 1)):  # h rows, then p rows
        for node, sign in ((k + 1, 1.0), (k, -1.0)):
            for c in range(3):
                rows.append(r * (N - 1) + k)
                cols.append(3 * node + c)
                vals.append((sign if c == state else 0.0) - 0.5 * dt * df[node, r, c])
    A = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(2 * (N - 1), n))

    lam_x = np.abs(np.asarray(sol["lam_x"], float))
    node_lam = np.column_stack([lam_x[slice(*L.blocks[k])] for k in ("h", "p", "q")]).ravel()
    active = np.flatnonzero(node_lam > ACTIVE_BOUND_TOL * max(node_lam.max(), 1.0))
    return W.tocsr(), A, active


def _banded_upper(M, u: int) -> np.ndarray:
    """Upper band storage of symmetric sparse ``M`` (scipy's ab[u + i - j, j] = M[i, j])."""
    n = M.shape[0]
    ab = np.zeros((u + 1, n))
    for off in range(u + 1):
        ab[u - off, off:] = M.diagonal(off)
    return ab


def band_inverse(ab: np.ndarray, block: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal and first super-diagonal of M^{-1} for SPD banded M (upper storage ``ab``),
    by the Takahashi recursion on its Cholesky factor U (M = U^T U).

    The recursion runs over blocks of ``block`` rows (one node's (h, p, q) by default), from
    the last block up: with U_kk the diagonal block of U, O_k the blocks right of it and S the
    inverse over the next blocks,  Sigma_k,next = -U_kk^-1 O_k S  and
    Sigma_kk = U_kk^-1 U_kk^-T - U_kk^-1 O_k Sigma_next,k."""
    u, n = ab.shape[0] - 1, ab.shape[1]
    m = block
    nb = -(-n // m)  # blocks; the last one is padded with identity rows
    B = (m - 1 + u) // m  # blocks right of the diagonal reached by the band
    padded = np.zeros((u + 1, nb * m))
    padded[:, :n] = ab
    padded[u, n:] = 1.0
    # zero columns past the end: the blocks of the last rows read up to B + 1 blocks ahead
    U = np.concatenate([cholesky_banded(padded, lower=False),
                        np.zeros((u + 1, (B + 1) * m))], axis=1)
    # R[k, r, c] = U[m k + r, m k + c], c < m (B + 1)
    R = np.zeros((nb, m, m * (B + 1)))
    starts = m * np.arange(nb)
    for r in range(m):
        for d in range(u + 1):
            R[:, r, r + d] = U[u - d, starts + r + d]
    U_inv = np.linalg.inv(R[:, :, :m])
    X = U_inv @ R[:, :, m:]  # nb x m x mB
    G = U_inv @ U_inv.transpose(0, 2, 1)
    diag_blocks = np.empty((nb, m, m))
    across = np.empty(nb)  # Sigma[m k + m - 1, m k + m]
    S = np.zeros((m * B, m * B))
    shifted = np.zeros_like(S)
    keep = m * (B - 1)
    for k in range(nb - 1, -1, -1):
        T = -X[k] @ S  # Sigma over (block k, next B blocks)
        Skk = G[k] - X[k] @ T.T
        Skk += Skk.T  # symmetric by construction: roundoff asymmetry would grow
        Skk *= 0.5
        diag_blocks[k] = Skk
        across[k] = T[m - 1, 0]
        shifted[:m, :m] = Skk
        shifted[:m, m:] = T[:, :keep]
        shifted[m:, :m] = T[:, :keep].T
        shifted[m:, m:] = S[:keep, :keep]
        S, shifted = shifted, S
    var = np.diagonal(diag_blocks, axis1=1, axis2=2).ravel()
    cov1 = np.concatenate([np.diagonal(diag_blocks, 1, axis1=1, axis2=2),
                           across[:, None]], axis=1).ravel()
    return var[:n], cov1[:n]


def reduced_covariance_dense(W, A, active) -> np.ndarray:
    """Z (Z^T W Z)^{-1} Z^T with Z a null-space basis of [A; e_active] (dense; for tests)."""
    W = W.toarray() if sparse.issparse(W) else np.asarray(W)
    A = A.toarray() if sparse.issparse(A) else np.asarray(A)
    E = np.eye(W.shape[0])[np.asarray(active, int)]
    C = np.vstack([A, E]) if E.size else A
    _, sv, vt = np.linalg.svd(C)
    rank = int(np.sum(sv > 1e-10 * sv.max()))
    Z = vt[rank:].T
    return Z @ np.linalg.solve(Z.T @ W @ Z, Z.T)


def node_marginals(W, A, active, rho_factor: float = 1e6) -> tuple[np.ndarray, np.ndarray]:
    """Standard deviations [mmHg] of P and P_sp at the nodes under the Laplace posterior
    (penalised banded precision, see the module docstring)."""
    n = W.shape[0]
    rho = rho_factor * max(float(np.abs(W.diagonal()).max()), 1.0)
    M = W + rho * (A.T @ A)
    if len(active):
        M = M + sparse.csr_matrix((np.full(len(active), rho), (active, active)), shape=(n, n))
    var, cov1 = band_inverse(_banded_upper(M.tocsr(), BANDWIDTH))
    v_p, v_q, c_pq = var[1::3], var[2::3], cov1[1::3]
    sd_P = SCALE_P * np.sqrt(np.maximum(v_p, 0.0))
    sd_Psp = SCALE_P * np.sqrt(np.maximum(v_p + v_q - 2.0 * c_pq, 0.0))
    return sd_P, sd_Psp


def laplace_sd(nlp: Transcription, sol: dict, H_m, weights, sigma, lam, dt,
               tv_smoothing: float, lam_tv: float = 0.0) -> tuple[np.ndarray, np.ndarray, str]:
    """(sd_P, sd_Psp, hessian) at the nodes [mmHg] for one solved window. ``hessian`` says
    which Hessian was used: the exact Lagrangian one, or Gauss-Newton (without the
    constraint curvature) where the former is not positive definite on the null space."""
    for curvature, name in ((True, "lagrangian"), (False, "gauss-newton")):
        W, A, active = precision_parts(nlp, sol, H_m, weights, sigma, lam, dt, tv_smoothing,
                                       curvature, lam_tv)
        try:
            sd_P, sd_Psp = node_marginals(W, A, active)
        except LinAlgError:
            continue
        return sd_P, sd_Psp, name
    raise LinAlgError("the Laplace precision is not positive definite")


def central_band(values, sd, level: float, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of the central ``level`` Gaussian band of half-width z scale sd."""
    z = float(norm.ppf(0.5 + level / 2.0)) * scale
    return values - z * sd, values + z * sd


class BandAccumulator:
    """Blends the per-window standard deviations of a windowed solve into node arrays, the
    same way the estimates are blended; skipped (``reason`` set) when bands are off or not
    supported by the transcription."""

    def __init__(self, nlp: Transcription, options, N: int):
        self.options = options
        self.reason = None if options.level > 0 else "off"
        if self.reason is None:
            self.reason = band_supported(nlp)
        self.sd_P, self.sd_Psp = np.zeros(N), np.zeros(N)
        self.hessians: list[str] = []
        self.seconds = 0.0

    def add(self, nlp, sol, a, b, blend, H_m, weights, sigma, lam, dt, lam_tv=0.0):
        if self.reason is not None:
            return
        import time

        start = time.perf_counter()
        try:
            sd_P, sd_Psp, hessian = laplace_sd(nlp, sol, H_m, weights, sigma, lam, dt,
                                               self.options.tv_smoothing, lam_tv)
        except LinAlgError as err:
            self.reason = str(err)
            return
        self.sd_P[a:b] += blend * sd_P
        self.sd_Psp[a:b] += blend * sd_Psp
        self.hessians.append(hessian)
        self.seconds += time.perf_counter() - start

    def attach(self, est, recording, P_min: float | None) -> None:
        """Put the band into ``est.bands`` and its summary into ``est.extra["band"]``."""
        from baroinv.baroreflex.estimators.bands import band_summary

        if self.reason is not None:
            if self.reason != "off":
                est.extra["band"] = {"level": 0.0, "method": "none", "note": self.reason}
            return
        o = self.options
        P_lo, P_hi = central_band(est.P, self.sd_P, o.level, o.scale)
        Psp_lo, Psp_hi = central_band(est.Psp, self.sd_Psp, o.level, o.scale)
        if P_min is not None:
            P_lo = np.maximum(P_lo, P_min)
        est.bands = {"P_lo": P_lo, "P_hi": P_hi, "Psp_lo": Psp_lo, "Psp_hi": Psp_hi}
        est.extra["band"] = band_summary(
            est, recording, level=o.level, method="laplace", scale=o.scale,
            tv_smoothing=o.tv_smoothing, hessian=sorted(set(self.hessians)),
            seconds=self.seconds)
