"""Reading and writing controller artifacts ``designs/<loop>.json`` (``mgrs-design/controller/v1``).

The one place that knows the file format. Documents are validated on write and on read against
``schema.json`` (shipped with the package) and by semantic checks the schema cannot express
(finite numbers, consistent shapes, equal sample times, a provenance digest that matches its file
list, the mission file's sampling rate). Every failure on read is an
:class:`~mgrs_design.errors.ArtifactError` with one line naming the file, the key and what is wrong.

Files are written atomically (temporary file in the same directory, fsync, ``os.replace``) in a
canonical text form: keys in the order the caller built them, floats as ``repr`` (exact
round-trip), two-space indent, one matrix row per line, trailing newline, no timestamps; the same
document always gives the same bytes.

This module imports no synthesis code (the simulator reads designs through it).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, Iterable, Mapping

import numpy as np

from ..errors import ArtifactError

__all__ = [
    "SCHEMA_NAME", "CONVENTION", "LOOPS", "Realization", "Design", "JsonController",
    "write_design", "read_design", "design_from_bytes", "validate_document", "canonical_json", "atomic_write_text",
    "atomic_write_texts",
    "inputs_sha256", "stale_inputs", "loop_dt", "schema",
]

SCHEMA_NAME = "mgrs-design/controller/v1"
"""Value of the ``schema`` key of every artifact."""

CONVENTION = "u = K y, N = F_l(P, K) (lower LFT)"
"""Value of the ``convention`` key: the sign and interconnection convention."""

LOOPS = ("drag_free", "pitch", "roll_yaw")
"""Loop names (file stems and C identifiers)."""


# -- canonical text ------------------------------------------------------------------------------
def _normalize(obj: Any, where: str = "") -> Any:
    """Plain JSON types from numpy arrays/scalars, tuples and nested containers."""
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fiu":
            return _normalize(obj.astype(float).tolist(), where)
        if obj.dtype.kind == "b":
            return obj.tolist()
        return _normalize(obj.tolist(), where)
    if isinstance(obj, Mapping):
        out = {}
        for k, v in obj.items():
            if not isinstance(k, str):
                raise ArtifactError(f"{where or '<document>'}: keys must be strings, found {k!r}")
            out[k] = _normalize(v, f"{where}.{k}" if where else k)
        return out
    if isinstance(obj, (list, tuple)):
        return [_normalize(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj)
    if obj is None or isinstance(obj, str):
        return obj
    raise ArtifactError(f"{where or '<document>'}: cannot store a {type(obj).__name__} in JSON")


def _scalar(v: Any, where: str) -> str:
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return json.dumps(v, ensure_ascii=True)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ArtifactError(f"{where}: expected a finite number, found {v!r}")
        return repr(v)
    raise ArtifactError(f"{where}: cannot store a {type(v).__name__} in JSON")


def _dump(v: Any, indent: int, where: str) -> str:
    pad, inner = " " * indent, " " * (indent + 2)
    if isinstance(v, dict):
        if not v:
            return "{}"
        items = [f"{inner}{json.dumps(k, ensure_ascii=True)}: "
                 f"{_dump(x, indent + 2, f'{where}.{k}' if where else k)}" for k, x in v.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(v, list):
        if all(not isinstance(x, (list, dict)) for x in v):
            return "[" + ", ".join(_scalar(x, f"{where}[{i}]") for i, x in enumerate(v)) + "]"
        items = [inner + _dump(x, indent + 2, f"{where}[{i}]") for i, x in enumerate(v)]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return _scalar(v, where)


def canonical_json(doc: Mapping) -> str:
    """The canonical text of a document (see the module docstring), ending with a newline.

    numpy arrays and scalars are converted to plain lists and numbers; a non-finite number
    raises :class:`ArtifactError` naming its key.
    """
    return _dump(_normalize(doc), 0, "") + "\n"


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically: temp file in the same directory, fsync, replace.

    A reader sees either the old file or the new one, never a partial file; on any error the
    temporary file is removed and the old file is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    try:  # make the rename itself durable
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:  # pragma: no cover - directories cannot be fsynced on some filesystems
        pass
    return path


def atomic_write_texts(items: Iterable[tuple[str | Path, str]]) -> list[Path]:
    """Write several files so that a failure or Ctrl-C leaves either all old or all new.

    Every text is first written to a temporary file beside its target and fsynced (any error:
    the temporaries are removed, no target is touched); then the targets are replaced one after
    the other with SIGINT held back (main thread only), so an interrupt cannot split the set.

    Parameters
    ----------
    items : iterable of (path, text)

    Returns
    -------
    list of Path
        The targets, in order.
    """
    import signal
    import threading

    items = [(Path(p), t) for p, t in items]
    staged: list[tuple[str, Path]] = []
    try:
        for path, text in items:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            staged.append((tmp, path))
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o644)
        main = threading.current_thread() is threading.main_thread()
        if main:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            while staged:
                tmp, path = staged[0]
                os.replace(tmp, path)
                staged.pop(0)
        finally:
            if main:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    finally:
        for tmp, _ in staged:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
    return [p for p, _ in items]


# -- schema and semantic checks ------------------------------------------------------------------
@lru_cache(maxsize=1)
def schema() -> dict:
    """The JSON Schema of ``mgrs-design/controller/v1`` (``mgrs_design/artifact/schema.json``)."""
    text = resources.files("mgrs_design.artifact").joinpath("schema.json").read_text("utf-8")
    return json.loads(text)


@lru_cache(maxsize=1)
def _validator():
    import jsonschema

    cls = jsonschema.validators.validator_for(schema())
    cls.check_schema(schema())
    return cls(schema())


def _path_str(parts: Iterable) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<document>"


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _schema_message(err) -> str:
    """The schema error's reason with the offending value shortened, never the reason cut.

    jsonschema messages quote the whole instance first (``{...} is not valid under ...``,
    ``Additional properties are not allowed ('x', 'y' were unexpected)``); a long instance is
    replaced by its abbreviated repr so the reason after it stays readable.
    """
    msg = err.message
    if len(msg) <= 160:
        return msg
    inst = repr(err.instance)
    if inst in msg and len(inst) > 60:
        msg = msg.replace(inst, _short(err.instance))
    if len(msg) > 240 and err.validator == "additionalProperties":
        extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
        msg = (f"additional properties are not allowed ({len(extra)} unexpected: "
               f"{_short(extra, 120)})")
    return msg


def _nonfinite(v: Any, where: str) -> str | None:
    """Key of the first NaN or infinity in ``v``, or None."""
    if isinstance(v, float):
        return None if math.isfinite(v) else where
    if isinstance(v, dict):
        for k, x in v.items():
            hit = _nonfinite(x, f"{where}.{k}" if where else k)
            if hit:
                return hit
    elif isinstance(v, list):
        for i, x in enumerate(v):
            hit = _nonfinite(x, f"{where}[{i}]")
            if hit:
                return hit
    return None


def _get(doc: Mapping, dotted: str) -> Any:
    v: Any = doc
    for k in dotted.split("."):
        v = v[k]
    return v


def _shape(rows: list, key: str, src: str) -> tuple[int, int | None]:
    """(rows, cols) of a nested-list matrix; cols None for an empty list; ragged is refused."""
    if not rows:
        return 0, None
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        raise ArtifactError(f"{src}: {key}: expected a rectangular matrix, found rows of "
                            f"lengths {sorted(widths)}")
    return len(rows), widths.pop()


def _check_abcd(doc: Mapping, key: str, src: str, n_in: int, n_out: int) -> int:
    """Check ``A (n x n), B (n x n_in), C (n_out x n), D (n_out x n_in)``; return n."""
    blk = _get(doc, key)
    nA, cA = _shape(blk["A"], f"{key}.A", src)
    n = nA
    want = {"A": (n, n), "B": (n, n_in), "C": (n_out, n), "D": (n_out, n_in)}
    for name in "ABCD":
        r, c = _shape(blk[name], f"{key}.{name}", src)
        er, ec = want[name]
        # a matrix with no rows cannot show its columns, and one with no columns shows []-rows
        if r != er or (r and c != ec):
            found = f"{r}x{c if c is not None else 0}"
            raise ArtifactError(f"{src}: {key}.{name}: expected shape {er}x{ec}, found {found}")
    return n


def loop_dt(mission: Any, loop: str) -> float:
    """The sample time [s] of ``loop`` from the mission file's ``[sampling]`` table."""
    hz = mission.sampling.drag_free_hz if loop == "drag_free" else mission.sampling.attitude_hz
    return 1.0 / hz


