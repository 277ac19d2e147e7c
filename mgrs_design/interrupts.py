"""Ctrl-C (SIGINT) and SIGTERM: one line and a fixed exit status at every moment of a command.

:func:`install` (called by :mod:`mgrs_design.cli` before anything heavy is imported) replaces
Python's SIGINT handler and the default SIGTERM action by :func:`_handler`, which records the
signal and then either raises :class:`Interrupted` (a :class:`KeyboardInterrupt`, so every
``finally`` and ``except KeyboardInterrupt`` clean-up of the package still runs) or, where an
exception would be lost or turned into another one, *defers* it:

* inside an import (a frame of ``importlib._bootstrap`` on the stack): a C extension's module
  initialisation that sees a ``KeyboardInterrupt`` reports ``ImportError: initialization
  failed`` instead (pybind11 modules of matplotlib, imported by python-control);
* inside matplotlib, Pillow, llvmlite or CasADi (a frame of one on the stack), or in a
  destructor: an exception raised in a weak-reference callback (matplotlib's transforms), a
  destructor, or a ctypes callback (llvmlite's object cache, while numba compiles) is printed
  as "Exception ignored ..." and swallowed, and the command would carry on and write its
  files; CasADi's SWIG conversions catch it and raise a ``TypeError`` instead;
* inside a :func:`deferred` section (the commit of an output set, :mod:`.artifact.files`
  ``signals_held``), whose system calls must not be split.

A deferred signal is raised at the end of the :func:`deferred` section, or, for imports and the
plotting libraries, by a retry 20 ms later (a timer thread re-delivering the signal to the main
thread) once the stack is clear of them. Nothing is lost: :func:`pending` says a signal arrived
even where a library swallowed the exception, and the commit of an output set refuses to switch
after one (:func:`raise_if_pending`), so an interrupted command leaves the old set.

Outside :func:`mgrs_design.cli.main` (while the CLI module itself is imported, and after the
command has returned, while the interpreter shuts down) the handler prints the one line and ends
the process at once (``os._exit``): there is nothing left to clean up there. The last moments of
the interpreter's exit, when it has put back its default handlers, have the signals blocked
(:func:`block_at_exit`).

Exit status: 130 for SIGINT and 143 for SIGTERM (128 + the signal number, the shell's
convention). A signal that arrives after an output set was committed says so: the line names
the sets written (:func:`note_written`) in full before it.

This module imports only the standard library (it is loaded first, before NumPy).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager

__all__ = ["Interrupted", "EXIT_STATUS", "install", "uninstall", "pending", "deferred",
           "raise_if_pending", "note_written", "written", "message", "set_active", "reset",
           "hold", "exit_now", "block_at_exit"]

EXIT_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}
"""Exit status of a command ended by each signal: 128 + the signal number."""

_WHAT = {signal.SIGINT: "interrupted (Ctrl-C)", signal.SIGTERM: "interrupted (SIGTERM)"}
_RETRY_S = 0.02
_DEFERRING_PARTS = tuple(os.sep + name + os.sep for name in ("matplotlib", "PIL", "llvmlite",
                                                             "casadi"))


class Interrupted(KeyboardInterrupt):
    """The command was interrupted by ``signum`` (SIGINT or SIGTERM)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = int(signum)


class _State:
    def __init__(self):
        self.signum: int | None = None        # the first signal received
        self.depth = 0                        # nesting of deferred() sections
        self.retry: threading.Timer | None = None
        self.active = False                   # inside cli.main: raise, do not exit
        self.command: str | None = None
        self.pid = os.getpid()                # the process the handlers were installed in
        self.written: list[str] = []
        self.previous: dict[int, object] = {}
        self.holding = False                  # record only: the line is being printed
        self.raised = False                   # Interrupted raised: the command is unwinding


_STATE = _State()


def reset() -> None:
    """Forget a recorded signal and the sets written (a new command in the same process)."""
    _STATE.signum = None
    _STATE.written = []
    _STATE.depth = 0
    _STATE.holding = False
    _STATE.raised = False


def pending() -> int | None:
    """The signal received and not yet acted on by this process, if any."""
    return _STATE.signum


def note_written(path) -> None:
    """Record that the output set ``path`` was committed (named if a signal follows)."""
    _STATE.written.append(str(path))


def written() -> list[str]:
    """The output sets committed by this command so far."""
    return list(_STATE.written)


def message(signum: int, command: str | None = None) -> str:
    """The one line of an interruption: ``mgrs-design <command>: interrupted (Ctrl-C)`` and,
    after a commit, which output sets were written in full before it."""
    what = f"mgrs-design {command}" if command else "mgrs-design"
    line = f"{what}: {_WHAT.get(signum, f'interrupted (signal {signum})')}"
    if _STATE.written:
        sets = ", ".join(dict.fromkeys(_STATE.written))
        line += f"; written in full before the signal: {sets}"
    return line


def set_active(active: bool, command: str | None = None) -> None:
    """Whether a command is running (signals raise :class:`Interrupted`) or not (they print
    the line and end the process)."""
    _STATE.active = bool(active)
    if command is not None:
        _STATE.command = command


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def install(command: str | None = None) -> bool:
    """Install the SIGINT and SIGTERM handlers (main thread only; else a no-op); whether
    this call installed them (False: they already were)."""
    if not _main_thread():
        return False
    _STATE.pid = os.getpid()
    if command is not None:
        _STATE.command = command
    changed = False
    for sig in (signal.SIGINT, signal.SIGTERM):
        current = signal.getsignal(sig)
        if current is not _handler:
            _STATE.previous[sig] = current
            signal.signal(sig, _handler)
            changed = True
    return changed


