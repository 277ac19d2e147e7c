"""Project folders: where a mission's inputs and outputs live, found the same way by every command.

A project folder holds the human-edited inputs in ``weights/`` (``mission.toml``,
``thrusters.toml`` and one weight file per loop), the generated controllers in ``designs/``,
and the outputs of the analysis commands (``mc``, ``simulate``, ``figures``) in ``build/``, so
that no analysis run writes over committed documentation. ``mgrs-design init DIR`` writes a new
one from the package's template.

:func:`find_root` is the one rule: the folder given with ``--root``, else the nearest folder,
from the current directory upwards, that holds ``weights/mission.toml``, else a one-line
:class:`~mgrs_design.errors.InputError` saying how to create one. :class:`Project` names the
standard paths inside it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .errors import InputError

__all__ = ["Project", "find_root", "MARKER", "WEIGHTS_DIR", "DESIGNS_DIR", "BUILD_DIR",
           "LOOP_FILES", "DESIGN_COMMAND", "INIT_COMMAND"]

WEIGHTS_DIR = Path("weights")
DESIGNS_DIR = Path("designs")
BUILD_DIR = Path("build")
MARKER = WEIGHTS_DIR / "mission.toml"
"""The file whose presence makes a folder a project folder."""

LOOP_FILES = {"drag_free": "drag_free.toml", "pitch": "pitch.toml", "roll_yaw": "roll_yaw.toml"}
"""Weight file of each loop, under ``weights/``."""

DESIGN_COMMAND = "mgrs-design design all"
"""What messages tell a user to run when designs are missing or stale."""

INIT_COMMAND = "mgrs-design init DIR"
"""What messages tell a user to run when there is no project folder."""


def find_root(root: str | Path | None = None, start: str | Path | None = None) -> Path:
    """The project folder: ``root`` if given, else the nearest parent of ``start`` with a mission.

    Parameters
    ----------
    root : path-like, optional
        The folder the user named (``--root DIR``); it must hold ``weights/mission.toml``.
    start : path-like, optional
        Where the upward search begins (default: the current directory).

    Returns
    -------
    Path
        The project folder, absolute.

    Raises
    ------
    InputError
        ``root`` is not a project folder, or no folder from ``start`` up holds
        ``weights/mission.toml``; the message says how to create one.
    """
    if root is not None:
        path = Path(root).expanduser().resolve()
        if not (path / MARKER).is_file():
            found = "<no such directory>" if not path.is_dir() else f"<no {MARKER}>"
            raise InputError(str(path), "--root", f"a project folder holding {MARKER} "
                             f"(create one with {INIT_COMMAND})", found)
        return path
    here = Path.cwd() if start is None else Path(start)
    here = here.expanduser().resolve()
    for folder in (here, *here.parents):
        if (folder / MARKER).is_file():
            return folder
    raise InputError(str(here), "<project>", f"a folder holding {MARKER} here or in a parent "
                     f"(create one with {INIT_COMMAND}, or pass --root DIR)",
                     f"<no {MARKER}>")


@dataclass(frozen=True)
class Project:
    """The standard paths of one project folder.

    Attributes
    ----------
    root : Path
        The project folder (see :func:`find_root`).
    """

    root: Path

    @classmethod
    def find(cls, root: str | Path | None = None, start: str | Path | None = None) -> "Project":
        """:func:`find_root` as a :class:`Project`."""
        return cls(find_root(root, start))

    @property
    def weights_dir(self) -> Path:
        return self.root / WEIGHTS_DIR

    @property
    def mission_file(self) -> Path:
        return self.root / MARKER

    @property
    def thrusters_file(self) -> Path:
        return self.weights_dir / "thrusters.toml"

    def weight_file(self, loop: str) -> Path:
        """``weights/<loop>.toml`` of ``loop`` (``drag_free``, ``pitch`` or ``roll_yaw``)."""
        try:
            return self.weights_dir / LOOP_FILES[loop]
        except KeyError:
            raise InputError("argument", "loop", f"one of {sorted(LOOP_FILES)}", loop) from None

    @property
    def designs_dir(self) -> Path:
        return self.root / DESIGNS_DIR

    def design_file(self, loop: str) -> Path:
        """``designs/<loop>.json``."""
        self.weight_file(loop)                # validates the loop name
        return self.designs_dir / f"{loop}.json"

    @property
    def build_dir(self) -> Path:
        """Outputs of the analysis commands (``build/``), never committed documentation."""
        return self.root / BUILD_DIR

    def output_dir(self, command: str) -> Path:
        """Default output folder of an analysis command: ``build/<command>``."""
        return self.build_dir / command