def validate_document(doc: Mapping, source: str = "<document>", *, mission: Any = None,
                      dt_rtol: float | None = None) -> None:
    """Check a (normalized) document; raise :class:`ArtifactError` with one line if it is bad.

    Checks, in order: an object, the schema name, no NaN or infinity anywhere, the JSON Schema,
    consistent shapes (``A`` square, ``B``, ``C``, ``D`` and the signal-name lists agree with the
    ``n_*`` counts, controller ``n_measurement -> n_control``), the plant and controller sample
    times equal, ``provenance.inputs_sha256`` equal to the digest of ``input_files``, and, when a
    mission is given, ``dt`` equal to ``1 / [sampling] drag_free_hz`` (drag-free) or
    ``attitude_hz`` (attitude) and ``delay_samples`` equal to ``[sampling] delay_samples``.

    Parameters
    ----------
    doc : Mapping
        The document (plain JSON types).
    source : str
        File name used in messages.
    mission : Mission, optional
        Mission whose ``[sampling]`` table the sample times must match.
    dt_rtol : float, optional
        Relative tolerance on sample-time equality. Default ``16 * eps``: the file stores
        ``repr`` floats, so equal rates give equal numbers up to the division ``1 / hz``.
    """
    src = str(source)
    if not isinstance(doc, Mapping):
        raise ArtifactError(f"{src}: <document>: expected a JSON object, found "
                            f"{type(doc).__name__}")
    if doc.get("schema") != SCHEMA_NAME:
        raise ArtifactError(f"{src}: schema: expected {SCHEMA_NAME!r}, found "
                            f"{_short(doc.get('schema', '<missing>'))}")
    bad = _nonfinite(dict(doc), "")
    if bad:
        raise ArtifactError(f"{src}: {bad}: expected a finite number, found "
                            f"{_short(_lookup(doc, bad))}")
    errors = sorted(_validator().iter_errors(doc), key=lambda e: (list(e.absolute_path),
                                                                    e.validator))
    if errors:
        import jsonschema

        err = jsonschema.exceptions.best_match(errors)
        msg = _schema_message(err)
        raise ArtifactError(f"{src}: {_path_str(err.absolute_path)}: {msg} (schema.json)")

    gp = doc["generalized_plant"]
    nw, nz, nu, ny = (gp["n_exogenous"], gp["n_performance"], gp["n_control"],
                      gp["n_measurement"])
    for key, want in (("inputs", nw + nu), ("outputs", nz + ny)):
        if len(gp[key]) != want:
            raise ArtifactError(f"{src}: generalized_plant.{key}: expected {want} names "
                                f"(n_exogenous/n_performance + n_control/n_measurement), "
                                f"found {len(gp[key])}")
    _check_abcd(doc, "generalized_plant", src, nw + nu, nz + ny)
    _check_abcd(doc, "generalized_plant_discrete", src, nw + nu, nz + ny)
    ctl = doc["controller"]
    for key, want in (("inputs", ny), ("outputs", nu)):
        if len(ctl[key]) != want:
            raise ArtifactError(f"{src}: controller.{key}: expected {want} names "
                                f"(n_{'measurement' if key == 'inputs' else 'control'}), "
                                f"found {len(ctl[key])}")
    _check_abcd(doc, "controller.continuous", src, ny, nu)
    _check_abcd(doc, "controller.discrete", src, ny, nu)

    rtol = 16 * np.finfo(float).eps if dt_rtol is None else float(dt_rtol)
    dt = ctl["discrete"]["dt"]
    dtp = doc["generalized_plant_discrete"]["dt"]
    if abs(dtp - dt) > rtol * dt:
        raise ArtifactError(f"{src}: generalized_plant_discrete.dt: expected the controller's "
                            f"dt {dt!r}, found {dtp!r}")
    prov = doc["provenance"]
    digest = _digest(prov["input_files"])
    if digest != prov["inputs_sha256"]:
        raise ArtifactError(f"{src}: provenance.inputs_sha256: expected the digest of "
                            f"provenance.input_files {digest}, found {prov['inputs_sha256']}")
    if mission is not None:
        want = loop_dt(mission, doc["loop"])
        rate = "drag_free_hz" if doc["loop"] == "drag_free" else "attitude_hz"
        if abs(dt - want) > rtol * want:
            raise ArtifactError(
                f"{src}: controller.discrete.dt: expected {want!r} s (1 / [sampling] {rate} of "
                f"{mission.source}), found {dt!r}; run make designs")
        ds = ctl["discrete"]["delay_samples"]
        if ds != mission.sampling.delay_samples:
            raise ArtifactError(
                f"{src}: controller.discrete.delay_samples: expected "
                f"{mission.sampling.delay_samples} ([sampling] delay_samples of "
                f"{mission.source}), found {ds}; run make designs")


