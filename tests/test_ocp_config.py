"""OCPConfig's groups, the override helper and the NLP cache key."""

import dataclasses

import numpy as np
import pytest
from baroinv.baroreflex.config import ConfigError, override
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.inverse_ocp.problem import OCPConfig
from baroinv.inverse_ocp.transcription import transcription_for

# A valid value different from the default for every field the NLP is built from.
BUILD_FIELDS = {
    "problem.regularizer": "tv",
    "problem.loss": "huber",
    "problem.huber_delta": 2.0,
    "problem.margins": Margins(eps_sat=0.05, eps_deg=1.5),
    "problem.P_min": None,
    "problem.M_sdot": 0.5,
    "problem.M_Ydot": 1.0,
    "transcription.scheme": "radau",
    "transcription.degree": 2,
    "transcription.li_constraints": "explicit",
    "solver.max_iter": 50,
    "solver.tol": 1e-6,
    "solver.verbose": True,
    "solver.min_refinement_steps": 1,
    "solver.constr_mult_init_max": 1000.0,
}
# Fields that are NLP parameters or used outside the NLP: they must reuse the build.
RUNTIME_FIELDS = {
    "weighting.lam": 0.1,
    "weighting.lam_tv": 0.2,
    "weighting.noise_bpm": 2.0,
    "windows.window_samples": 20000,
    "acceptance.max_violation_s": 9.0,
}


def test_every_build_field_is_covered():
    cfg = OCPConfig()
    listed = {f"{group}.{f.name}" for group in ("problem", "transcription", "solver")
              for f in dataclasses.fields(getattr(cfg, group))}
    assert listed == set(BUILD_FIELDS)


@pytest.mark.parametrize("name", sorted(BUILD_FIELDS))
def test_configs_differing_in_a_build_field_get_two_nlps(name):
    params = Parameters()
    base = OCPConfig()
    changes = {name: BUILD_FIELDS[name]}
    if name == "transcription.degree":
        changes["transcription.scheme"] = "radau"
    other = override(base, **changes)
    first, _ = transcription_for(40, base, params)
    second, cached = transcription_for(40, other, params)
    assert not cached and second is not first


@pytest.mark.parametrize("name", sorted(RUNTIME_FIELDS))
def test_runtime_fields_reuse_the_nlp(name):
    params = Parameters()
    first, _ = transcription_for(40, OCPConfig(), params)
    again, cached = transcription_for(40, override(OCPConfig(), **{name: RUNTIME_FIELDS[name]}),
                                      params)
    assert cached and again is first


def test_override_by_name_and_by_path():
    cfg = override(OCPConfig(), lam=0.1, eps_sat=0.02, **{"solver.max_iter": 30})
    assert cfg.weighting.lam == 0.1 and cfg.margins.eps_sat == 0.02
    assert cfg.solver.max_iter == 30 and OCPConfig().weighting.lam is None
    # a window and its overlap change together
    w = override(OCPConfig(), window_samples=100, overlap_s=20.0).windows
    assert (w.window_samples, w.overlap_s) == (100, 20.0)


def test_override_rejects_unknown_ambiguous_and_invalid():
    with pytest.raises(ConfigError, match="no setting named 'lamda'"):
        override(OCPConfig(), lamda=0.1)
    with pytest.raises(ConfigError, match="scheme: expected one of 'trapezoidal' or 'radau'"):
        override(OCPConfig(), scheme="euler")
    with pytest.raises(ConfigError, match="lam: -1.0 is negative"):
        override(OCPConfig(), lam=-1.0)


def test_solver_options_are_kept_by_the_build_and_validated():
    nlp, _ = transcription_for(40, override(OCPConfig(), min_refinement_steps=2,
                                            constr_mult_init_max=5.0), Parameters())
    assert nlp.solver_options.min_refinement_steps == 2
    assert nlp.solver_options.constr_mult_init_max == 5.0
    with pytest.raises(ValueError, match="min_refinement_steps"):
        override(OCPConfig(), min_refinement_steps=-1)


def test_tv_weight_ramps_in_with_the_smoothing_window():
    """rho(w) rises from 0 at tv_on_s[0] to 1 at tv_on_s[1], linear in log w; lambda_tv =
    tv_ref rho and lambda shrinks by tv_lam_factor as far as the TV term is on."""
    from baroinv.inverse_ocp.problem import Weighting

    wt = Weighting()
    lo, hi = wt.tv_on_s
    assert wt.tv_share(lo / 2) == 0.0 and wt.tv_share(hi * 3) == 1.0
    assert wt.tv_share(np.sqrt(lo * hi)) == pytest.approx(0.5)
    cfg = override(OCPConfig(), regularizer="tv2+tv")
    for w in (3.0, np.sqrt(lo * hi), 30.0):
        lam, lam_tv = cfg.weights(w)
        lam_tv2, none = override(cfg, regularizer="tv2").weights(w)
        rho = wt.tv_share(w)
        assert none == 0.0 and lam_tv == pytest.approx(wt.tv_ref * rho)
        assert lam == pytest.approx(lam_tv2 * (1 - (1 - wt.tv_lam_factor) * rho))
    fixed = override(cfg, lam=0.2, lam_tv=0.05)
    assert fixed.weights(30.0) == (0.2, 0.05)


def test_tv_weight_is_off_where_the_prior_mean_oscillates():
    """A prior mean above tv_mean_rms_max_mmHg RMS turns the TV term off at any window;
    lambda is then the slope-TV's own (times the mean's factor)."""
    cfg = override(OCPConfig(), regularizer="tv2+tv")
    limit = cfg.weighting.tv_mean_rms_max_mmHg
    tv2 = override(cfg, regularizer="tv2")
    assert cfg.weights(30.0, limit * 2) == (tv2.weights(30.0, limit * 2)[0], 0.0)
    lam, lam_tv = cfg.weights(30.0, limit / 2)
    assert lam_tv == cfg.weighting.tv_ref
    assert lam == pytest.approx(tv2.weights(30.0, limit / 2)[0] * cfg.weighting.tv_lam_factor)
    assert cfg.weights(30.0, limit / 2)[0] > cfg.weights(30.0)[0]  # the mean's lambda factor


@pytest.mark.parametrize("bad", [dict(lam_tv=-0.1), dict(tv_ref=-1.0),
                                 dict(tv_lam_factor=0.0), dict(tv_lam_factor=1.5),
                                 dict(tv_on_s=(10.0, 5.0)), dict(tv_on_s=(0.0, 5.0)),
                                 dict(tv_mean_rms_max_mmHg=-0.1)])
def test_invalid_tv_weighting_is_refused(bad):
    with pytest.raises((ValueError, ConfigError)):
        override(OCPConfig(), **bad)
