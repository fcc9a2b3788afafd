"""The paper's loss, term by term (section VI.A). Units: H in bpm, P in mmHg, t in s.

    L_total = L_data + w_phys (L_dyn + L_ID) - lambda_std std(logit s)
    w_phys  = L_data / (L_dyn + L_ID)                         (detached)
    L_data  = sum_i (H_hat_i - H_i)^2                          [bpm^2]
    L_dyn   = sum_i (dP_hat/dt - f_P)^2 + (dH_hat/dt - f_H)^2  [(mmHg/s)^2, (bpm/s)^2]
              with total time derivatives (d/dt = d/dt_norm dt_norm/dt + d/dh_norm dh_norm/dt)
    L_ID    = L_INQ + L_sat + L_degen + L_P
    L_INQ   = mean softplus(-V_H - Y) + mean softplus(Y - beta_H)          (Y in s^-2)
    L_sat   = lambda_sat mean softplus(|logit s| - logit(1 - eps_sat))^2   ("two_sided")
              lambda_sat mean softplus(s - logit(eps_sat))^2               ("printed")
    L_degen = mean softplus(eps_deg - |D|)^2
    L_P     = mean softplus(P_min - P_hat)^2                  (the inequality P >= P_min)

The paper prints L_sat as softplus(s - logit(eps_sat))^2, which is large for every s in
(0, 1) (s is compared with a logit) and pulls s towards 0 instead of away from the bounds;
"two_sided" penalises logit(s) leaving [logit(eps_sat), logit(1 - eps_sat)], which is what the
text describes. Both are available; "printed" is used by the verbatim protocol.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from baroinv.baroreflex.model.equations import baroreflex_activation, rates
from baroinv.baroreflex.model.left_inverse import D as D_of
from baroinv.baroreflex.model.left_inverse import Y_of
from baroinv.baroreflex.model.parameters import Parameters


def loss_data(H_hat, H):
    return torch.sum((H_hat - H) ** 2)


def loss_dyn(dH_dt_bpm, dP_dt, fH_bpm, fP):
    return torch.sum((dP_dt - fP) ** 2) + torch.sum((dH_dt_bpm - fH_bpm) ** 2)


def loss_inq(Y, p: Parameters):
    return torch.mean(F.softplus(-p.V_H - Y)) + torch.mean(F.softplus(Y - p.beta_H))


def loss_sat(s, eps_sat: float, lambda_sat: float = 1.0, form: str = "two_sided"):
    if form == "printed":
        return lambda_sat * torch.mean(F.softplus(s - math.log(eps_sat / (1 - eps_sat))) ** 2)
    logit_s = torch.log(s / (1 - s))
    bound = math.log((1 - eps_sat) / eps_sat)
    return lambda_sat * torch.mean(F.softplus(torch.abs(logit_s) - bound) ** 2)


def loss_degen(Dv, eps_deg: float):
    return torch.mean(F.softplus(eps_deg - torch.abs(Dv)) ** 2)


def loss_pressure_floor(P_hat, P_min: float | None):
    if P_min is None:
        return P_hat.new_zeros(())
    return torch.mean(F.softplus(P_min - P_hat) ** 2)


def std_logit(s):
    return torch.std(torch.log(s / (1 - s)))


def physics(H_hat, P_hat, Psp_hat, dH_dt_bpm, p: Parameters):
    """Model quantities at the network's outputs: f_H [bpm/s], f_P [mmHg/s], s, Y, D."""
    H = H_hat / 60.0
    fH, fP = rates(H, P_hat, Psp_hat, p, xp=torch)
    s = baroreflex_activation(P_hat, Psp_hat, p, xp=torch)
    Y = Y_of(H, dH_dt_bpm / 60.0, p)
    return {"fH_bpm": 60.0 * fH, "fP": fP, "s": s, "Y": Y, "D": D_of(s, Y, p)}
