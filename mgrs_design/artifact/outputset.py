"""Output sets: a directory of files written and replaced as one commit, with a manifest.

An output set is ``designs/``, a ``mc --out`` directory or a ``simulate --out`` directory.
:func:`commit_set` stages the *whole* set in a fresh sibling directory
``.<name>.stage-<pid>-<random>`` (every file written with ``os.write`` and fsynced, the manifest
last, the directory fsynced), then switches it in with one atomic exchange of the two
directories (Linux ``renameat2(RENAME_EXCHANGE)`` through ctypes), SIGINT and SIGTERM held back
meanwhile; the old set, now under the staging name, is then removed. A reader, or a process
killed at any instant (SIGKILL included), sees either the entire old set or the entire new one.

Where ``renameat2`` is missing (another OS, a filesystem without it) the fallback is two
renames: ``<name>`` -> ``.<name>.old-<pid>-<random>``, then the stage -> ``<name>``; a process
killed between the two leaves no ``<name>``, and the next :func:`commit_set` or
:func:`recover` renames the ``.old-`` directory back first. Leftover ``.stage-`` / ``.old-``
directories and the per-file ``.<file>.<random>.tmp`` temporaries of older versions are removed
by the next commit.

``SHA256SUMS`` (written last, inside the set) lists every member file with its sha256 in the
``sha256sum`` format (``cd designs && sha256sum -c SHA256SUMS`` verifies it), after a first
line holding the set digest, the sha256 of those member lines. :func:`read_set` checks it and returns the bytes of the requested members, read once,
so the caller parses exactly the bytes that were verified.
"""

from __future__ import annotations

import ctypes
import errno
import hashlib
import os
import re
import secrets
import shutil
from pathlib import Path
from typing import Iterable, Mapping

from ..errors import ArtifactError
from ..project import DESIGN_COMMAND
from .files import fsync_dir, listing_sha256, read_file_bytes, signals_held
from .files import write_new_file as _write_file

__all__ = ["MANIFEST_NAME", "SET_SCHEMA", "commit_set", "read_set", "load_manifest", "recover", "set_digest",
           "manifest_text", "exchange_supported", "scratch_dir"]

MANIFEST_NAME = "SHA256SUMS"
"""File name of the manifest inside every output set."""

SET_SCHEMA = "mgrs-design/output-set/v1"
"""Value of the manifest's ``schema`` key."""

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100
_TEMP = re.compile(r"^\..+\.tmp$")
_ANY_STAGE = re.compile(r"^\..+\.(stage|old)-\d+-[0-9a-f]+$")


def _stage_re(name: str) -> re.Pattern:
    return re.compile(rf"^\.{re.escape(name)}\.(stage|old)-\d+-[0-9a-f]+$")


def set_digest(files: Mapping[str, str]) -> str:
    """sha256 (hex) of ``"<sha256>  <name>\\n"`` lines sorted by name."""
    return listing_sha256(files)


def manifest_text(files: Mapping[str, bytes]) -> str:
    """The manifest text of a set of ``{name: bytes}``.

    A first line ``# mgrs-design/output-set/v1 set_sha256 <digest>``, then one
    ``"<sha256>  <name>"`` line per member sorted by name: the ``sha256sum`` format, so
    ``cd designs && sha256sum -c SHA256SUMS`` verifies the files (it skips the comment line),
    and the set digest is the sha256 of those member lines.
    """
    shas = {n: hashlib.sha256(files[n]).hexdigest() for n in sorted(files)}
    body = "".join(f"{shas[n]}  {n}\n" for n in sorted(shas))
    return f"# {SET_SCHEMA} set_sha256 {set_digest(shas)}\n" + body


# -- the atomic switch ---------------------------------------------------------------------------
_libc = None


def _renameat2():
    global _libc
    if _libc is None:
        try:
            _libc = ctypes.CDLL(None, use_errno=True)
        except OSError:  # pragma: no cover - no C library to load
            _libc = False
    fn = getattr(_libc, "renameat2", None) if _libc else None
    if fn is not None:
        fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
        fn.restype = ctypes.c_int
    return fn


