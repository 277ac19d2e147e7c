"""The tuning page's state: one project in memory, a warm-started redesign per edit, saves.

:class:`TuningSession` loads the project (:func:`mgrs_design.tuning.session.load_project`), designs
every loop once from its weight files (the baseline: the comparison column when the project
has no committed design yet, and the first warm start), and then answers the page:

* :meth:`~TuningSession.design`: the page's edits applied to the weight files as read
  (:func:`~.params.apply_edits`, the loader's checks), redesigned in memory with the gamma
  bisection bracketed around the loop's last design
  (:meth:`~mgrs_design.tuning.session.TuningProject.design` ``warm_start``), and its document made
  (:meth:`~mgrs_design.tuning.session.TunedDesign.document`: discretization, margins, in-band index);
* :meth:`~TuningSession.save`: under the design set's lock
  (:func:`mgrs_design.artifact.setlock.set_lock`, exclusive: another ``mgrs-design design``,
  another server or another tab waits), the weight file's version (the sha256 of its bytes)
  must be the one the page was shown, else nothing is written and the answer says the file
  changed (the second of two saves sees the first). Then ``check``'s gate
  (:func:`mgrs_design.certification.gate.design_failures`, the function ``mgrs-design design`` runs
  before it writes) on the new document: a failing set is not written. Else the weight file
  and the design set are written by :meth:`~mgrs_design.tuning.session.TunedDesign.write` (the
  design command's atomic all-or-nothing writer), and ``check`` runs on the set
  (:func:`mgrs_design.certification.gate.check_design` for every declared loop); its verdict is returned.

Redesigns are serialized by one lock (the machine's cores are better used by one synthesis at
a time than by two interleaved); saves by another, held with the set lock.
"""

from __future__ import annotations

import hashlib
import json
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mgrs_design.errors import InputError

from mgrs_design.serve.params import apply_edits, parameters, weight_of_error
from mgrs_design.serve.payload import COMPARED_METRICS, design_payload, json_safe, metric_rows

__all__ = ["TuningSession", "SaveConflict", "EditError", "file_version"]


class SaveConflict(InputError):
    """The weight file changed on disk since the page read it (another tab or editor saved)."""


@dataclass
class EditError(Exception):
    """An edit the loader refuses: its one-line message and the field it names."""

    message: str
    weight: str | None
    parameter: str | None

    def as_dict(self) -> dict:
        return {"error": self.message, "weight": self.weight, "parameter": self.parameter}


