"""What the command modules share: errors, exit codes, inputs, the config file, options."""

from __future__ import annotations

import argparse
from pathlib import Path

from baroinv.baroreflex.config import (
    ConfigError,
    check_sections,
    from_mapping,
    load_toml,
    override,
)
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.batch import default_jobs

EXIT_OK, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 130


class CLIError(Exception):
    """A user-facing error: printed as one line, exit status 1."""



def collect_inputs(inputs: list[str]) -> list[Path]:
    """Files as given, folders expanded to their ``*.csv`` (sorted; hidden files and the
    ``<name>.events.csv`` beside a recording skipped)."""
    paths: list[Path] = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            found = sorted(f for f in p.glob("*.csv") if not f.name.startswith(".")
                           and not f.name.endswith(".events.csv"))
            if not found:
                raise CLIError(f"{p}: folder holds no .csv recordings")
            paths += found
        elif p.name.endswith(".events.csv"):
            continue  # a recording's events (e.g. from a shell glob), not a recording
        elif p.exists():
            paths.append(p)
        else:
            raise CLIError(f"{p}: no such file or folder")
    seen: dict[str, Path] = {}
    for p in paths:
        if p.stem in seen and seen[p.stem] != p:
            raise CLIError(f"{p}: same name as {seen[p.stem]}; outputs would collide")
        seen[p.stem] = p
    return paths


#: Sections a config file may hold beside each registered method's own (each command reads
#: the ones it needs).
CONFIG_SECTIONS = ("params", "piisne_train", "amortized_train", "stability")


def config_sections() -> tuple[str, ...]:
    return (*CONFIG_SECTIONS, *(m.section for m in methods.all_methods()))


def load_config(path: str | None) -> dict:
    if not path:
        return {}
    config = load_toml(path)
    check_sections(config, config_sections(), path)
    return config


def section_config(config: dict, section: str, cls, *, base=None,
                   params: Parameters | None = None, **flags):
    """The one way a command turns its TOML and flags into a config that is not a method's
    (:func:`method_config` is for those): table ``[section]`` of ``config`` (from
    :func:`load_config`) over ``base`` (``cls()`` when None), then ``flags`` set by name
    (:func:`baroinv.baroreflex.config.override`), every value checked the same way; with
    ``params``, also refused when A_stab is empty."""
    where = f"[{section}] "
    cfg = from_mapping(cls, config.get(section, {}), where, base=base)
    if flags:
        cfg = override(cfg, where, **flags)
    if params is not None:
        check_margins(cfg, params, where)
    return cfg


def params_from(config: dict) -> Parameters:
    return section_config(config, "params", Parameters)


def method_config(method: str, config: dict, params: Parameters | None = None, *,
                  files: dict | None = None, band: float | None = None, **flags):
    """The method's typed config: its TOML table, the files of its ``file_options``
    (``files``: option -> path), the band level and ``flags`` by name, built as
    ``baroinv.estimate`` builds it (:func:`baroinv.baroreflex.run.pipeline.build_config`);
    with ``params``, also refused when A_stab is empty."""
    from baroinv.baroreflex.run.pipeline import build_config

    section = methods.get(method).section
    cfg = build_config(method, config.get(section, {}), files=files, band=band, **flags)
    if params is not None:
        check_margins(cfg, params, f"[{section}] ")
    return cfg


def check_margins(cfg, params: Parameters, where: str) -> None:
    from baroinv.baroreflex.model.left_inverse import empty_A_stab_problems

    problems = empty_A_stab_problems(cfg, params)
    if problems:
        raise ConfigError(f"{where}{problems[0]}")


#: the longest recording ``simulate`` makes [s]: 24 h is 1.7e7 integration steps of 5 ms
MAX_SIMULATED_S = 86400.0
#: the highest output rate ``ingest`` resamples to [Hz]: heart rate carries nothing near it,
#: and the estimators work at 5-10 Hz (a 1 MHz grid of an hour is 29 GB per column)
MAX_GRID_HZ = 100.0


def count(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n} is not a count (>= 1)")
    return n


def bounded(upper: float, unit: str):
    """An argparse type: a finite number in (0, ``upper``] ``unit``."""
    import math

    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (math.isfinite(x) and 0.0 < x <= upper):
            raise argparse.ArgumentTypeError(f"{text} is outside (0, {upper:g}] {unit}")
        return x

    return parse


def band_level(value: float) -> float:
    """``--band LEVEL``: the central band's probability, 0 for no band."""
    if not 0.0 <= value < 1.0:
        raise CLIError(f"--band: the level must be in [0, 1) (0 turns bands off), got {value:g}")
    return float(value)


def add_band_option(p) -> None:
    p.add_argument("--band", type=float, metavar="LEVEL",
                   help="central credible band of P and P_sp written as P_lo,P_hi,Psp_lo,"
                   "Psp_hi (ocp; default 0.9, 0 turns it off)")



def add_inputs(p, help_text: str = "recording CSVs or folders"):
    p.add_argument("inputs", nargs="+", metavar="INPUT", help=help_text)



def parent_parsers() -> dict[str, argparse.ArgumentParser]:
    """Options shared by several commands, defined once (argparse parents)."""
    from baroinv.baroreflex.run.plotting import FORMATS

    progress = argparse.ArgumentParser(add_help=False)
    progress.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    jobs = argparse.ArgumentParser(add_help=False)
    jobs.add_argument("--jobs", type=int, default=default_jobs(),
                      help="parallel worker processes (default: all cores; 0: in this "
                      "process, one after another)")
    figures = argparse.ArgumentParser(add_help=False)
    figures.add_argument("--format", choices=FORMATS, default=None,
                         help="figure format (default png)")
    return {"progress": progress, "jobs": jobs, "figures": figures}