def exchange_supported() -> bool:
    """Whether ``renameat2`` is available (Linux, glibc >= 2.28)."""
    return _renameat2() is not None


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap directories ``a`` and ``b``; False when the OS cannot (use the fallback)."""
    fn = _renameat2()
    if fn is None:
        return False
    rc = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def recover(target: str | Path) -> None:
    """Finish or undo an interrupted commit of ``target``; remove every leftover.

    A missing ``target`` beside a ``.old-`` directory (the fallback killed between its two
    renames) gets the old set back; ``.stage-`` and ``.old-`` directories are then removed, and
    so are ``.<file>.<random>.tmp`` temporaries inside ``target``.
    """
    target = Path(target)
    parent = target.parent
    if not parent.is_dir():
        return
    pat = _stage_re(target.name)
    left = sorted(p for p in parent.iterdir() if pat.match(p.name))
    if not target.exists():
        olds = [p for p in left if ".old-" in p.name]
        if olds:
            os.rename(olds[-1], target)
            left.remove(olds[-1])
    for p in left:
        shutil.rmtree(p, ignore_errors=True)
    if target.is_dir():
        for p in target.iterdir():
            if _TEMP.match(p.name) and p.is_file():
                try:
                    p.unlink()
                except OSError:  # pragma: no cover
                    pass


def _link_or_copy(src, dst):
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def commit_set(target: str | Path, files: Mapping[str, str | bytes], *,
               carry: Iterable[str] = (), keep_other_files: bool = False,
               keep_dirs: bool = True) -> Path:
    """Replace the output set ``target`` by ``files`` in one atomic switch.

    Parameters
    ----------
    target : path-like
        The set's directory (created if missing).
    files : mapping of name -> str or bytes
        Top-level member files (text is written as UTF-8).
    carry : iterable of str
        Members of the current set copied unchanged into the new one when present (e.g. the
        other loops' files when one loop is redesigned); they are listed in the new manifest.
    keep_other_files : bool
        Also copy every other regular file of the current set (not listed in the manifest).
    keep_dirs : bool
        Carry the current set's sub-directories (hard links where possible), e.g. ``designs/mc``
        or a compiled-controller ``build/``.

    Returns
    -------
    Path
        ``target``.

    Raises
    ------
    ArtifactError
        One line when the set cannot be written (full disk, no permission, a member path that
        is a directory, ...); the current set is then left exactly as it was and the staging
        directory is removed.
    """
    target = Path(target)
    data = {n: (v.encode("utf-8") if isinstance(v, str) else bytes(v)) for n, v in files.items()}
    for n in data:
        if n == MANIFEST_NAME or "/" in n or n.startswith("."):
            raise ValueError(f"commit_set: member name {n!r} is not allowed")
    stage = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        recover(target)
        if target.exists() and not target.is_dir():
            raise ArtifactError(f"{target}: <file>: expected a directory for the output set, "
                                "found a file")
        stage = target.parent / f".{target.name}.stage-{os.getpid()}-{secrets.token_hex(4)}"
        os.mkdir(stage, 0o755)
        carry = set(carry)
        if target.is_dir():
            for entry in sorted(target.iterdir()):
                name = entry.name
                if (name in data or name == MANIFEST_NAME or _TEMP.match(name)
                        or _ANY_STAGE.match(name)):
                    continue
                if entry.is_dir() and not entry.is_symlink():
                    if keep_dirs:
                        shutil.copytree(entry, stage / name, symlinks=True,
                                        copy_function=_link_or_copy)
                elif entry.is_file() and (name in carry or keep_other_files):
                    raw = entry.read_bytes()
                    _write_file(stage / name, raw)
                    if name in carry:
                        data[name] = raw
        for name in sorted(n for n in data if n in files):
            _write_file(stage / name, data[name])
        _write_file(stage / MANIFEST_NAME, manifest_text(data).encode("utf-8"))
        fsync_dir(stage)
        with signals_held():
            if not target.exists():
                os.rename(stage, target)
                stage = None
            elif _exchange(stage, target):
                pass                                # stage now holds the old set
            else:                                   # fallback: two renames, see recover()
                old = target.parent / f".{target.name}.old-{os.getpid()}-{secrets.token_hex(4)}"
                os.rename(target, old)
                os.rename(stage, target)
                stage = old
            fsync_dir(target.parent)
            if stage is not None:
                shutil.rmtree(stage, ignore_errors=True)
                stage = None
    except OSError as exc:
        raise ArtifactError(f"{target}: <output set>: expected a writable directory with room "
                            f"for the new files, found <{exc.strerror or exc}>; the previous "
                            "files are intact") from None
    finally:
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
    return target


def scratch_dir(target: str | Path) -> Path:
    """A fresh empty directory beside ``target`` for rendering files before :func:`commit_set`;
    its name is a staging name, so a run killed before it is removed leaves nothing the next
    commit does not clean (:func:`recover`). The caller removes it."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    path = target.parent / f".{target.name}.stage-{os.getpid()}-{secrets.token_hex(4)}"
    os.mkdir(path, 0o755)
    return path


# -- reading a set -------------------------------------------------------------------------------
def load_manifest(target: Path) -> dict:
    """The parsed and digest-checked manifest of the output set ``target``:
    ``{"schema", "files": {name: sha256}, "set_sha256"}``; :class:`ArtifactError` (one line)
    when it is missing, malformed or its set digest does not match its listing."""
    mpath = target / MANIFEST_NAME
    raw = read_file_bytes(mpath, "the manifest of the output set",
                          missing=f" (an incomplete or hand-assembled set); run {DESIGN_COMMAND}")
    head = f"# {SET_SCHEMA} set_sha256 "
    try:
        lines = raw.decode("ascii").splitlines()
    except UnicodeDecodeError:
        lines = []
    line_re = re.compile(r"^([0-9a-f]{64})  ([^/\s][^/]*)$")
    files: dict[str, str] = {}
    ok = bool(lines) and lines[0].startswith(head) and len(lines[0]) == len(head) + 64
    for line in lines[1:] if ok else ():
        m = line_re.match(line)
        if not m or m.group(2) in files:
            ok = False
            break
        files[m.group(2)] = m.group(1)
    if not ok:
        raise ArtifactError(f"{mpath}: expected a {SET_SCHEMA!r} manifest (a set_sha256 line, "
                            "then sha256sum lines), found another text")
    recorded = lines[0][len(head):]
    digest = set_digest(files)
    if digest != recorded:
        raise ArtifactError(f"{mpath}: set_sha256: expected the digest of the listed files "
                            f"{digest}, found {recorded}")
    return {"schema": SET_SCHEMA, "files": files, "set_sha256": recorded}


def read_set(target: str | Path, names: Iterable[str]) -> dict[str, bytes]:
    """Verify members of the output set ``target`` against its manifest; return their bytes.

    Parameters
    ----------
    target : path-like
        The set's directory.
    names : iterable of str
        Members required (each must be listed in the manifest and match its sha256).

    Returns
    -------
    dict
        ``{name: bytes}``, the bytes read once and verified.

    Raises
    ------
    ArtifactError
        One line: no or invalid manifest, a member missing from it or from the directory, or a
        file whose sha256 differs from the manifest (changed after the set was written).
    """
    target = Path(target)
    doc = load_manifest(target)
    out = {}
    for name in names:
        path = target / name
        want = doc["files"].get(name)
        if want is None:
            raise ArtifactError(f"{path}: expected a member of the output set listed in "
                                f"{MANIFEST_NAME}, found none; run {DESIGN_COMMAND}")
        raw = read_file_bytes(path, f"the file listed in {MANIFEST_NAME}",
                              missing=f"; run {DESIGN_COMMAND}")
        got = hashlib.sha256(raw).hexdigest()
        if got != want:
            raise ArtifactError(f"{path}: expected sha256 {want[:16]}... recorded in "
                                f"{MANIFEST_NAME}, found {got[:16]}... (changed after the set "
                                f"was written); run {DESIGN_COMMAND}")
        out[name] = raw
    return out
