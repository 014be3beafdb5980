"""The `taxitest` command: sub-commands, and the one place where errors become exit codes.

Exit codes (the README lists them too):
  0  success; for a run: it reached its goal with both safety conditions held at every plant step
  1  a run that failed: unsafe, missed its goal, stopped early (timeout, plant stopped, a value not
     finite, an OS error such as a full disk: "io_error"), or was interrupted (Ctrl-C or SIGTERM,
     wherever they arrive: building, running, plotting); also a fault outside a run (RunFault, an OS
     error like a full disk)
  2  bad input: one line `taxitest: error: ...` naming the file, key, flag or value, no traceback
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings

from taxitest.errors import EXIT_BAD_INPUT, EXIT_RUN_FAILED, FAULT_ERRNOS, InputError, InputWarning, RunFault
from taxitest.interrupts import terminate_like_interrupt

# One OpenBLAS thread unless the user asks for more, set before numpy loads the library (every entry point
# imports this module first): the matrices of a run are far below OpenBLAS's threading sizes (the positions
# are the same bit for bit), and its worker thread otherwise spins ~0.1 s of CPU at numpy's import and after
# the first products, a third of a run's start-up (issue 15) and a core taken from a parallel campaign's workers.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# Sub-command modules under taxitest.commands, each with add_parser(subparsers) that sets func.
COMMANDS = ("airport", "plan", "run", "batch", "compare", "mismatch", "calibrate", "serve", "hil_client", "sweep",
            "falsify")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser with every sub-command, or, when argv names one (its first word), with that one only: a
    command then imports its own module and not the other ten (start-up time; issue 15)."""
    parser = _Parser(prog="taxitest", description="A testbed for safe autonomous aircraft taxiing: airport routing, "
                     "MPC-CBF and PID-CBF on the paper's unicycle model, JSBSim aircraft, MAVLink.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    named = [name for name in COMMANDS if argv and argv[0] == name.replace("_", "-")]  # hil_client: hil-client
    for name in named or COMMANDS:
        try:
            module = importlib.import_module(f"taxitest.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"taxitest.commands.{name}":
                continue  # a command still being built
            raise
        module.add_parser(sub)
    return parser


def _print_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, InputWarning):
        print(f"taxitest: warning: {message}", file=sys.stderr)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def _with_warnings(func, args):
    """Run a command with every InputWarning printed as one line (scoped: restored afterwards)."""
    with warnings.catch_warnings():
        warnings.simplefilter("always", InputWarning)
        warnings.showwarning = _print_warning
        return func(args)


def main(argv: list[str] | None = None) -> int:
    for stream in (sys.stdout, sys.stderr):  # a path or name that cannot be printed is escaped, not a crash
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            reconfigure(errors="backslashreplace")
    with terminate_like_interrupt():
        try:
            args = build_parser(sys.argv[1:] if argv is None else argv).parse_args(argv)
            return int(_with_warnings(args.func, args) or 0)
        except InputError as exc:
            print(f"taxitest: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except RunFault as exc:
            print(f"taxitest: error: {exc}", file=sys.stderr)
            return EXIT_RUN_FAILED
        except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (taxitest.interrupts.Terminated)
            print(f"taxitest: {str(exc) or 'interrupted'}", file=sys.stderr)
            return EXIT_RUN_FAILED
        except BrokenPipeError:
            # the reader of our output went away (e.g. `| head`): point stdout at /dev/null so the
            # interpreter's final flush does not fail again (run and batch keep their verdict's code)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            return 0
        except OSError as exc:  # e.g. --out names a file or a folder we may not write; a full disk
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"taxitest: error: {where}{exc.strerror or exc}", file=sys.stderr)
            return EXIT_RUN_FAILED if exc.errno in FAULT_ERRNOS else EXIT_BAD_INPUT