def _lookup(doc: Mapping, dotted: str) -> Any:
    v: Any = doc
    for part in dotted.replace("[", ".[").split("."):
        if not part:
            continue
        v = v[int(part[1:-1])] if part.startswith("[") else v[part]
    return v


# -- provenance ----------------------------------------------------------------------------------
def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 16), b""):
            h.update(chunk)
    return h.hexdigest()


def _digest(per_file: Mapping[str, str]) -> str:
    """sha256 of the ``sha256sum``-style manifest ``"<sha>  <path>\\n"`` sorted by path."""
    manifest = "".join(f"{per_file[p]}  {p}\n" for p in sorted(per_file))
    return hashlib.sha256(manifest.encode("utf-8")).hexdigest()


def _relative(path: str | Path, root: Path) -> str:
    p = Path(path)
    full = (p if p.is_absolute() else root / p).resolve()
    try:
        return full.relative_to(root.resolve()).as_posix()
    except ValueError:
        raise ArtifactError(f"{path}: expected a file under {root}, found one outside it") from None


def inputs_sha256(paths: Iterable[str | Path], root: str | Path, *,
                  parsed: Mapping[str, str] | None = None) -> tuple[str, dict[str, str]]:
    """Digest of the input files of a design, for ``provenance``.

    Parameters
    ----------
    paths : iterable of path-like
        Input files (absolute, or relative to ``root``), e.g. ``weights/mission.toml``.
    root : path-like
        Repository root; stored paths are POSIX paths relative to it.

    Returns
    -------
    digest : str
        sha256 (hex) of the manifest ``"<file sha256>  <relative path>\\n"`` sorted by path, the
        output format of ``sha256sum``: ``cd root && sha256sum FILES | sort -k2 | sha256sum``
        reproduces it.
    per_file : dict
        ``{relative path: file sha256}``, sorted by path (``provenance.input_files``).

    Other Parameters
    ----------------
    parsed : mapping, optional
        ``{resolved path: sha256}`` of the bytes the loaders actually parsed
        (:func:`mgrs_design.config.recording_reads`). When given, these are used and the files
        are not read again, so the digest describes exactly what the design was made from.
    """
    root = Path(root)
    per_file: dict[str, str] = {}
    for p in paths:
        rel = _relative(p, root)
        full = root / rel
        if parsed is not None:
            sha = parsed.get(str(full.resolve()))
            if sha is None:
                raise ArtifactError(f"{full}: expected an input file read by the loaders, "
                                    "found one that was not parsed")
            per_file[rel] = sha
            continue
        if not full.is_file():
            raise ArtifactError(f"{full}: expected an existing input file, found none")
        per_file[rel] = _file_sha256(full)
    if not per_file:
        raise ArtifactError("inputs_sha256: expected at least one input file, found none")
    per_file = dict(sorted(per_file.items()))
    return _digest(per_file), per_file


