"""Advisory locks of an output set, and staging folders that only their owner removes.

Every output set ``<dir>/<name>`` has a lock file beside it, ``<dir>/.<name>.lock`` (created
on first use, never removed: removing a lock file races with a process opening it). A writer
holds it exclusively (``flock(LOCK_EX)``) from the moment it starts staging the new set until
the switch is done and the old set removed; a reader (``read_set``, ``check``, ``figures``)
holds it shared (``LOCK_SH``) while it reads, so it sees one whole set and never a file of the
next one beside the manifest of the last. A second writer, or a reader during a write, waits.

A stale lock cannot happen: ``flock`` locks belong to the open file, and the kernel releases
them when the process holding them ends, however it ends (SIGKILL included). Where the lock file
cannot be created (a read-only folder, which no writer can change either), a reader reads
without it and :func:`~.outputset.read_set` re-reads when the manifest changed under it.

Staging folders (``.<name>.stage-<pid>-<random>``) are locked the same way by the process
that made them, for as long as it uses them (``flock`` on the folder itself). A leftover is
removed (by the next writer, under the set's lock) only when its owner is provably gone: the
folder's lock is free *and* no process with the pid in its name exists (the owner's own
process: the lock alone decides). Locks are per open file, so this holds between threads'
separate opens in one process too. Locks are re-entrant within a process: a writer that reads
its own set, or a nested reader, does not wait for itself.
"""

from __future__ import annotations

import fcntl
import os
import re
import secrets
import threading
from contextlib import contextmanager
from pathlib import Path

__all__ = ["lock_path", "set_lock", "new_stage", "release_stage", "owner_gone", "STAGE_RE",
           "TEMP_RE"]

STAGE_RE = re.compile(r"^\..+\.(stage|old)-(\d+)-[0-9a-f]+$")
"""Names of staging folders and of the fallback's old sets: the owner's pid, a random tag."""

TEMP_RE = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")
"""Per-file temporaries of the atomic writers (``tempfile.mkstemp(prefix=".<name>.")``)."""

_LOCK = threading.Lock()
_HELD: dict[str, list] = {}          # lock file -> [fd, mode, count, pid]
_STAGES: dict[str, int] = {}         # staging folder -> fd holding its lock


def lock_path(target: str | Path) -> Path:
    """The lock file of the output set ``target``: ``.<name>.lock`` beside it."""
    target = Path(target)
    return target.parent / f".{target.name}.lock"


def _open_lock(path: Path, shared: bool, create: bool = True) -> int | None:
    """The lock file opened (created by a writer, or a reader of an existing set), or None
    for a reader where there is none and none can be made."""
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0)
    try:
        if create:
            return os.open(path, flags, 0o644)
    except OSError:
        if not shared:
            raise
    try:                       # a read-only or missing folder: lock a writer's file, if any
        return os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError:
        return None


@contextmanager
def set_lock(target: str | Path, *, shared: bool = False):
    """Hold the lock of the output set ``target``: exclusive (a writer) or ``shared`` (a
    reader), waiting for it as long as another process holds it.

    Re-entrant in one process: inside an exclusive hold, any request is granted at once;
    inside a shared hold, an exclusive request converts the lock (``flock`` conversion).
    A shared request where no lock file can be made yields unlocked.
    """
    path = lock_path(target)
    key = os.path.realpath(path)
    mode = fcntl.LOCK_SH if shared else fcntl.LOCK_EX
    with _LOCK:
        entry = _HELD.get(key)
        if entry is not None and entry[3] != os.getpid():     # inherited over a fork: not ours
            del _HELD[key]
            entry = None
    if entry is not None:
        converted = entry[1] == fcntl.LOCK_SH and mode == fcntl.LOCK_EX
        if converted:
            fcntl.flock(entry[0], fcntl.LOCK_EX)
            entry[1] = fcntl.LOCK_EX
        entry[2] += 1
        try:
            yield
        finally:
            entry[2] -= 1
            if converted:
                fcntl.flock(entry[0], fcntl.LOCK_SH)
                entry[1] = fcntl.LOCK_SH
        return
    fd = _open_lock(path, shared, create=not shared or Path(target).is_dir())
    if fd is None:
        yield
        return
    try:
        fcntl.flock(fd, mode)          # blocks; a signal interrupts the wait
    except BaseException:
        os.close(fd)
        raise
    entry = [fd, mode, 1, os.getpid()]
    with _LOCK:
        _HELD[key] = entry
    try:
        yield
    finally:
        with _LOCK:
            _HELD.pop(key, None)
        os.close(fd)                   # closing the last descriptor releases the lock


def new_stage(target: str | Path, kind: str = "stage") -> Path:
    """A fresh empty folder ``.<name>.<kind>-<pid>-<random>`` beside ``target``, locked by this
    process until :func:`release_stage` (or the process ends)."""
    target = Path(target)
    path = target.parent / f".{target.name}.{kind}-{os.getpid()}-{secrets.token_hex(4)}"
    os.mkdir(path, 0o755)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError:  # pragma: no cover - a folder we just made
        return path
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:  # pragma: no cover - a filesystem without flock on folders: pid only
        os.close(fd)
        return path
    with _LOCK:
        _STAGES[str(path)] = fd
    return path


def release_stage(path: str | Path) -> None:
    """Drop this process's lock on the staging folder ``path`` (before or after removing it)."""
    with _LOCK:
        fd = _STAGES.pop(str(path), None)
    if fd is not None:
        os.close(fd)


def _pid_exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:          # someone else's process: alive
        return True
    return True


def owner_gone(path: str | Path) -> bool:
    """Whether the staging folder ``path`` is a leftover: its lock is free and the process
    named by its pid does not exist (or is this one, whose own stages hold their lock)."""
    path = Path(path)
    m = STAGE_RE.match(path.name)
    if m is None:
        return False
    pid = int(m.group(2))
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        return False
    except OSError:
        fd = None
    if fd is not None:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False                       # a live owner holds it
        except OSError:
            pass                               # no flock on folders here: the pid decides
        finally:
            os.close(fd)
    return pid == os.getpid() or not _pid_exists(pid)