def uninstall() -> None:
    """Put back the handlers :func:`install` replaced (an in-process caller of ``main``)."""
    if not _main_thread():
        return
    for sig, old in list(_STATE.previous.items()):
        if signal.getsignal(sig) is _handler:
            signal.signal(sig, old if old is not None else signal.SIG_DFL)
        del _STATE.previous[sig]
    if _STATE.retry is not None:
        _STATE.retry.cancel()
        _STATE.retry = None


def _must_defer(frame) -> bool:
    """Whether raising in ``frame`` would lose the exception or change it (see the module)."""
    if frame is not None and frame.f_code.co_name == "__del__":     # a destructor: "ignored"
        return True
    while frame is not None:
        name = frame.f_code.co_filename
        if name.startswith("<frozen importlib._bootstrap"):
            return True
        if any(part in name for part in _DEFERRING_PARTS):
            return True
        frame = frame.f_back
    return False


def _interrupted(signum: int) -> Interrupted:
    """The exception that ends the command, once: the retry of a deferred signal is cancelled
    and a later delivery (that retry, a second Ctrl-C) is ignored while the command unwinds, so
    its clean-up (an output set's staging folder removed) is not itself interrupted."""
    _STATE.raised = True
    if _STATE.retry is not None:
        _STATE.retry.cancel()
    return Interrupted(signum)


def _retry_later(signum: int) -> None:
    if _STATE.retry is not None and _STATE.retry.is_alive():
        return
    import _thread

    timer = threading.Timer(_RETRY_S, _thread.interrupt_main, args=(signum,))
    timer.daemon = True
    _STATE.retry = timer
    timer.start()


def exit_now(status: int) -> None:  # pragma: no cover - ends the process
    """Flush and leave with ``status`` at once (``os._exit``).

    CPython remembers a Ctrl-C that interrupted an embedded ``PyRun_*`` call (some extension
    modules import code that way) and then ends the process by SIGINT itself, whatever status
    ``sys.exit`` asked for; this bypasses that. The worker pools' semaphores are unlinked
    first (else the resource tracker warns of "leaked semaphore objects" after the line)."""
    _STATE.holding = True
    util = sys.modules.get("multiprocessing.util")
    if util is not None:
        try:
            util._run_finalizers(0)
        except BaseException:
            pass
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except BaseException:
            pass
    os._exit(status)


def _exit_now(signum: int) -> None:  # pragma: no cover - ends the process
    _STATE.holding = True
    try:
        sys.stderr.write(message(signum, _STATE.command) + "\n")
    except BaseException:
        pass
    exit_now(EXIT_STATUS.get(signum, 128 + signum))


def block_at_exit() -> None:
    """Block SIGINT and SIGTERM in the kernel at the very end of the interpreter's exit (an
    ``atexit`` function registered before the command runs, so it runs last): the interpreter
    then puts Python's default handlers back while it tears its modules down, and a signal
    there would end the process by the signal, with no line. Until then :func:`_handler` ends
    the process with the one line; after it, a signal is discarded with the exiting process."""
    import atexit

    if not getattr(block_at_exit, "registered", False):
        block_at_exit.registered = True
        atexit.register(_block_signals)


def _block_signals() -> None:
    if _main_thread():
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})


def hold() -> None:
    """From now on a signal is only recorded (the command's line is being printed)."""
    _STATE.holding = True


def _handler(signum, frame) -> None:
    if os.getpid() != _STATE.pid:         # a forked worker inherited the handler: behave as
        signal.signal(signum, signal.SIG_DFL if signum == signal.SIGTERM   # it would have
                      else signal.default_int_handler)
        if signum == signal.SIGTERM:
            os.kill(os.getpid(), signum)
            return
        raise KeyboardInterrupt
    if _STATE.signum is None:
        _STATE.signum = signum
    signum = _STATE.signum
    if _STATE.raised and _STATE.active:       # already unwinding: let the clean-up finish
        return
    if _STATE.depth > 0 or _STATE.holding:    # raised at the end of the deferred section
        return
    if _must_defer(frame):
        _retry_later(signum)
        return
    if not _STATE.active:                 # before main runs, or after it returned
        _exit_now(signum)
    raise _interrupted(signum)


@contextmanager
def deferred():
    """A section that a signal does not split: one received meanwhile is recorded and raised
    (:class:`Interrupted`) when the outermost section ends."""
    _STATE.depth += 1
    try:
        yield
    finally:
        _STATE.depth -= 1
        if (_STATE.depth == 0 and _STATE.signum is not None and not _STATE.holding
                and _handler_installed()):
            signum = _STATE.signum
            if _STATE.active:
                raise _interrupted(signum)
            _exit_now(signum)


def _handler_installed() -> bool:
    try:
        return signal.getsignal(signal.SIGINT) is _handler
    except ValueError:  # pragma: no cover - not the main interpreter
        return False


def raise_if_pending() -> None:
    """Raise :class:`Interrupted` if a signal was received (even one a library swallowed)."""
    if _STATE.signum is not None and _handler_installed():
        raise _interrupted(_STATE.signum)