def stale_inputs(design: "Design | Mapping", root: str | Path) -> list[str]:
    """Input files of ``design`` that changed or disappeared since it was made.

    Parameters
    ----------
    design : Design or Mapping
        A design (or its document) with ``provenance.input_files``.
    root : path-like
        Repository root the recorded paths are relative to.

    Returns
    -------
    list of str
        Relative paths whose current sha256 differs from the recorded one, or that are missing,
        in sorted order; empty when the design is up to date.
    """
    prov = design.provenance if isinstance(design, Design) else design["provenance"]
    root = Path(root)
    stale = []
    for rel, sha in sorted(prov["input_files"].items()):
        full = root / rel
        if not full.is_file() or _file_sha256(full) != sha:
            stale.append(rel)
    return stale


# -- the in-memory design ------------------------------------------------------------------------
def _frozen(rows: list, shape: tuple[int, int]) -> np.ndarray:
    a = np.array(rows, dtype=float).reshape(shape)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Realization:
    """A state-space realization as read-only numpy arrays; ``dt`` None for continuous time."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float | None = None

    @property
    def nstates(self) -> int:
        return self.A.shape[0]

    @property
    def ninputs(self) -> int:
        return self.D.shape[1]

    @property
    def noutputs(self) -> int:
        return self.D.shape[0]

    def abcd(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` (read-only arrays)."""
        return self.A, self.B, self.C, self.D

    def to_statespace(self):
        """A :class:`control.StateSpace` (``dt`` = None gives continuous time)."""
        import control

        args = [np.array(m) for m in self.abcd()]
        return control.ss(*args) if self.dt is None else control.ss(*args, self.dt)

    @classmethod
    def _from(cls, blk: Mapping, n_in: int, n_out: int, dt: float | None = None):
        n = len(blk["A"])
        return cls(_frozen(blk["A"], (n, n)), _frozen(blk["B"], (n, n_in)),
                   _frozen(blk["C"], (n_out, n)), _frozen(blk["D"], (n_out, n_in)), dt)


