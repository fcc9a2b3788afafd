"""The ``baroinv`` command line: parse, call, write. Every command has ``--help``.

One module per command group, each adding its own sub-commands to the parser:

* :mod:`.data`: commands that make or inspect recordings (simulate, check, ingest);
* :mod:`.solve`: ``solve``, recordings through one estimator into result files;
* :mod:`.studies`: commands that write a study report over many estimates (compare,
  cross-eval, validate-bp, phases, stability);
* :mod:`.training`: commands that fit something and write it to one file (train,
  train-amortized, smo-calibrate);
* :mod:`.common`: what they share (inputs, the config file, errors, exit codes).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys

from baroinv import __version__
from baroinv.baroreflex.config import ConfigError
from baroinv.baroreflex.data.recording import RecordingError
from baroinv.baroreflex.run.batch import BatchError, interrupt_on_sigterm
from baroinv.cli import data, solve, studies, training
from baroinv.cli.common import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    CLIError,
    config_sections,
    load_config,
    method_config,
    params_from,
    parent_parsers,
)

__all__ = ["EXIT_FAILED", "EXIT_INTERRUPTED", "EXIT_OK", "CLIError", "build_parser",
           "config_sections", "console", "load_config", "main", "method_config",
           "params_from"]

#: the sub-commands in the order ``baroinv --help`` lists them
PARSERS = (data.add_simulate, data.add_check, solve.add_solve, data.add_ingest,
           studies.add_validate_bp, studies.add_phases, training.add_smo_calibrate,
           studies.add_compare, training.add_train, training.add_train_amortized,
           studies.add_cross_eval, studies.add_stability)


def build_parser() -> argparse.ArgumentParser:

    ap = argparse.ArgumentParser(
        prog="baroinv",
        description="Reconstruct arterial pressure P(t) and the baroreflex set-point "
        "P_sp(t) from a heart-rate recording.",
    )
    ap.add_argument("--version", action="version", version=f"baroinv {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    shared = parent_parsers()

    for add in PARSERS:
        add(sub, shared)
    return ap


def claim_output(args):
    """The command's output, checked and locked for the run (``baroinv.baroreflex.run.outputs``):
    never
    an input (recordings, config, weights, gains, cuff file), never an existing file where a
    folder is meant, refused while another run writes it."""
    from baroinv.baroreflex.run.outputs import claim_output_dir, claim_output_file

    kind = getattr(args, "out_kind", None)
    if kind is None:
        return contextlib.nullcontext()
    inputs = list(getattr(args, "inputs", None) or getattr(args, "sources", None) or [])
    inputs += [v for k in ("config", "weights", "gains", "bp_calibration")
               if (v := getattr(args, k, None))]
    return (claim_output_dir if kind == "dir" else claim_output_file)(args.out, inputs)


def main(argv=None) -> int:
    from baroinv.baroreflex.run.outputs import OutputError

    parser = build_parser()
    args = parser.parse_args(argv)
    interrupt_on_sigterm()
    from baroinv.baroreflex.run.plotting import set_default_format

    set_default_format(getattr(args, "format", None))
    try:
        with claim_output(args):
            return args.func(args)
    except (CLIError, RecordingError, ConfigError, OutputError, BatchError) as err:
        print(f"baroinv: error: {err}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("baroinv: interrupted; finished results are kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:  # --format is this command's: a later call in the same process starts afresh
        set_default_format(None)


def console() -> None:
    """Entry point of the ``baroinv`` script. An interrupted run exits at once: workers are
    gone and results are on disk, and unloading the libraries (torch alone, about 1 s) would
    hold Ctrl-C's answer back."""
    code = main()
    if code == EXIT_INTERRUPTED:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    console()
