"""The ``atn-viz`` command: parse, call the library, print (docs/formats.md, "Command line").

One module per command (``atn_viz/cli/<command>.py``), each with its ``HELP``, its options
(``add_arguments``) and its ``run``; a command that records (``RECORDS``) takes rerun's
viewer flags; one whose linear algebra is all small (``ONE_BLAS_THREAD``) starts BLAS with
one thread. Bad input of any kind is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from types import ModuleType
from typing import NoReturn

from atn_viz.cli.common import EXIT_BAD_INPUT, EXIT_OK
from atn_viz.errors import InputError, printable

#: the commands, in the order ``atn-viz --help`` lists them
COMMANDS = (
    "demo",
    "validate",
    "convert",
    "fit",
    "simulate",
    "reproduce",
    "sweep",
    "compare",
    "editor",
    "plan",
    "advise",
    "profile",
    "loads",
    "operate",
    "export",
)


class _Parser(argparse.ArgumentParser):
    """argparse, whose refusals are the project's one line (``atn-viz: error: …``, exit 2)."""

    def error(self, message: str) -> NoReturn:
        where = self.prog.removeprefix("atn-viz").strip()
        print(
            f"atn-viz: error: {where + ': ' if where else ''}{printable(message)} "
            f"(atn-viz {where + ' ' if where else ''}--help lists the options)",
            file=sys.stderr,
        )
        raise SystemExit(EXIT_BAD_INPUT)


def command_module(name: str) -> ModuleType:
    """``atn_viz/cli/<name>.py``."""
    return importlib.import_module(f"atn_viz.cli.{name}")


def parser(command: str | None = None, only: bool = False) -> argparse.ArgumentParser:
    """The parser; rerun's viewer flags go on the chosen recording command only, so other
    commands (``validate``) start without importing rerun. ``only``: the chosen command's
    options alone (what parsing its words needs), without importing and laying out the
    other fourteen commands' (~40 ms of every command's start-up)."""
    p = _Parser(
        prog="atn-viz",
        description="Design, validate and simulate guideways for suspended ATN vehicles.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name in (command,) if only and command in COMMANDS else COMMANDS:
        module = command_module(name)
        cp = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(cp)
        if name == command and getattr(module, "RECORDS", False):
            from atn_viz.viz.viewers import add_viewer_args

            add_viewer_args(cp)
    return p


def one_blas_thread() -> None:
    """BLAS (OpenBLAS, numpy's and scipy's each) started with one thread, unless the
    environment says otherwise: at load each starts a pool of threads that spin waiting
    for work (~0.03-0.08 s of CPU on two cores), which a command whose matrices are 3 x 3
    or vectors never gives them (OpenBLAS runs small products on the calling thread
    whatever the pool: the results are the same). Only before numpy is loaded, when the
    setting still applies; the command's child processes inherit it."""
    if "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    command = next((w for w in words if not w.startswith("-")), None)
    # a command named first needs its own options only; anything else (--help, a word
    # that is no command) gets the whole parser, which lists every command
    p = parser(command, only=bool(words) and words[0] == command)
    try:
        args, extra = p.parse_known_args(words)
        if extra:
            p.prog = f"atn-viz {args.command}" if args.command else p.prog
            p.error(f"unknown {'option' if extra[0].startswith('-') else 'argument'} {extra[0]}")
    except SystemExit as exc:  # --help (0) or a refusal already printed (2)
        return int(exc.code or 0)
    if args.command is None:
        parser().print_help()
        return EXIT_OK
    module = command_module(args.command)
    if getattr(module, "ONE_BLAS_THREAD", False):
        one_blas_thread()
    run = module.run
    try:
        # floating-point warnings would print beside the one-line error: the code checks
        # finiteness itself wherever a value matters
        # --stdout carries the recording alone: every other line goes to stderr
        to_stderr = (
            contextlib.redirect_stdout(sys.stderr)
            if getattr(args, "stdout", False)
            else contextlib.nullcontext()
        )
        import numpy as np

        with np.errstate(all="ignore"), to_stderr:
            return int(run(args))
    except InputError as exc:
        print(f"atn-viz: error: {exc.one_line()}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("atn-viz: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`atn-viz … | head`): stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:  # a path the checks above missed: still one line naming it
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"atn-viz: error: {printable(where + (exc.strerror or str(exc)))}", file=sys.stderr)
        return EXIT_BAD_INPUT