@dataclass(frozen=True)
class Design:
    """A validated controller artifact.

    Attributes
    ----------
    path : Path
        File it was read from.
    loop : str
        ``drag_free``, ``pitch`` or ``roll_yaw``.
    gamma, peak_frequency_hz : float
        Certified continuous ||F_l(P, K)||inf and its peak frequency [Hz].
    P, P_discrete : Realization
        Continuous generalized plant (with Pade delay; inputs ``[w, u]``, outputs ``[z, y]``) and
        the delay-free plant by zero-order hold (``dt`` set).
    K, K_discrete : Realization
        Continuous controller and the exported discrete one (Tustin, output delay, realization
        used verbatim by the C header), ``u = K y``.
    dt : float
        Controller sample time [s].
    n_exogenous, n_performance, n_control, n_measurement : int
        Signal counts of ``P``.
    plant_inputs, plant_outputs, controller_inputs, controller_outputs : tuple of str
        Signal names (controller names carry units, e.g. ``"r_cx [m]"``).
    delay_samples : int
        Output delay inside ``K_discrete``.
    realization : str
        State coordinates of ``K_discrete`` (e.g. ``"balanced"``).
    metrics, provenance : Mapping
        Read-only views of the document's blocks.
    raw : dict
        The parsed document.
    """

    path: Path
    loop: str
    gamma: float
    peak_frequency_hz: float
    P: Realization
    P_discrete: Realization
    K: Realization
    K_discrete: Realization
    dt: float
    n_exogenous: int
    n_performance: int
    n_control: int
    n_measurement: int
    plant_inputs: tuple[str, ...]
    plant_outputs: tuple[str, ...]
    controller_inputs: tuple[str, ...]
    controller_outputs: tuple[str, ...]
    delay_samples: int
    realization: str
    metrics: Mapping[str, Any]
    provenance: Mapping[str, Any]
    raw: dict = field(repr=False, compare=False)

    @property
    def inputs_sha256(self) -> str:
        return self.provenance["inputs_sha256"]

    @classmethod
    def from_document(cls, doc: Mapping, path: str | Path = "<document>") -> "Design":
        """Build from a document already checked by :func:`validate_document`."""
        gp, gpd, ctl = doc["generalized_plant"], doc["generalized_plant_discrete"], \
            doc["controller"]
        nw, nz, nu, ny = (gp["n_exogenous"], gp["n_performance"], gp["n_control"],
                          gp["n_measurement"])
        kd = ctl["discrete"]
        prov = dict(doc["provenance"])
        prov["input_files"] = MappingProxyType(dict(prov["input_files"]))
        return cls(
            path=Path(path), loop=doc["loop"], gamma=float(doc["gamma"]),
            peak_frequency_hz=float(doc["peak_frequency_hz"]),
            P=Realization._from(gp, nw + nu, nz + ny),
            P_discrete=Realization._from(gpd, nw + nu, nz + ny, float(gpd["dt"])),
            K=Realization._from(ctl["continuous"], ny, nu),
            K_discrete=Realization._from(kd, ny, nu, float(kd["dt"])),
            dt=float(kd["dt"]), n_exogenous=nw, n_performance=nz, n_control=nu,
            n_measurement=ny, plant_inputs=tuple(gp["inputs"]),
            plant_outputs=tuple(gp["outputs"]), controller_inputs=tuple(ctl["inputs"]),
            controller_outputs=tuple(ctl["outputs"]), delay_samples=int(kd["delay_samples"]),
            realization=kd["realization"], metrics=MappingProxyType(dict(doc["metrics"])),
            provenance=MappingProxyType(prov), raw=dict(doc))


