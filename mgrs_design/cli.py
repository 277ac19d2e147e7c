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

Ctrl-C (SIGINT) at any moment -- while the command modules and their numerical libraries are
still being imported, while parsing, while computing or writing -- prints one line and exits
130, never a ``KeyboardInterrupt`` traceback. The commands import their libraries lazily, so
:func:`main` catches the interrupt around everything it does, parser construction included;
for the short window in which this module itself is imported, a provisional handler (installed
first thing, Python's own restored at the end of the import) does the same.
"""

from __future__ import annotations

import os
import signal
import sys

_INTERRUPTED = "mgrs-design: interrupted (Ctrl-C)"


def _interrupted_while_importing(signum, frame):  # pragma: no cover - timing dependent
    sys.stderr.write(_INTERRUPTED + "\n")
    sys.stderr.flush()
    os._exit(130)


def _set_sigint(old, new) -> None:
    """Replace the SIGINT handler ``old`` by ``new`` (only from the main thread, only if set)."""
    import threading
    if (threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is old):
        signal.signal(signal.SIGINT, new)


_set_sigint(signal.default_int_handler, _interrupted_while_importing)

import argparse  # noqa: E402  (after the provisional handler)
import importlib  # noqa: E402
import importlib.util  # noqa: E402
import re  # noqa: E402
from pathlib import Path  # noqa: E402

from .errors import ArtifactError, InputError  # noqa: E402

__all__ = ["main", "build_parser", "COMMANDS"]

COMMANDS = ("init", "plant", "allocate", "design", "check", "mc", "simulate", "figures", "budget")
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
    """Run the CLI; returns the exit status (0 ok, 1 a failed check, 2 bad input, 130 Ctrl-C)."""
    command = None
    try:
        command = _command_name(argv)
        return _main(argv)
    except KeyboardInterrupt:
        what = f"mgrs-design {command}" if command else "mgrs-design"
        try:
            print(f"{what}: interrupted (Ctrl-C)",
                  file=sys.stderr)
        except KeyboardInterrupt:  # pragma: no cover - a second Ctrl-C while printing
            pass
        if argv is None:                # run as the program: exit now, with exactly 130
            _exit_now(130)
        return 130


def _exit_now(status: int) -> None:  # pragma: no cover - ends the process
    """Flush and leave with ``status`` at once. CPython remembers a Ctrl-C that interrupted an
    embedded ``PyRun_*`` call (some extension modules import code that way) and then ends the
    process by SIGINT itself, whatever status ``sys.exit`` asked for; this bypasses that."""
    util = sys.modules.get("multiprocessing.util")
    if util is not None:    # unlink the worker pool's semaphores (else the resource tracker
        try:                # warns of "leaked semaphore objects" after the one line)
            util._run_finalizers(0)
        except BaseException:
            pass
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, KeyboardInterrupt):
            pass
    os._exit(status)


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


_set_sigint(_interrupted_while_importing, signal.default_int_handler)

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
