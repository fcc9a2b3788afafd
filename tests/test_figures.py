"""Figures fit for a talk (issue 31, item 9): axes that follow the data, names that read,
colours that tell methods and data apart, bands in the legend, words on the axes."""

import itertools
import re

import numpy as np
import pytest
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators import registry
from baroinv.baroreflex.estimators.result import Estimate
from baroinv.baroreflex.run.plotting import (
    MEASURED_STYLE,
    METHOD_COLORS,
    TRUTH_COLOR,
    method_color,
    new_figure,
    noisy_methods,
    plot_estimates,
    robust_limits,
)
from baroinv.comparisons.studies.compare_figures import all_figures, error_figure
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb

N = 240
T = np.arange(N) * 0.5


def estimate(method, *, band=None, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    P = 90 + 5 * np.sin(T / 7) + noise * rng.standard_normal(N)
    Psp = 100 + 8 * np.cos(T / 9) + noise * rng.standard_normal(N)
    est = Estimate(t=T.copy(), H=75 + np.sin(T / 9), P=P, Psp=Psp, s=np.full(N, 0.4),
                   Y=np.zeros(N), D=np.full(N, 2.0), flags=np.zeros(N, int), method=method,
                   status="success", message="")
    if band is not None:
        est.bands = {"P_lo": P - 3, "P_hi": P + 3, "Psp_lo": Psp - band, "Psp_hi": Psp + band}
        est.extra["band"] = {"level": 0.9, "method": "test"}
    return est


def recording(with_truth=True):
    return Recording(name="rec", t=T.copy(), H=75 + np.sin(T / 9),
                     P=90 + 5 * np.sin(T / 7) if with_truth else None,
                     Psp=100 + 8 * np.cos(T / 9) if with_truth else None)


def panel_texts(ax):
    return " ".join(t.get_text() for t in ax.texts)


def legend_texts(ax):
    legend = ax.get_legend()
    return [t.get_text() for t in legend.get_texts()] if legend is not None else []


# (a) an exploding band no longer sets the axis ---------------------------------------------

def test_psp_axis_stays_with_the_data_when_the_band_explodes_at_an_edge():
    est = estimate("ocp", band=np.full(N, 6.0))
    # the last 3 s: the band reaches -857 / +1198 mmHg, as on the real recording
    est.bands["Psp_lo"][-6:] = -857.0
    est.bands["Psp_hi"][-6:] = 1198.0
    fig = plot_estimates([est], recording())
    ax_u = fig.axes[2]
    lo, hi = ax_u.get_ylim()
    data_lo, data_hi = est.Psp.min(), est.Psp.max()
    span = data_hi - data_lo
    assert data_lo - span <= lo < data_lo and data_hi < hi <= data_hi + span
    note = panel_texts(ax_u)
    assert "clipped" in note and "-857" in note and "1198" in note
    assert "beyond the axis at 117-120 s" in note
    # the band is still drawn, clipped to the axis rather than left out
    fills = [c for c in ax_u.collections if c.get_label().endswith("band")]
    assert len(fills) == 1
    verts = np.concatenate([p.vertices for p in fills[0].get_paths()])
    assert verts[:, 1].min() >= lo - 1e-9 and verts[:, 1].max() <= hi + 1e-9


def test_a_band_that_stays_moderate_is_shown_whole_without_a_note():
    est = estimate("ocp", band=np.full(N, 6.0))
    fig = plot_estimates([est], recording())
    ax_u = fig.axes[2]
    lo, hi = ax_u.get_ylim()
    assert lo <= est.bands["Psp_lo"].min() and hi >= est.bands["Psp_hi"].max()
    assert "clipped" not in panel_texts(ax_u)


def test_a_diverging_trace_is_clipped_and_named_too():
    wild = estimate("smo")
    wild.Psp[100:104] = 5000.0
    fig = plot_estimates([estimate("ocp"), wild], recording())
    ax_u = fig.axes[2]
    assert ax_u.get_ylim()[1] < 200
    assert "smo reaches" in panel_texts(ax_u)


def test_robust_limits_edge_cases():
    assert robust_limits([], []) is None
    assert robust_limits([np.full(5, np.nan)]) is None
    lo, hi = robust_limits([np.full(50, 80.0)])  # a flat trace still gets a usable axis
    assert lo < 80 < hi and hi - lo >= 2
    lo, hi = robust_limits([], [(np.full(50, 70.0), np.full(50, 90.0))])  # band only
    assert lo <= 70 and hi >= 90


# (c) a noisy trace is drawn thin and underneath -------------------------------------------

def test_the_noisy_estimate_is_drawn_thin_and_underneath():
    ests = [estimate("ocp"), estimate("algebraic", noise=0.05, seed=1),
            estimate("smo", noise=4.0, seed=2)]
    assert noisy_methods(ests) == {2}
    fig = plot_estimates(ests, recording())
    lines = {ln.get_label(): ln for ln in fig.axes[2].get_lines()}
    smo = lines["smo (noisy, drawn thin)"]
    for name in ("ocp", "algebraic"):
        assert smo.get_linewidth() < lines[name].get_linewidth()
        assert smo.get_zorder() < lines[name].get_zorder()
    # alone, it is the figure's only trace and is drawn normally
    alone = plot_estimates([ests[2]], recording())
    assert [ln.get_label() for ln in alone.axes[2].get_lines()] == ["true P_sp", "smo"]


def test_traces_of_similar_smoothness_are_all_drawn_normally():
    ests = [estimate(m, noise=0.5, seed=i) for i, m in enumerate(("ocp", "ukf", "smo"))]
    assert noisy_methods(ests) == set()


# (d) a colour per method, none of them the data's ------------------------------------------

def _is_grey(colour):
    r, g, b = to_rgb(colour)
    return max(r, g, b) - min(r, g, b) < 0.05


def test_every_method_has_its_own_colour_and_none_is_the_datas():
    names = sorted(set(registry.names()) | set(METHOD_COLORS) | {"new_method", "another"})
    colours = {n: to_rgb(method_color(n)) for n in names}
    assert len(set(colours.values())) == len(names), colours
    for n, c in colours.items():
        assert not _is_grey(c), n
        assert c != to_rgb(MEASURED_STYLE["color"]) and c != to_rgb(TRUTH_COLOR), n


def test_in_the_figure_the_static_estimate_and_the_measured_h_look_different():
    fig = plot_estimates([estimate("static"), estimate("ocp")], recording())
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    measured, static = lines["measured H"], lines["static"]
    assert to_rgb(measured.get_color()) != to_rgb(static.get_color())
    assert measured.get_linestyle() == "None" and measured.get_marker() not in (None, "None")
    assert static.get_linestyle() == "-"


# (e) the band is in the legend -------------------------------------------------------------

def test_each_band_has_a_legend_entry_with_its_level():
    ests = [estimate("ocp", band=np.full(N, 4.0)), estimate("algebraic", band=np.full(N, 5.0))]
    ests[1].extra.pop("band")
    fig = plot_estimates(ests, recording())
    for ax in fig.axes[1:3]:
        labels = legend_texts(ax)
        assert "ocp 90 % band" in labels and "algebraic band" in labels


# (f) words on the axes ---------------------------------------------------------------------

def test_every_panel_says_in_words_what_it_shows():
    fig = plot_estimates([estimate("ocp")], recording())
    titles = [ax.get_title(loc="left") for ax in fig.axes[:4]]
    for word, title in zip(("heart rate", "arterial pressure", "set-point", "parasympathetic"),
                           titles, strict=True):
        assert word in title
    assert "dimensionless" in fig.axes[3].get_ylabel()
    assert "[-]" not in " ".join(ax.get_ylabel() for ax in fig.axes[:4])


# (b) the error plot's method names do not collide ------------------------------------------

def _boxes(renderer, texts):
    return [t.get_window_extent(renderer) for t in texts if t.get_text() and t.get_visible()]


def _shown(axis):
    """The tick labels the axis draws (the locator also returns ticks beyond the limits)."""
    lo, hi = sorted(axis.get_view_interval())
    k = 0 if axis.axis_name == "x" else 1
    return [lab for lab in axis.get_ticklabels(which="both")
            if lo <= lab.get_position()[k] <= hi]


def _overlapping(boxes):
    return [(a, b) for a, b in itertools.combinations(boxes, 2) if a.overlaps(b)]


def _draw(fig):
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


METHODS = ["algebraic", "ocp", "piisne", "piisne_no_li", "piisne_amortized",
           "piisne_per_recording", "smo", "static", "ukf", "wiener"]


def rows_for(methods, seed=0, decades=(-4, -1)):
    rng = np.random.default_rng(seed)
    return [{"method": m, "failed": False, "seconds": float(rng.uniform(0.1, 100)),
             **{f"{v}_{k}": float(10 ** rng.uniform(*decades)) for v in ("H", "P", "Psp")
                for k in ("nrmse", "smape")}}
            for m in methods for _ in range(3)]


def test_the_overlap_measure_finds_names_that_run_into_each_other():
    # the old layout: ten long names side by side under one narrow panel
    fig = new_figure(figsize=(4, 4))
    ax = fig.subplots()
    ax.boxplot([[1, 2, 3]] * len(METHODS), tick_labels=METHODS)
    renderer = _draw(fig)
    assert _overlapping(_boxes(renderer, _shown(ax.xaxis)))


@pytest.mark.parametrize("metric, decades", [("nrmse", (-4, -1)), ("smape", (-4, -1)),
                                             ("nrmse", (-2.7, -1.7)), ("nrmse", (-0.7, -0.4))])
def test_every_name_and_number_on_the_error_plot_reads(metric, decades):
    # within a decade or less, log axes label their minor ticks too: those must not collide
    fig = error_figure(rows_for(METHODS, decades=decades), METHODS, metric)
    renderer = _draw(fig)
    axes = fig.axes
    names = [t.get_text() for t in _shown(axes[0].yaxis)]
    assert sorted(names) == sorted(METHODS)
    assert names[-1] == METHODS[0]  # the first method sits at the top
    figbox = fig.bbox
    for ax in axes:
        for texts in (_shown(ax.yaxis), _shown(ax.xaxis)):
            boxes = _boxes(renderer, texts)
            assert not _overlapping(boxes)
            for b in boxes:  # inside the figure, not cut off
                assert b.x0 >= figbox.x0 - 1 and b.x1 <= figbox.x1 + 1
    # the names do not run into the panel they label
    for b in _boxes(renderer, axes[0].get_yticklabels()):
        assert b.x1 <= axes[0].get_window_extent(renderer).x0 + 1
    # a method's box sits on its own row in every panel, coloured as everywhere else
    for ax in axes:
        faces = {to_rgb(p.get_facecolor()[:3]) for p in ax.patches}
        assert faces == {to_rgb(method_color(m)) for m in METHODS}


def test_a_method_without_a_score_keeps_its_row_blank(tmp_path):
    rows = [r for r in rows_for(METHODS[:3]) if not (r["method"] == "ocp")]
    rows += [{"method": "ocp", "failed": False, "seconds": 1.0, "H_nrmse": 0.01}]
    fig = error_figure(rows, METHODS[:3], "nrmse")
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["piisne", "ocp",
                                                                     "algebraic"]
    assert len(fig.axes[1].patches) == 2 and len(fig.axes[0].patches) == 3
    assert error_figure([], METHODS, "nrmse") is None


def test_compare_writes_the_error_and_compute_figures(tmp_path):
    written = all_figures(tmp_path, [], METHODS, rows_for(METHODS))
    assert sorted(p.name for p in written) == ["accuracy_vs_compute.png", "errors_nrmse.png",
                                               "errors_smape.png"]
    assert all(p.stat().st_size > 5000 for p in written)


def test_labels_carry_words_and_units():
    fig = error_figure(rows_for(METHODS[:2]), METHODS[:2], "nrmse")
    assert all(re.search(r"[a-z]{4,}", ax.get_title()) for ax in fig.axes)
    assert all("dimensionless" in ax.get_xlabel() for ax in fig.axes)


# the studies' figures follow the same conventions ------------------------------------------

def test_cross_eval_offdiag_draws_the_data_as_data_and_labels_in_words(tmp_path):
    from baroinv.comparisons.studies.cross_eval import band_energies
    from baroinv.comparisons.studies.cross_figures import offdiag

    rng = np.random.default_rng(0)
    t = np.arange(1200) * 0.2
    H = 75 + 3 * np.sin(2 * np.pi * 0.1 * t) + rng.standard_normal(t.size)
    target = Recording(name="b", t=t, H=H, P=90 + np.sin(t / 9), Psp=None)
    est = Estimate(t=t, H=H + 0.1, P=90 + np.sin(t / 9), Psp=95 + np.cos(t / 9),
                   s=np.full(t.size, 0.4), Y=np.zeros(t.size), D=np.full(t.size, 2.0),
                   flags=np.zeros(t.size, int), method="piisne", status="success", message="")
    fig = offdiag(tmp_path / "worst.png", target, est, ("a", "b"), "worst", band_energies)
    assert (tmp_path / "worst.png").stat().st_size > 5000
    ax_h, ax_p = fig.axes[:2]
    lines = {ln.get_label(): ln for ln in ax_h.get_lines()}
    assert lines["measured H"].get_linestyle() == "None"
    assert to_rgb(lines["PIISNE H"].get_color()) == to_rgb(method_color("piisne"))
    # a real recording: its P is measured, not the truth
    assert "measured P" in [ln.get_label() for ln in ax_p.get_lines()]
    assert "heart rate" in ax_h.get_ylabel() and "pressure" in ax_p.get_ylabel()


def test_stability_figures_name_their_axes_in_words(tmp_path):
    from baroinv.comparisons.studies.stability_figures import empirical, envelopes

    x = np.logspace(-3, -1, 6)
    curve = np.outer(np.ones(6), [1, 2, 3, 4, 5]) * 10.0
    mc = {"percentiles": [5, 25, 50, 75, 95], "eps_sat": x, "eps_deg": x,
          "along_eps_sat": curve, "along_eps_deg": curve, "eps_deg_fixed": 0.01,
          "eps_sat_fixed": 0.01, "sampled": ["H0"]}
    fig = envelopes(tmp_path / "env.png", mc)
    assert [ax.get_xlabel().split(" eps")[0] for ax in fig.axes] == ["saturation margin",
                                                                      "degeneracy margin"]
    assert all("stability constant" in ax.get_ylabel() for ax in fig.axes)
    rows = [{"bound": 10.0 * (i + 2), "actual": float(i + 1)} for i in range(20)]
    fig = empirical(tmp_path / "emp.png", rows)
    assert "amplification" in fig.axes[0].get_xlabel()
    assert fig.axes[1].get_ylabel() == "number of pairs"
