"""Command-line interface: ``mgrs-design <command>`` (also ``python -m mgrs_design``).

Each command lives in its own module under :mod:`mgrs_design.commands` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
``func(args) -> int``. A user's mistake (:class:`~mgrs_design.errors.InputError`,
:class:`~mgrs_design.errors.ArtifactError`) prints one line to stderr and exits 2; nothing else
is caught, so a bug still shows its traceback. Two more user mistakes get the same one line and
exit 2: a command-line error (argparse's message without the usage block, naming the flag and
pointing to ``--help``) and an operating-system error on a named path (a read-only or missing
output directory, a file where a directory is expected); the path shown is the one the user
can act on (the directory, not the temporary file of an atomic write).

Every command runs with BLAS limited to one thread (``threadpoolctl``): the matrices here are
small, so threads only add overhead on a shared machine, and a fixed thread count makes the
floating-point results, hence the artifacts, byte-identical whatever ``OPENBLAS_NUM_THREADS``
the caller's environment holds. The limit is scoped to the command, not set globally.

Ctrl-C (SIGINT) and SIGTERM at any moment -- while the command modules and their numerical
libraries are still being imported, while parsing, computing, drawing or writing, after the
output set was committed, while the interpreter shuts down -- print one line and exit 130
(SIGINT) or 143 (SIGTERM), never a ``KeyboardInterrupt`` traceback; after a commit the line says
which output sets were written in full. :mod:`mgrs_design.interrupts` holds the handlers: they
are installed first thing while this module is imported (and put back at the end of the
import, so that importing the CLI leaves a host program's handlers alone), then by
:func:`main` for the whole of a command.
"""

from __future__ import annotations

import signal
import sys

from mgrs_design import interrupts

_INSTALLED_HERE = interrupts.install()

import argparse  # noqa: E402  (after the handlers)
import importlib  # noqa: E402
import importlib.util  # noqa: E402
import re  # noqa: E402
from pathlib import Path  # noqa: E402

from mgrs_design.errors import ArtifactError, InputError  # noqa: E402

__all__ = ["main", "build_parser", "COMMANDS"]

COMMANDS = ("init", "plant", "allocate", "design", "certify", "check", "mc", "simulate", "figures",
            "budget", "serve")
"""Command modules, in the order ``--help`` lists them."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line: ``<prog>: error: <message> (see --help)``.

    Sub-command parsers are made of the same class (``add_subparsers`` uses the parent's type).
    """

    def format_help(self) -> str:
        """The help text without the reStructuredText markup of the docstrings it quotes."""
        text = re.sub(r":\w+:`~?([^`]*)`", r"\1", super().format_help())
        return text.replace("``", "")

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


_TEMP_NAME = re.compile(r"^\..+\.tmp$")
"""Temporary files of the atomic writers (``.<name>.<random>.tmp``)."""


def _os_error_line(exc: OSError) -> str:
    """``<path>: expected ..., found <reason>`` for an operating-system error on a path."""
    path = Path(exc.filename)
    if isinstance(exc, (FileExistsError, NotADirectoryError)):   # mkdir over a file
        return f"{path}: <file>: expected a directory (or a path under one), found <a file>"
    if _TEMP_NAME.match(path.name):        # an atomic write: the directory is what matters
        path = path.parent
        expected = "a writable directory"
    else:
        expected = "a path that can be read or written"
    return f"{path}: <file>: expected {expected}, found <{exc.strerror or exc}>"


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mgrs-design",
        description="H-infinity drag-free and attitude control synthesis for MGRS.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        modname = f"mgrs_design.commands.{name}"
        if importlib.util.find_spec(modname) is None:
            continue
        importlib.import_module(modname).register(sub)
    return parser


def main(argv=None) -> int:
    """Run the CLI; returns the exit status (0 ok, 1 a failed check, 2 bad input, 130 Ctrl-C,
    143 SIGTERM).

    Run as the program (``argv`` None), the handlers of :mod:`mgrs_design.interrupts` stay in
    place after the command, so a signal while the interpreter shuts down is one line too; an
    in-process caller gets its own handlers back.
    """
    program = argv is None
    command = _command_name(argv)
    interrupts.install(command)
    if program:
        interrupts.block_at_exit()
    interrupts.set_active(True, command)
    signum = None
    try:
        interrupts.raise_if_pending()            # a signal received during the imports
        status = _main(argv)
        interrupts.raise_if_pending()            # one that a library swallowed
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        status = interrupts.EXIT_STATUS.get(signum, 130)
    finally:
        interrupts.set_active(False)
    if signum is not None:
        interrupts.hold()                        # a second signal does not split the line
        print(interrupts.message(signum, command), file=sys.stderr)
        if program:                              # run as the program: exit now, with exactly
            interrupts.exit_now(status)          # this status (see interrupts.exit_now)
    if not program:
        interrupts.uninstall()
        interrupts.reset()
    return status


def _command_name(argv) -> str | None:
    """The command word of ``argv`` (for the interruption message), if it names one."""
    words = sys.argv[1:] if argv is None else list(argv)
    return next((str(w) for w in words if str(w) in COMMANDS), None)


def _main(argv) -> int:
    from threadpoolctl import threadpool_limits

    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line error (or --help)
        return int(exc.code or 0)
    if extra:
        print(f"mgrs-design {args.command}: error: unrecognized arguments: {' '.join(extra)} "
              f"(see mgrs-design {args.command} --help)", file=sys.stderr)
        return 2
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            return int(args.func(args) or 0)
    except (InputError, ArtifactError) as exc:
        print(f"mgrs-design {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.filename is None:           # not about a path the user named: a bug, show it
            raise
        print(f"mgrs-design {args.command}: error: {_os_error_line(exc)}", file=sys.stderr)
        return 2


if _INSTALLED_HERE and interrupts.pending() is None:   # else a signal is still to be acted on
    interrupts.uninstall()

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