# -- public read / write -------------------------------------------------------------------------
def write_design(path: str | Path, doc: Mapping, *, mission: Any = None) -> Path:
    """Validate ``doc`` and write it atomically in canonical form.

    Parameters
    ----------
    path : path-like
        Target, e.g. ``designs/drag_free.json``; its directory is created if needed.
    doc : Mapping
        The document, keys in the order they should appear; numpy arrays are accepted.
    mission : Mission, optional
        Also check the sample times against its ``[sampling]`` table.

    Returns
    -------
    Path
        ``path``. Raises :class:`ArtifactError` (and leaves any existing file untouched) when the
        document is invalid.
    """
    plain = _normalize(doc)
    validate_document(plain, str(path), mission=mission)
    return atomic_write_text(path, _dump(plain, 0, "") + "\n")


def read_design(path: str | Path, *, mission: Any = None) -> Design:
    """Read and validate a design artifact.

    Parameters
    ----------
    path : path-like
        A ``designs/<loop>.json`` file.
    mission : Mission or path-like, optional
        When given, the controller ``dt`` must equal ``1 / rate`` of the loop's ``[sampling]``
        entry and ``delay_samples`` the mission's. None skips that check.

    Returns
    -------
    Design

    Raises
    ------
    ArtifactError
        One line naming the file and what is wrong (missing file, invalid JSON, schema name,
        NaN, wrong shape, dt disagreeing with the mission file, ...).
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ArtifactError(f"{path}: expected a design file, found none; run make designs") \
            from None
    except IsADirectoryError:
        raise ArtifactError(f"{path}: <file>: expected a design file, found a directory") \
            from None
    except OSError as exc:
        raise ArtifactError(f"{path}: <file>: expected a readable design file, found "
                            f"<{exc.strerror or exc}>") from None
    return design_from_bytes(data, path, mission=mission)


def design_from_bytes(data: bytes, path: str | Path = "<document>", *,
                      mission: Any = None) -> Design:
    """Parse and validate the bytes of a design file (read once by the caller, e.g. verified
    against an output-set manifest); same checks and messages as :func:`read_design`."""
    path = Path(path)
    if mission is not None and not hasattr(mission, "sampling"):
        from ..mission import load_mission

        mission = load_mission(mission)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ArtifactError(f"{path}: <file>: expected UTF-8 JSON, found undecodable bytes at "
                            f"byte {exc.start}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ArtifactError(f"{path}: invalid JSON at line {exc.lineno} column {exc.colno}: "
                            f"{exc.msg}") from None
    except RecursionError:
        raise ArtifactError(f"{path}: <document>: expected a design document, found JSON "
                            "nested too deeply to parse") from None
    try:
        validate_document(doc, str(path), mission=mission)
    except RecursionError:
        raise ArtifactError(f"{path}: <document>: expected a design document, found values "
                            "nested too deeply to check") from None
    return Design.from_document(doc, path)


# -- reference implementation of the exported discrete controller --------------------------------
class JsonController:
    """The discrete controller of a design, stepped in double precision from the JSON.

    The reference the C header is compared with (``x+ = A x + B y``, ``u = C x + D y``), with the
    same ``reset()`` / ``step(y)`` interface as :class:`~mgrs_design.artifact.c_header.CController`.

    Parameters
    ----------
    design : Design
        A design read by :func:`read_design`.
    """

    def __init__(self, design: Design):
        K = design.K_discrete
        self.A, self.B, self.C, self.D = (np.array(m) for m in K.abcd())
        self.nx, self.ny, self.nu = K.nstates, K.ninputs, K.noutputs
        self.dt = design.dt
        self.x = np.zeros(self.nx)

    def reset(self) -> None:
        """Zero the state."""
        self.x = np.zeros(self.nx)

    def step(self, y) -> np.ndarray:
        """One sample: return ``u = C x + D y`` and advance ``x <- A x + B y``."""
        y = np.asarray(y, dtype=float).reshape(self.ny)
        u = self.C @ self.x + self.D @ y
        self.x = self.A @ self.x + self.B @ y
        return u
