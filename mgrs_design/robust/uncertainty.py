"""The uncertainty model of the robustness analysis: the ``[uncertainty]`` table of the mission file.

Two sub-tables, ``[uncertainty.drag_free]`` and ``[uncertainty.attitude]``, give a range for every
physical quantity that is not known exactly (each with its source or its reason in the file).
:func:`load_uncertainty` validates them with the project's rules (file, key, expected, found;
:class:`~mgrs_design.errors.InputError`, exit status 2) and :func:`parameter_space` turns them into
the box of one loop: the names, bounds and nominal design values of its uncertain parameters,
in physical units. :func:`model_space` names the box of a *model* of what varies (:data:`MODELS`):
``"mission"``, that table; ``"paper"``, the Sec. 6.2 box of the paper (omega, omega_dot and K of
the drag-free loop, from the mission file's ``[monte_carlo]`` table, every other parameter at its
design value). Everything here is data; the plants live in :mod:`.perturbed`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mgrs_design.inputs.config import Table, load_toml
from mgrs_design.errors import InputError

__all__ = [
    "DragFreeUncertainty", "AttitudeUncertainty", "Uncertainty", "ParameterSpace",
    "load_uncertainty", "parameter_space", "paper_space", "model_space", "MODELS",
    "hill_gradient", "truth_equivalent_stiffness",
]

AXES = ("x", "y", "z")


@dataclass(frozen=True)
class DragFreeUncertainty:
    """Ranges of the drag-free loop (physical units; see ``weights/mission.toml``)."""

    omega_deviation_rad_s: float
    omega_dot_rad_s2: float
    stiffness_s2: tuple[tuple[float, float], ...]
    thruster_scale: tuple[float, float]
    thruster_misalignment_rad: float
    thruster_time_constant_s: tuple[float, float]
    actuation_delay_s: tuple[float, float]
    sensing_delay_s: tuple[float, float]
    doss_noise_scale: tuple[float, float]
    thruster_noise_scale: tuple[float, float]


@dataclass(frozen=True)
class AttitudeUncertainty:
    """Ranges of the pitch and roll/yaw loops (physical units)."""

    inertia_scale: tuple[float, float]
    inertia_product_kg_m2: float
    torque_arm_scale: tuple[float, float]
    thruster_scale: tuple[float, float]
    thruster_time_constant_s: tuple[float, float]
    actuation_delay_s: tuple[float, float]
    sensing_delay_s: tuple[float, float]
    thruster_noise_scale: tuple[float, float]


@dataclass(frozen=True)
class Uncertainty:
    source: str
    drag_free: DragFreeUncertainty
    attitude: AttitudeUncertainty


_WHY_SCALE = "a dimensionless factor on the nominal value"
_WHY_TIME = "a time in s, at most 10 s"
_WHY = {"thruster_scale": _WHY_SCALE, "doss_noise_scale": _WHY_SCALE,
        "thruster_noise_scale": _WHY_SCALE, "inertia_scale": _WHY_SCALE,
        "torque_arm_scale": _WHY_SCALE, "thruster_time_constant_s": _WHY_TIME,
        "actuation_delay_s": _WHY_TIME, "sensing_delay_s": _WHY_TIME}


def _range(t: Table, key: str, *, positive: bool = False, max: float | None = None
           ) -> tuple[float, float]:
    lo, hi = t.vector(key, 2, positive=positive, max=max, why=_WHY.get(key))
    if not lo <= hi:
        raise t.fail(key, "[low, high] with low <= high", [lo, hi])
    return float(lo), float(hi)


def load_uncertainty(path: str | Path) -> Uncertainty:
    """Read and validate the ``[uncertainty]`` table of a mission file.

    Parameters
    ----------
    path : str or Path
        The mission file (``weights/mission.toml``).

    Returns
    -------
    Uncertainty

    Raises
    ------
    InputError
        A missing or unknown key, a wrong type, a reversed or out-of-range interval.
    """
    src = str(path)
    top = Table(src, "", load_toml(path))
    u = top.table("uncertainty")

    t = u.table("drag_free")
    df = DragFreeUncertainty(
        omega_deviation_rad_s=t.number("omega_deviation_rad_s", nonnegative=True, max=1.0,
                                       why="a body-rate deviation in rad/s"),
        omega_dot_rad_s2=t.number("omega_dot_rad_s2", nonnegative=True, max=1.0,
                                  why="an angular acceleration in rad/s^2"),
        stiffness_s2=tuple(_range(t, f"stiffness_{a}_s2") for a in AXES),
        thruster_scale=_range(t, "thruster_scale", positive=True, max=10.0),
        thruster_misalignment_rad=t.number("thruster_misalignment_rad", nonnegative=True,
                                           max=0.5, why="a small rotation in rad, < 30 deg"),
        thruster_time_constant_s=_range(t, "thruster_time_constant_s", positive=True, max=10.0),
        actuation_delay_s=_range(t, "actuation_delay_s", positive=True, max=10.0),
        sensing_delay_s=_range(t, "sensing_delay_s", positive=True, max=10.0),
        doss_noise_scale=_range(t, "doss_noise_scale", positive=True, max=1e3),
        thruster_noise_scale=_range(t, "thruster_noise_scale", positive=True, max=1e3),
    )
    for a, (lo, hi) in zip(AXES, df.stiffness_s2):
        if max(abs(lo), abs(hi)) > 1e-3:
            raise t.fail(f"stiffness_{a}_s2", "|K| <= 1e-3 s^-2", [lo, hi])
    t.done()

    t = u.table("attitude")
    att = AttitudeUncertainty(
        inertia_scale=_range(t, "inertia_scale", positive=True, max=100.0),
        inertia_product_kg_m2=t.number("inertia_product_kg_m2", nonnegative=True, max=1e4,
                                       why="a product of inertia in kg m^2, at most the "
                                       "largest principal moment [inertia] accepts"),
        torque_arm_scale=_range(t, "torque_arm_scale", positive=True, max=10.0),
        thruster_scale=_range(t, "thruster_scale", positive=True, max=10.0),
        thruster_time_constant_s=_range(t, "thruster_time_constant_s", positive=True, max=10.0),
        actuation_delay_s=_range(t, "actuation_delay_s", positive=True, max=10.0),
        sensing_delay_s=_range(t, "sensing_delay_s", positive=True, max=10.0),
        thruster_noise_scale=_range(t, "thruster_noise_scale", positive=True, max=1e3),
    )
    t.done()
    u.done()
    return Uncertainty(src, df, att)


def hill_gradient(n: float) -> np.ndarray:
    """Gravity gradient (Hill) terms ``n^2 diag(-1, -1, 2)`` in the LORF (x cross-track, z radial).

    Eq. (20c): ``(mu / a^3)(3 r r^T - I)`` with ``r`` along z and ``mu / a^3 = n^2`` for a circular
    orbit. The paper drops it from eq. (21) (Sec. 6.2); the simulator's truth keeps it.
    """
    return float(n) ** 2 * np.diag([-1.0, -1.0, 2.0])


def truth_equivalent_stiffness(mission) -> np.ndarray:
    """Diagonal of the K that makes eq. (21) equal the truth model's position gradient.

    Eq. (21) has ``m^-1 K``; the truth model has ``m^-1 (K_em + K_gg) + G`` with ``G`` the Hill
    terms at the Keplerian mean motion, so the equivalent K is ``K_em + K_gg + diag(G) / m^-1``.
    """
    k = np.add(mission.stiffness.k_em_s2, mission.stiffness.k_gg_s2)
    return k + np.diag(hill_gradient(mission.orbit.mean_motion_rad_s)) / mission.masses.m_inv


@dataclass(frozen=True)
class ParameterSpace:
    """The uncertain parameters of one loop, in physical units.

    Attributes
    ----------
    loop : str
    names : tuple of str
    lower, upper : ndarray
        The box.
    nominal : ndarray
        The design values (where the design plant is); not necessarily the centre.
    noise_ranges : dict
        ``{noise-scale parameter: (low, high)}``: the mission file's noise ranges. They are not
        part of the box (robust performance is judged at the specified noise levels, where the
        weights are the specifications' bounds, so each noise-scale parameter sits at 1 with a
        zero-width range); the noise margins are compared with them
        (:func:`mgrs_design.robust.noise_margins.ranges_met`).
    """

    loop: str
    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    nominal: np.ndarray
    noise_ranges: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.names)

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.lower + self.upper)

    def as_dict(self, theta) -> dict[str, float]:
        """``{name: value}`` of one parameter vector."""
        return {k: float(v) for k, v in zip(self.names, np.asarray(theta, dtype=float))}


def _channels(loop: str) -> tuple[str, ...]:
    return {"drag_free": AXES, "pitch": ("x",), "roll_yaw": ("y", "z")}[loop]


def parameter_space(loop: str, mission, uncertainty: Uncertainty) -> ParameterSpace:
    """The box of ``loop`` (``"drag_free"``, ``"pitch"`` or ``"roll_yaw"``).

    Drag-free: ``omega_<a>``, ``omega_dot_<a>``, ``stiffness_<a>``, ``thruster_scale_<a>``,
    ``misalignment_<a>`` (small-rotation angles), ``time_constant``, ``actuation_delay``,
    ``sensing_delay``, ``doss_noise_scale``, ``thruster_noise_scale``. Attitude: ``J_xx``,
    ``J_yy``, ``J_zz``, ``J_xy``, ``J_xz``, ``J_yz``, ``torque_arm_scale_<a>``,
    ``thruster_scale_<a>`` (per controlled axis), ``time_constant``, ``actuation_delay``,
    ``sensing_delay``, ``thruster_noise_scale``.

    The noise-scale parameters are held at 1 (zero-width ranges): robust performance is judged
    at the specified noise levels, and the mission file's noise ranges are kept in
    :attr:`ParameterSpace.noise_ranges`, for the noise margins to be compared with.

    The nominal of a sensing delay is its lower end (the design has none; the perturbed plant
    with a zero sensing delay is the design plant, see :mod:`.perturbed`).
    """
    rows: list[tuple[str, float, float, float]] = []
    if loop == "drag_free":
        u = uncertainty.drag_free
        wbar = mission.omega_bar
        for i, a in enumerate(AXES):
            rows.append((f"omega_{a}", wbar[i] - u.omega_deviation_rad_s,
                         wbar[i] + u.omega_deviation_rad_s, wbar[i]))
        for a in AXES:
            rows.append((f"omega_dot_{a}", -u.omega_dot_rad_s2, u.omega_dot_rad_s2, 0.0))
        for a, (lo, hi), k in zip(AXES, u.stiffness_s2, mission.stiffness.k_design_s2):
            rows.append((f"stiffness_{a}", lo, hi, k))
        for a in AXES:
            rows.append((f"thruster_scale_{a}", *u.thruster_scale, 1.0))
        for a in AXES:
            rows.append((f"misalignment_{a}", -u.thruster_misalignment_rad,
                         u.thruster_misalignment_rad, 0.0))
        rows.append(("time_constant", *u.thruster_time_constant_s,
                     mission.thrusters.time_constant_s))
        rows.append(("actuation_delay", *u.actuation_delay_s, mission.delays.drag_free_s))
        rows.append(("sensing_delay", *u.sensing_delay_s, 0.0))
        noise = {"doss_noise_scale": u.doss_noise_scale,
                 "thruster_noise_scale": u.thruster_noise_scale}
    elif loop in ("pitch", "roll_yaw"):
        u = uncertainty.attitude
        J = mission.inertia.principal_kg_m2
        for a, j in zip(AXES, J):
            rows.append((f"J_{a}{a}", u.inertia_scale[0] * j, u.inertia_scale[1] * j, j))
        for name in ("J_xy", "J_xz", "J_yz"):
            rows.append((name, -u.inertia_product_kg_m2, u.inertia_product_kg_m2, 0.0))
        for a in _channels(loop):
            rows.append((f"torque_arm_scale_{a}", *u.torque_arm_scale, 1.0))
        for a in _channels(loop):
            rows.append((f"thruster_scale_{a}", *u.thruster_scale, 1.0))
        rows.append(("time_constant", *u.thruster_time_constant_s,
                     mission.thrusters.time_constant_s))
        rows.append(("actuation_delay", *u.actuation_delay_s, mission.delays.attitude_s))
        rows.append(("sensing_delay", *u.sensing_delay_s, 0.0))
        noise = {"thruster_noise_scale": u.thruster_noise_scale}
    else:
        raise InputError("argument", "loop", "one of drag_free, pitch, roll_yaw", loop)
    rows += [(n, 1.0, 1.0, 1.0) for n in noise]      # at the specified levels, not sampled
    names = tuple(r[0] for r in rows)
    lo, hi, nom = (np.array([r[k] for r in rows], dtype=float) for k in (1, 2, 3))
    return ParameterSpace(loop, names, lo, hi, nom,
                          {n: (float(a), float(b)) for n, (a, b) in noise.items()})


MODELS = {
    "mission": ("the [uncertainty] model of the mission file", ("drag_free", "pitch", "roll_yaw")),
    "paper": ("the Sec. 6.2 box: omega, omega_dot and K from [monte_carlo], every other "
              "parameter at its design value", ("drag_free",)),
}
"""Model name -> (what varies, the loops it covers). The paper's Monte Carlo (Sec. 6.2) is of
the drag-free loop only: it makes no claim for the attitude loops."""


def paper_space(mission) -> ParameterSpace:
    """The Sec. 6.2 box of the drag-free loop as a :class:`ParameterSpace`.

    ``||omega - omega_bar||inf <= [monte_carlo] omega_deviation_rad_s``, ``||omega_dot||inf <=
    omega_dot_rad_s2`` and each diagonal entry of K in ``stiffness_s2`` (Sec. 6.2); the other
    parameters of :func:`parameter_space` are fixed (zero-width ranges) at the design values:
    thruster scales 1, no misalignment, the design time constant and actuation delay, no
    sensing delay, noise scales 1. At the centre of omega and omega_dot with the design K the
    perturbed plant is the design plant.
    """
    mc = mission.monte_carlo
    wbar = mission.omega_bar
    rows: list[tuple[str, float, float, float]] = []
    for i, a in enumerate(AXES):
        rows.append((f"omega_{a}", wbar[i] - mc.omega_deviation_rad_s,
                     wbar[i] + mc.omega_deviation_rad_s, wbar[i]))
    for a in AXES:
        rows.append((f"omega_dot_{a}", -mc.omega_dot_rad_s2, mc.omega_dot_rad_s2, 0.0))
    for a, k in zip(AXES, mission.stiffness.k_design_s2):
        rows.append((f"stiffness_{a}", *mc.stiffness_s2, k))
    fixed = [*((f"thruster_scale_{a}", 1.0) for a in AXES),
             *((f"misalignment_{a}", 0.0) for a in AXES),
             ("time_constant", mission.thrusters.time_constant_s),
             ("actuation_delay", mission.delays.drag_free_s), ("sensing_delay", 0.0),
             ("doss_noise_scale", 1.0), ("thruster_noise_scale", 1.0)]
    rows += [(n, v, v, v) for n, v in fixed]
    names = tuple(r[0] for r in rows)
    lo, hi, nom = (np.array([r[k] for r in rows], dtype=float) for k in (1, 2, 3))
    return ParameterSpace("drag_free", names, lo, hi, nom)


def model_space(loop: str, mission, uncertainty: Uncertainty | None, model: str = "mission"
                ) -> ParameterSpace:
    """The box of ``loop`` under ``model`` (a key of :data:`MODELS`).

    Raises
    ------
    InputError
        An unknown model, or a loop the model does not cover (``"paper"``: drag-free only).
    """
    if model not in MODELS:
        raise InputError("argument", "--model", f"one of {', '.join(MODELS)}", model)
    if loop not in MODELS[model][1]:
        raise InputError("argument", "--loop", f"{' or '.join(MODELS[model][1])} with --model "
                         f"{model} (the Sec. 6.2 Monte Carlo is of the drag-free loop only)",
                         loop)
    if model == "paper":
        return paper_space(mission)
    return parameter_space(loop, mission, uncertainty)