def file_version(path: Path) -> str:
    """The version of a weight file: the sha256 of its bytes (16 hex digits)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


@dataclass
class _LoopState:
    baseline: Any                    # TunedDesign from the weight files as read
    baseline_doc: dict
    last: Any                        # the last design made (warm start of the next)
    last_key: str = ""
    last_doc: dict = field(default_factory=dict)
    grid_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    payload: dict = field(default_factory=dict)      # the baseline's, made once


class TuningSession:
    """One project folder served to the page.

    Parameters
    ----------
    root : path-like
        The project folder (:func:`mgrs_design.inputs.project.find_root`'s rule).
    loops : sequence of str, optional
        The loops to serve (default all three).
    """

    def __init__(self, root, loops=None):
        from mgrs_design.inputs.project import LOOP_FILES
        from mgrs_design.tuning.session import load_project

        self.project = load_project(root)
        self.root = self.project.root
        self.loops = tuple(loops or LOOP_FILES)
        self._design_lock = threading.Lock()
        self._save_lock = threading.Lock()
        self._versions = {loop: file_version(self.project.project.weight_file(loop))
                          for loop in self.loops}
        self._state: dict[str, _LoopState] = {}
        for loop in self.loops:
            self._state[loop] = self._baseline(loop)

    # -- state ----------------------------------------------------------------------------
    def _baseline(self, loop: str) -> _LoopState:
        from mgrs_design.plots.tuning import design_grid_hz

        prev = self._state.get(loop) if hasattr(self, "_state") else None
        d = self.project.design(loop, warm_start=prev.last if prev else None)
        doc = d.document()
        grid = np.asarray(design_grid_hz(d, points_per_decade=40), dtype=float)
        return _LoopState(d, doc, d, self._key({}), doc, grid,
                          design_payload(d, doc, grid, self._quick_failures(doc)))

    @staticmethod
    def _key(edits) -> str:
        return json.dumps(edits, sort_keys=True, default=str)

    def version(self, loop: str) -> str:
        return self._versions[loop]

    def committed(self, loop: str) -> dict | None:
        """The committed design's compared figures (``designs/<loop>.json``), if readable."""
        from mgrs_design.synthesis.design import DESIGNS_DIR

        path = self.root / DESIGNS_DIR / f"{loop}.json"
        try:
            return metric_rows(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError, AttributeError):
            return None

    def loop_info(self, loop: str) -> dict:
        """A loop's weights (editable parameters), version and current figures."""
        from mgrs_design.tuning.session import WEIGHT_NAMES

        st = self._state[loop]
        weights = {}
        for name in WEIGHT_NAMES[loop]:
            table = self.project.weight(loop, name).table
            weights[name] = {"description": table.get("description", ""),
                             "parameters": [p.as_dict() for p in parameters(table)]}
        committed = self.committed(loop)
        return json_safe({
            "loop": loop, "file": str(self.project.project.weight_file(loop)),
            "version": self.version(loop), "weights": weights,
            "compare": {"rows": [{"key": k, "label": lbl, "unit": u}
                                 for k, lbl, u in COMPARED_METRICS],
                        "reference": committed or metric_rows(st.baseline_doc),
                        "reference_label": ("committed design" if committed
                                            else "weight files (no committed design)")},
            "design": st.payload,
        })

    def loops_info(self) -> dict:
        """Every loop's :meth:`loop_info`; a weight file changed on disk by another program
        since it was read is read again first (the page then shows it and its version)."""
        with self._save_lock:
            if any(file_version(self.project.project.weight_file(lp)) != self._versions[lp]
                   for lp in self.loops):
                self._reload()
        return {"root": str(self.root), "loops": [self.loop_info(lp) for lp in self.loops]}

    # -- redesign -------------------------------------------------------------------------
    def check_loop(self, loop: str) -> str:
        from mgrs_design.inputs.project import loop_name

        try:
            loop = loop_name(loop, choices=self.loops)
        except InputError as exc:
            raise InputError("request", "loop", exc.expected, loop) from None
        return loop

    def _edited(self, loop: str, edits):
        try:
            return apply_edits(self.project, loop, edits)
        except InputError as exc:
            weight, param = weight_of_error(exc, loop)
            raise EditError(str(exc), weight, param) from None

    @staticmethod
    def _quick_failures(doc: dict) -> list[str]:
        """The gate lines a redesign can show at once: gamma < 1 and the stability of the
        discrete loop (the whole gate runs on save)."""
        out = []
        if not doc["gamma"] < 1.0:
            out.append(f"{doc['loop']}: ||N||inf = {doc['gamma']:.4g} is not below 1")
        if doc["metrics"].get("discrete_stable") is False:
            out.append(f"{doc['loop']}: the discrete loop is unstable")
        return out

    def _designed(self, loop: str, edits):
        """The loop's design for ``edits``, warm-started from its last one (or that last one
        when the edits are the same); call with the design lock held."""
        proj = self._edited(loop, edits)
        key = self._key(edits)
        st = self._state[loop]
        if key != st.last_key:
            d = proj.design(loop, warm_start=st.last)
            st.last, st.last_key, st.last_doc = d, key, {}
        return st

    def design_and_document(self, loop: str, edits):
        """``(TunedDesign, document)`` of ``loop`` with ``edits`` (the cached last design
        and document when the edits are the same)."""
        loop = self.check_loop(loop)
        self._edited(loop, edits)                  # a bad edit: EditError before the lock
        with self._design_lock:
            st = self._designed(loop, edits)
            if not st.last_doc:
                st.last_doc = st.last.document()
            return st.last, st.last_doc

    def documents_with(self, loop: str, edits) -> dict:
        """Every loop's document: ``loop``'s with ``edits``, the others' from the weight
        files (what a simulation of the edited design flies)."""
        _, doc = self.design_and_document(loop, edits)
        return {lp: (doc if lp == loop else self._state[lp].baseline_doc) for lp in self.loops}

    def design(self, loop: str, edits, detail: str = "full") -> dict:
        """Redesign ``loop`` with ``edits`` (``{weight: {parameter: value}}``) in memory.

        ``detail`` ``"full"``: the design and its document (margins continuous and discrete,
        the discrete loop, the in-band index); ``"plots"``: the continuous design alone (what
        the plots need; a later ``"full"`` request with the same edits reuses it).

        Raises
        ------
        EditError
            An edit the weight loader refuses (its message, the weight and parameter named).
        """
        if detail == "plots":
            loop = self.check_loop(loop)
            self._edited(loop, edits)
            with self._design_lock:
                st = self._designed(loop, edits)
                d, doc = st.last, (st.last_doc or None)
            out = design_payload(d, doc, st.grid_hz,
                                 self._quick_failures(doc) if doc else [])
        else:
            d, doc = self.design_and_document(loop, edits)
            out = design_payload(d, doc, self._state[d.loop].grid_hz,
                                 self._quick_failures(doc))
        out["version"] = self.version(loop)
        return out

    # -- save -----------------------------------------------------------------------------
    def save(self, loop: str, edits, version: str | None) -> dict:
        """Write the weight file and the design set when the new set passes ``check``'s gate.

        Returns
        -------
        dict
            ``saved`` (bool), ``gate_failures``, ``check`` (``passed`` and per-loop
            ``verdict``/``failures``), ``version`` (the weight file's, after the save).

        Raises
        ------
        SaveConflict
            The weight file is not the version the page was shown.
        EditError
            An edit the loader refuses.
        """
        from mgrs_design.artifact.setlock import set_lock
        from mgrs_design.synthesis.design import DESIGNS_DIR

        loop = self.check_loop(loop)
        self._edited(loop, edits)                  # a bad edit is refused before any lock
        path = self.project.project.weight_file(loop)
        with self._save_lock, set_lock(self.root / DESIGNS_DIR):
            now = file_version(path)
            if version != now:
                raise SaveConflict(str(path), "version", f"the version this page was shown "
                                   f"({version})", f"<{now}: the file was saved since, by "
                                   "another tab or program; reload to see it>")
            if now != self._versions[loop]:          # changed on disk by another program
                self._reload()
            proj = self._edited(loop, edits)
            with self._design_lock:
                d = proj.design(loop, warm_start=self._state[loop].last)
            doc = d.document()
            fails = gate_failures(doc, d.result.inputs.mission)
            if fails:
                return json_safe({"saved": False, "gate_failures": fails, "check": None,
                                  "version": now})
            d.write()
            self._reload()
            verdict = check_verdict(self.root, self.project.mission)
        return json_safe({"saved": True, "gate_failures": [], "check": verdict,
                          "version": self.version(loop)})

    def _reload(self) -> None:
        """Read the project's files again after a save (the saved weights become the base)."""
        from mgrs_design.tuning.session import load_project

        self.project = load_project(self.root)
        old, self._versions = self._versions, {
            lp: file_version(self.project.project.weight_file(lp)) for lp in self.loops}
        with self._design_lock:
            for lp in self.loops:
                if self._versions[lp] != old.get(lp):
                    self._state[lp] = self._baseline(lp)


def gate_failures(doc: dict, mission) -> list[str]:
    """``check``'s gate on one document about to be written (the design command's pre-write
    gate: :func:`mgrs_design.certification.gate.design_failures` on the files it would write)."""
    from mgrs_design.artifact.io import Design
    from mgrs_design.certification.gate import design_failures
    from mgrs_design.synthesis.design import DESIGNS_DIR, design_set_files

    files = design_set_files([doc])
    jpath = Path(DESIGNS_DIR) / f"{doc['loop']}.json"
    design = Design.from_document(json.loads(files[jpath.name]), jpath)
    fails, _ = design_failures(design, root=None, mission=mission,
                               header=files[jpath.with_suffix(".h").name].encode("utf-8"),
                               h_path=jpath.with_suffix(".h"),
                               margins=doc["metrics"].get("margins"))
    return list(fails)


def check_verdict(root: Path, mission) -> dict:
    """``mgrs-design check`` on the project's design set (:func:`~mgrs_design.certification.
    gate.check_design_set`, the mu certificate gates included: a saved design leaves its
    certificate stale until ``mgrs-design certify LOOP``, and the page says so as check does):
    ``loops`` (each with ``verdict``, ``failures``, ``summary`` or ``certificate`` as the
    command reports them; an unreadable file's error is its failure), ``failures`` and
    ``passed``."""
    from mgrs_design.artifact import LOOPS
    from mgrs_design.artifact.setread import reading
    from mgrs_design.certification.gate import check_design_set
    from mgrs_design.synthesis.design import DESIGNS_DIR

    with reading(Path(root) / DESIGNS_DIR):
        res = check_design_set(Path(root), mission, LOOPS)
    loops = {loop: ({**e, "failures": [e["error"]]} if "error" in e else e)
             for loop, e in res.report["loops"].items()}
    return {"loops": loops, "failures": list(res.report["failures"]),
            "passed": res.status == 0}
