"""The design set ``designs/``: every declared loop's JSON and C header, verified as one unit.

One function, :func:`load_design_set`, is what ``check``, ``mc`` and ``simulate`` read designs
through: the manifest (:mod:`.outputset`) must list every declared loop's ``<loop>.json`` and
``<loop>.h`` with the sha256 of the bytes on disk, each JSON is parsed from exactly the bytes
that were verified, each header must equal the header regenerated from its JSON byte for byte,
and the design must be current: its input files unchanged (:func:`stale_inputs`) and its sample
time and delay those of the mission file (a ``[sampling]`` change is a stale design, not a
corrupt one).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

from mgrs_design.errors import ArtifactError
from mgrs_design.inputs.project import DESIGN_COMMAND, DESIGNS_DIR
from mgrs_design.artifact.c_header import header_text
from mgrs_design.artifact.model import Design, design_from_bytes
from mgrs_design.artifact.provenance import stale_inputs
from mgrs_design.artifact.validation import LOOPS, loop_dt, sampling_rate_key
from mgrs_design.artifact.outputset import read_set

__all__ = ["DesignFiles", "document_files", "design_set_files", "set_members", "sampling_mismatch", "header_mismatch",
           "read_design_files", "load_design_set", "CERTIFICATE_SUFFIX", "certificate_name",
           "certificate_members"]

CERTIFICATE_SUFFIX = ".certificate.npz"
"""The mixed-mu certificate of a committed design: ``designs/<loop>.certificate.npz``
(written by ``mgrs-design certify``, verified by ``check``)."""


def set_members(loops: Iterable[str] = LOOPS) -> list[str]:
    """File names of the design set: ``<loop>.json`` and ``<loop>.h`` per loop."""
    return [f"{loop}{ext}" for loop in loops for ext in (".json", ".h")]


def certificate_name(loop: str) -> str:
    """``<loop>.certificate.npz``: the certificate member of ``loop`` in the design set."""
    return f"{loop}{CERTIFICATE_SUFFIX}"


def certificate_members(loops: Iterable[str] = LOOPS) -> list[str]:
    """The certificate members of the design set, one per loop. They are listed in the set's
    manifest when present, and carried unchanged when ``design`` rewrites a design (``check``
    then finds the certificate stale: it names the design it certifies by its sha256)."""
    return [certificate_name(loop) for loop in loops]


@dataclass(frozen=True)
class DesignFiles:
    """A design parsed from verified bytes, with the header bytes that accompany it."""

    design: Design
    json_bytes: bytes
    header_bytes: bytes


def sampling_mismatch(design: Design, mission: Any, *, dt_rtol: float | None = None
                      ) -> str | None:
    """Why ``design`` does not match the mission's ``[sampling]`` table (None: it does).

    ``dt_rtol`` defaults to 16 eps, as in :func:`~.validation.validate_document`.
    """
    import numpy as np

    rtol = 16 * np.finfo(float).eps if dt_rtol is None else float(dt_rtol)
    want = loop_dt(mission, design.loop)
    rate = sampling_rate_key(design.loop)
    if abs(design.dt - want) > rtol * want:
        return (f"{design.path}: stale: controller.discrete.dt is {design.dt!r} s but 1 / "
                f"[sampling] {rate} of {mission.source} is {want!r} s; run {DESIGN_COMMAND}")
    if design.delay_samples != mission.sampling.delay_samples:
        return (f"{design.path}: stale: controller.discrete.delay_samples is "
                f"{design.delay_samples} but [sampling] delay_samples of {mission.source} is "
                f"{mission.sampling.delay_samples}; run {DESIGN_COMMAND}")
    return None


def header_mismatch(design: Design, header: bytes, h_path: str | Path) -> str | None:
    """Why ``header`` is not the header generated from ``design`` (None: byte-identical)."""
    want = header_text(design).encode("utf-8")
    if header == want:
        return None
    la, lb = header.splitlines(), want.splitlines()
    line = next((i for i, (a, b) in enumerate(zip(la, lb)) if a != b), min(len(la), len(lb)))
    return (f"{h_path}: expected the header generated from {design.path}, found different "
            f"bytes from line {line + 1} on; run {DESIGN_COMMAND}")


def read_design_files(designs_dir: str | Path, loops: Iterable[str] = LOOPS
                      ) -> dict[str, DesignFiles]:
    """Verify the manifest and parse each loop's JSON (no staleness or header check yet).

    Raises
    ------
    ArtifactError
        No manifest, a member missing or changed since the set was written, a corrupt JSON.
    """
    designs_dir = Path(designs_dir)
    loops = list(loops)
    raw = read_set(designs_dir, set_members(loops))
    out = {}
    for loop in loops:
        jpath = designs_dir / f"{loop}.json"
        d = design_from_bytes(raw[f"{loop}.json"], jpath)
        if d.loop != loop:
            raise ArtifactError(f"{jpath}: loop: expected {loop!r}, found {d.loop!r}")
        out[loop] = DesignFiles(d, raw[f"{loop}.json"], raw[f"{loop}.h"])
    return out


def _override_stale(design: Design, inputs: Mapping[str, Path]) -> str | None:
    """Why ``design`` is stale for an input file given in place of its recorded one (None:
    each given file has the content the design was made from)."""
    from mgrs_design.artifact.provenance import input_content_sha256

    recorded = design.provenance["input_files"]
    for rel, path in sorted(inputs.items()):
        want = recorded.get(rel)
        path = Path(path)
        if want is not None and (not path.is_file() or input_content_sha256(path) != want):
            return (f"{design.path}: provenance.input_files: expected {path} to have the "
                    f"recorded content of {rel} the design was made from, found other values "
                    f"(stale design for these inputs); run {DESIGN_COMMAND} with them, or "
                    "run with the files the designs were made from")
    return None


def load_design_set(designs_dir: str | Path, mission: Any, root: str | Path,
                    loops: Iterable[str] = LOOPS, *,
                    inputs: Mapping[str, Path] | None = None) -> dict[str, Design]:
    """The verified, current designs of ``loops``; what ``mc`` and ``simulate`` run on.

    Parameters
    ----------
    designs_dir : path-like
        The design set (``designs/``).
    mission : Mission
        The sample times and delay must match its ``[sampling]`` table.
    root : path-like
        Repository root the recorded input files are relative to.
    loops : iterable of str
        Loops required (default every declared loop).
    inputs : mapping, optional
        ``{recorded relative path: file}`` for input files the caller uses in place of the
        project's (``simulate --mission``, ``--thrusters``): each must have the recorded bytes.

    Raises
    ------
    ArtifactError
        One line: manifest missing or not matching, corrupt JSON, stale inputs, a sampling
        change, or a header that is not the one generated from its JSON.
    """
    files = read_design_files(designs_dir, loops)
    out = {}
    for loop, f in files.items():
        d = f.design
        stale = stale_inputs(d, root)
        if stale:
            raise ArtifactError(f"{d.path}: provenance.input_files: expected the recorded "
                                f"sha256 of {stale[0]}, found a changed or missing file (stale "
                                f"design); run {DESIGN_COMMAND}")
        why = _override_stale(d, inputs or {}) or sampling_mismatch(d, mission)
        if why:
            raise ArtifactError(why)
        why = header_mismatch(d, f.header_bytes, Path(designs_dir) / f"{loop}.h")
        if why:
            raise ArtifactError(why)
        out[loop] = d
    return out


def document_files(doc: dict, mission=None, root: Path | None = None) -> tuple[str, str]:
    """The canonical JSON text of a controller document and the C header generated from
    exactly that text, after validating it.

    Parameters
    ----------
    doc : dict
        A ``mgrs-design/controller/v1`` document.
    mission : Mission, optional
        Validate against its sampling when given.
    root : Path, optional
        The project folder: messages then name the file under it.

    Returns
    -------
    (str, str)
        The JSON text and the header text.
    """
    from mgrs_design.artifact.files import canonical_json
    from mgrs_design.artifact.validation import validate_document

    path = DESIGNS_DIR / f"{doc['loop']}.json"
    where = path if root is None else root / path
    text = canonical_json(doc)
    plain = json.loads(text)
    validate_document(plain, str(where), mission=mission)
    return text, header_text(Design.from_document(plain, path))


def design_set_files(docs) -> dict[str, str]:
    """``{file name: text}`` of the design set for ``docs``: each loop's canonical JSON and the
    C header generated from exactly that JSON (validated, :func:`document_files`)."""
    files = {}
    for doc in docs:
        files[f"{doc['loop']}.json"], files[f"{doc['loop']}.h"] = document_files(doc)
    return files
