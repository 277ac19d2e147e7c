"""Physical levels a weight may name, resolved from the mission file and the thruster geometry.

:func:`named_levels` defines every name of :data:`LEVEL_NAMES` (and, with a Welch segment
length, the environmental lines of :data:`LINE_LEVEL_NAMES`, as :func:`line_asd` shows them).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["LEVEL_NAMES", "LINE_LEVEL_NAMES", "line_asd", "named_levels"]


LEVEL_NAMES = (
    "thrust_noise_x", "thrust_noise_y", "thrust_noise_z",
    "torque_noise_x", "torque_noise_y", "torque_noise_z",
    "doss_noise", "eq18", "eq26", "eq27_angle", "eq27_rate", "acceleration_bound",
    "magnetic_torque", "thrust_noise_axis",
)
"""Names accepted by ``level`` (see :func:`named_levels` for their definitions)."""

LINE_LEVEL_NAMES = (
    "srp_line", "drag_mean_line", "drag_variation_line", "radial_line",
    "magnetic_torque_line", "force_envelope_line", "torque_envelope_line",
)
"""Environmental line levels, available when the weight file gives ``welch_segment_s``."""


def line_asd(amplitude: float, segment_s: float, *, constant: bool) -> float:
    """The ASD level with which a deterministic line appears in a Welch estimate.

    A one-sided Welch estimate with segments of ``T = segment_s`` seconds has bins of width
    ``df = 1 / T``. A sinusoid of amplitude ``A`` puts its power ``A^2 / 2`` in one bin: ASD
    ``A / sqrt(2 df) = A sqrt(T / 2)``; a constant ``A`` puts ``A^2`` in the DC bin: ASD
    ``A sqrt(T)``. This is how the periodic environment of Fig. 3 enters "a unified spectral
    density framework" (Sec. 6.2) and how the simulator's Welch estimate (Sec. 7: 4-hour
    segments) sees it.
    """
    return float(amplitude * math.sqrt(segment_s if constant else 0.5 * segment_s))


def named_levels(mission, row_norms: Sequence[float], *,
                 welch_segment_s: float | None = None) -> dict[str, float]:
    """Physical levels a weight may name, resolved from the mission file and the row norms.

    Parameters
    ----------
    mission : Mission
        The loaded mission file.
    row_norms : array_like, shape (6,)
        l1 norms of the rows of the thruster configuration matrix: forces (N per N of thrust)
        then torques (N m per N).

    Returns
    -------
    dict
        ``thrust_noise_<axis>``: single-thruster noise x force-row l1 norm / m_s (m/s^2/rtHz),
        Sec. 6.2 (not yet doubled); ``torque_noise_<axis>``: single-thruster noise x torque-row
        l1 norm (N m/rtHz), Sec. 6.3; ``doss_noise`` (m/rtHz), Sec. 6.2; ``eq18`` the r_c bound
        (m/rtHz); ``eq26`` the attitude noise level of eq. (26) (rad/rtHz); ``eq27_angle``,
        ``eq27_rate`` (rad/rtHz, rad/s/rtHz); ``acceleration_bound`` the relaxed
        0.4 urad/s^2/rtHz of Sec. 6.3; ``magnetic_torque`` the magnetic torque amplitude (N m);
        ``thrust_noise_axis`` the paper's doubled per-axis bound 0.5e-8 m/s^2/rtHz (Sec. 6.3).
        With ``welch_segment_s`` also the environmental lines of :data:`LINE_LEVEL_NAMES`
        (:func:`line_asd`; forces over m_s in m/s^2/rtHz, torques in N m/rtHz), from the mission
        ``[environment]`` and ``[envelope]`` tables (Sec. 5.4): ``srp_line`` the cross-track
        SRP as a constant; ``drag_mean_line`` the mean in-track drag as a constant;
        ``drag_variation_line`` its half range as a sinusoid; ``radial_line`` the radial bound
        as a constant (it also bounds a sinusoid of that amplitude); ``magnetic_torque_line``
        the magnetic torque as a sinusoid; ``force_envelope_line`` and
        ``torque_envelope_line`` the largest force and torque of the envelope as constants.
    welch_segment_s : float, optional
        Welch segment length [s] for the line levels (Sec. 7: 4 hours).
    """
    rn = np.asarray(row_norms, dtype=float)
    if rn.shape != (6,) or not np.all(np.isfinite(rn)) or np.any(rn <= 0):
        raise ValueError(f"row_norms: expected 6 positive finite numbers, found {row_norms!r}")
    noise = mission.thrusters.noise_n_rthz
    ms = mission.masses.satellite_kg
    req = mission.requirements
    levels = {f"thrust_noise_{a}": noise * rn[i] / ms for i, a in enumerate("xyz")}
    levels.update({f"torque_noise_{a}": noise * rn[3 + i] for i, a in enumerate("xyz")})
    levels.update(
        doss_noise=mission.sensors.doss_noise_m_rthz,
        eq18=req.control_error_m_rthz,
        eq26=mission.attitude_noise_level(),
        eq27_angle=req.angle_rad_rthz,
        eq27_rate=req.rate_rad_s_rthz,
        acceleration_bound=req.acceleration_rad_s2_rthz,
        magnetic_torque=mission.environment.magnetic_torque_max_nm,
        thrust_noise_axis=req.thrust_noise_axis_m_s2_rthz,
    )
    if welch_segment_s is not None:
        T = float(welch_segment_s)
        if not (T > 0 and math.isfinite(T)):
            raise ValueError(f"welch_segment_s: expected a positive duration, found {T!r}")
        env, env_box = mission.environment, mission.envelope
        drag = np.asarray(env.drag_in_track_n, dtype=float)
        fmax = float(np.max(np.abs(np.concatenate([env_box.force_min_n, env_box.force_max_n]))))
        mmax = float(np.max(np.abs(np.concatenate([env_box.torque_min_nm,
                                                   env_box.torque_max_nm]))))
        levels.update(
            srp_line=line_asd(abs(env.srp_cross_track_n) / ms, T, constant=True),
            drag_mean_line=line_asd(float(np.mean(drag)) / ms, T, constant=True),
            drag_variation_line=line_asd(0.5 * float(drag[1] - drag[0]) / ms, T,
                                         constant=False),
            radial_line=line_asd(env.radial_max_n / ms, T, constant=True),
            magnetic_torque_line=line_asd(env.magnetic_torque_max_nm, T, constant=False),
            force_envelope_line=line_asd(fmax / ms, T, constant=True),
            torque_envelope_line=line_asd(mmax, T, constant=True),
        )
    return {k: float(v) for k, v in levels.items()}
