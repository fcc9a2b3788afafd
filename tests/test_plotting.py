"""Figures: backend untouched, one colour per method, formats, units on the axes."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from baroinv.baroreflex.estimators.result import Estimate, Flag
from baroinv.baroreflex.run.plotting import (
    METHOD_COLORS,
    figure_path,
    method_color,
    plot_estimates,
    save_figure,
    set_default_format,
)

ROOT = Path(__file__).resolve().parents[1]


def test_importing_the_figure_modules_leaves_the_backend_alone():
    studies = ("figures", "compare_figures", "cross_figures", "stability_figures", "validate_bp")
    code = ("import matplotlib; import "
            + ", ".join(f"baroinv.comparisons.studies.{m}" for m in studies)
            + "; print(matplotlib.get_backend())")
    env = dict(os.environ, MPLBACKEND="svg")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT, env=env)
    assert out.stdout.strip().lower() == "svg"


def estimate(method, n=200):
    t = np.arange(n) * 0.5
    s = np.full(n, 0.5)
    flags = np.zeros(n, int)
    flags[50:80] = int(Flag.OUTSIDE_A_STAB)
    return Estimate(t=t, H=75 + np.sin(t / 9), P=90 + np.sin(t / 7), Psp=95 + np.cos(t / 7),
                    s=s, Y=np.zeros(n), D=np.full(n, 2.0), flags=flags, method=method,
                    status="success", message="")


@pytest.mark.parametrize("fmt", ["png", "svg", "pdf"])
def test_formats_and_default(tmp_path, fmt):
    fig = plot_estimates([estimate("ocp"), estimate("algebraic")])
    written = save_figure(fig, tmp_path / "x.png", fmt)
    assert written == tmp_path / f"x.{fmt}" and written.stat().st_size > 1000
    set_default_format(fmt)
    try:
        assert figure_path(tmp_path / "y.png") == tmp_path / f"y.{fmt}"
    finally:
        set_default_format(None)
    with pytest.raises(ValueError, match="one of png, svg, pdf"):
        figure_path(tmp_path / "z.png", "jpg")


def test_one_colour_per_method_and_units_on_axes():
    fig = plot_estimates([estimate("ocp"), estimate("static")])
    ax_h, ax_p, ax_u, ax_s = fig.axes[:4]
    assert [ax.get_ylabel() for ax in (ax_h, ax_p, ax_u)] == ["H [bpm]", "P [mmHg]",
                                                              "P_sp [mmHg]"]
    assert ax_s.get_xlabel() == "t [s]"
    colours = {line.get_label(): line.get_color() for line in ax_p.get_lines()}
    assert colours["ocp"] == METHOD_COLORS["ocp"] and colours["static"] == METHOD_COLORS["static"]
    assert len(set(METHOD_COLORS.values())) == len(METHOD_COLORS)
    assert method_color("new_method") == method_color("new_method")
    legend = ax_p.get_legend()
    assert legend is not None and legend.get_bbox_to_anchor().x0 >= ax_p.bbox.x1 - 1
