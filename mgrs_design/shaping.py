"""The weight language: H-infinity shaping weights from TOML tables, checked on load.

A weight is a SISO transfer function built as a product of documented factors (docs/weights.md):

``gain`` and ``level``
    A positive constant. ``level`` names a physical figure resolved from the mission file and
    the thruster row norms (see :func:`named_levels`), ``gain`` multiplies it (default 1), and
    ``invert = true`` uses ``1 / (gain * level)`` (a performance weight is the inverse of an
    allowed spectrum). Without ``at_hz`` the constant is the DC gain of ``w(s) / s**derivatives``;
    with ``at_hz`` it is ``|w(j 2 pi at_hz)|`` (the constant is solved for).
``zeros_hz``, ``poles_hz``
    Corner frequencies in Hz, each a factor ``(1 + s / (2 pi f))`` in the numerator or the
    denominator. Every corner must be > 0, so zeros and poles are real and in the left half-plane.
``derivatives``
    ``k`` zeros at the origin, a factor ``s**k`` (the acceleration weight s^2 of Sec. 6.3).
``[makeweight]``
    MATLAB-style first-to-third-order factor with ``dc`` gain, ``hf`` gain, and the magnitude
    ``crossover_gain`` reached at ``crossover_hz`` (``order``, default 1). ``crossover_gain``
    must lie strictly between ``dc`` and ``hf``.
``[[resonance]]``
    A second-order bump ``(s^2 + 2 peak zeta wn s + wn^2) / (s^2 + 2 zeta wn s + wn^2)`` at
    ``frequency_hz`` with ``damping`` zeta and ``peak`` (the magnitude ratio at wn; < 1 a notch).
``[[covers]]``
    A level the weight must bound, checked on the assembled weight: ``|w| >= gain x level`` (or,
    with ``invert = true``, the allowed ASD ``1/|w| >= gain x level``) at ``at_hz`` or at the
    ``harmonic``-th multiple of the orbital frequency n-bar / 2 pi. This is how a weight file
    states, and the loader verifies, which spectrum or line a weight bounds.

A weight file may give ``welch_segment_s`` (top level): the environmental lines of Sec. 5.4
(SRP, drag, radial forces, magnetic torque, the force and torque envelope) then become levels,
as the ASD with which a Welch estimate with segments of that length shows them
(:func:`line_asd`).

The loader refuses, as :class:`~mgrs_design.errors.InputError` naming file, table and key: an
improper weight (more zeros and derivatives than poles), a non-positive or non-finite gain or
corner, unknown keys, an unknown level, a line level without ``welch_segment_s`` (named as that
missing key), and (checked again on the assembled factors) an unstable pole or a zero in the
open right half-plane. Magnitudes are held to physical ranges:

* a ``gain`` that multiplies a ``level`` (and a ``[[covers]]`` gain) is a dimensionless factor
  in [1e-6, 1e6] (:data:`FACTOR_RANGE`): a weight restates a physical spectrum within a few
  decades; six decades away from it means a wrong level or a unit slip;
* every resolved constant (``gain`` alone, ``gain x level``, ``dc`` and ``hf`` of a makeweight)
  lies in [1e-20, 1e20] (:data:`CONSTANT_RANGE`), SI units: this mission's levels span 4e-13
  (test-mass disturbance) to 2.5e12 (its inverse); the range leaves seven decades on either
  side while products of four weights along a path stay well inside double precision, where
  the synthesis would otherwise fail later with overflow warnings and an A1/A2 message naming
  no file.

The numerical core (:func:`weight_matrices`, :func:`weight_response`) works on arrays; the
StateSpace layer is :meth:`Weight.ss`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .config import Table, load_toml
from .errors import InputError

__all__ = [
    "Section", "Weight", "LoopWeights", "load_weights", "loop_weights_from_data", "LOOP_AXES",
    "named_levels",
    "parse_weight", "weight_matrices", "weight_response",
    "LEVEL_NAMES", "LINE_LEVEL_NAMES", "line_asd",
]

TWO_PI = 2.0 * math.pi

FACTOR_RANGE = (1e-6, 1e6)
"""Range of a dimensionless gain factor applied to a named level (see the module docstring)."""

CONSTANT_RANGE = (1e-20, 1e20)
"""Range of a resolved weight constant in SI units (see the module docstring)."""

_WHY_FACTOR = "a dimensionless factor on a physical level"
_WHY_CONSTANT = "an SI weight constant; this mission's levels span 4e-13 to 2.5e12"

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


@dataclass(frozen=True)
class Section:
    """One first- or second-order factor of a weight, with unit low-frequency gain.

    ``kind`` is ``"lead"`` ((1 + s/z) / (1 + s/p)), ``"lag"`` (1 / (1 + s/p)), ``"deriv"``
    (s / (1 + s/p)), ``"makeweight"`` ((h s + d w0) / (s + w0), not unit DC gain),
    or ``"resonance"``; angular frequencies in rad/s.
    """

    kind: str
    params: tuple[float, ...]


def _section_matrices(sec: Section):
    k, p = sec.kind, sec.params
    if k == "lead":
        z, w = p
        return (np.array([[-w]]), np.array([[1.0]]), np.array([[(w / z) * (z - w)]]),
                np.array([[w / z]]))
    if k == "lag":
        (w,) = p
        return np.array([[-w]]), np.array([[1.0]]), np.array([[w]]), np.zeros((1, 1))
    if k == "deriv":
        (w,) = p
        return np.array([[-w]]), np.array([[1.0]]), np.array([[-w * w]]), np.array([[w]])
    if k == "makeweight":
        d, h, w0 = p
        return np.array([[-w0]]), np.array([[1.0]]), np.array([[w0 * (d - h)]]), np.array([[h]])
    if k == "resonance":
        wn, zeta, peak = p
        A = np.array([[0.0, wn], [-wn, -2.0 * zeta * wn]])
        return (A, np.array([[0.0], [1.0]]),
                np.array([[0.0, 2.0 * zeta * (peak - 1.0) * wn]]), np.ones((1, 1)))
    raise ValueError(f"unknown section kind {k!r}")


def _section_response(sec: Section, s: np.ndarray) -> np.ndarray:
    k, p = sec.kind, sec.params
    if k == "lead":
        z, w = p
        return (1.0 + s / z) / (1.0 + s / w)
    if k == "lag":
        return 1.0 / (1.0 + s / p[0])
    if k == "deriv":
        return s / (1.0 + s / p[0])
    if k == "makeweight":
        d, h, w0 = p
        return (h * s + d * w0) / (s + w0)
    wn, zeta, peak = p
    return (s**2 + 2.0 * peak * zeta * wn * s + wn**2) / (s**2 + 2.0 * zeta * wn * s + wn**2)


def weight_response(gain: float, sections: Sequence[Section], f_hz) -> np.ndarray:
    """Complex frequency response of ``gain * prod(sections)`` at ``f_hz`` (Hz)."""
    s = 1j * TWO_PI * np.asarray(f_hz, dtype=float)
    out = np.full(s.shape, complex(gain))
    for sec in sections:
        out = out * _section_response(sec, s)
    return out


def weight_matrices(gain: float, sections: Sequence[Section]):
    """State-space arrays (A, B, C, D) of ``gain * prod(sections)`` as a cascade.

    Each section keeps its own well-scaled first- or second-order realization (no polynomial
    expansion, whose coefficients span many decades for corners in the micro-hertz range).
    """
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.array([[float(gain)]])
    for sec in sections:  # series: x = [x_prev; x_sec], u_sec = y_prev
        a, b, c, d = _section_matrices(sec)
        n0, n1 = A.shape[0], a.shape[0]
        A = np.block([[A, np.zeros((n0, n1))], [b @ C, a]])
        B = np.vstack([B, b @ D])
        C = np.hstack([d @ C, c])
        D = d @ D
    return A, B, C, D


@dataclass(frozen=True)
class Weight:
    """A checked SISO weight ``gain * prod(sections)``.

    Attributes
    ----------
    name : str
        ``"<file>: [<table>]"``, used in messages.
    gain : float
        The resolved positive constant.
    sections : tuple of Section
    description : str
        The TOML ``description`` (what spectrum or requirement the weight bounds).
    """

    name: str
    gain: float
    sections: tuple[Section, ...]
    description: str = ""
    zeros: tuple[complex, ...] = field(default=(), repr=False)
    poles: tuple[complex, ...] = field(default=(), repr=False)

    @property
    def order(self) -> int:
        return sum(2 if s.kind == "resonance" else 1 for s in self.sections)

    @property
    def derivatives(self) -> int:
        """Number of zeros at the origin (the ``s**k`` factor)."""
        return sum(1 for s in self.sections if s.kind == "deriv")

    def without_derivatives(self) -> "Weight":
        """This weight divided by ``s**k``: each ``s / (1 + s/p)`` factor becomes ``1 / (1 + s/p)``.

        Lets the interconnection apply ``s**k`` exactly, as the k-th time derivative of a plant
        output, instead of realizing a high-pass that cancels at low frequency.
        """
        secs = tuple(Section("lag", s.params) if s.kind == "deriv" else s for s in self.sections)
        zeros = tuple(z for z in self.zeros if z != 0)
        return Weight(self.name, self.gain, secs, self.description, zeros, self.poles)

    def matrices(self):
        """(A, B, C, D) arrays, see :func:`weight_matrices`."""
        return weight_matrices(self.gain, self.sections)

    def response(self, f_hz) -> np.ndarray:
        """Complex response at ``f_hz`` (Hz)."""
        return weight_response(self.gain, self.sections, f_hz)

    def magnitude(self, f_hz) -> np.ndarray:
        """``|w(j 2 pi f)|`` at ``f_hz`` (Hz)."""
        return np.abs(self.response(f_hz))

    def ss(self, *, name: str, inputs, outputs, states: str | None = None):
        """The weight as a named :class:`control.StateSpace`."""
        import control as ct

        A, B, C, D = self.matrices()
        prefix = states or "x"
        return ct.ss(A, B, C, D, name=name, inputs=inputs, outputs=outputs,
                     states=[f"{prefix}{i}" for i in range(A.shape[0])])


def _corner_list(t: Table, key: str) -> tuple[float, ...]:
    if key not in t.data:
        t.raw(key)
        return ()
    values = t.vector(key)
    for v in values:
        if not v > 0:
            raise t.fail(key, "corner frequencies > 0 Hz", list(values))
    return tuple(sorted(values))


def parse_weight(t: Table, levels: Mapping[str, float], *,
                 orbital_hz: float | None = None) -> Weight:
    """Build and check one weight from its TOML table (see the module docstring).

    Parameters
    ----------
    t : Table
        The weight's table; every key is consumed and unknown keys are refused.
    levels : mapping
        The named levels of :func:`named_levels`.
    orbital_hz : float, optional
        The orbital frequency n-bar / 2 pi [Hz], for ``[[covers]] harmonic``.

    Returns
    -------
    Weight

    Raises
    ------
    InputError
        Naming the file, the table and the offending key.
    """
    description = t.string("description", required=False, default="")
    level_name = t.string("level", required=False, default=None)
    invert = t.raw("invert", default=False)
    if not isinstance(invert, bool):
        raise t.fail("invert", "true or false", invert)
    lo, hi = FACTOR_RANGE if level_name is not None else CONSTANT_RANGE
    gain = t.number("gain", positive=True, min=lo, max=hi, required=False, default=None,
                    why=_WHY_FACTOR if level_name is not None else _WHY_CONSTANT)
    if level_name is None and gain is None and "makeweight" not in t.data:
        raise t.fail("gain", "a positive gain (or a named level, or a [makeweight] table)",
                     "<missing>")
    if level_name is not None:
        _check_level(t, "level", level_name, levels)
    const = (1.0 if gain is None else gain) * (1.0 if level_name is None else levels[level_name])
    if not CONSTANT_RANGE[0] <= const <= CONSTANT_RANGE[1]:
        raise t.fail("level" if level_name else "gain",
                     f"a resolved constant in [{CONSTANT_RANGE[0]:g}, {CONSTANT_RANGE[1]:g}] "
                     f"({_WHY_CONSTANT})", const)
    if invert:
        const = 1.0 / const
    at_hz = t.number("at_hz", positive=True, required=False, default=None)

    zeros_hz = _corner_list(t, "zeros_hz")
    poles_hz = _corner_list(t, "poles_hz")
    nderiv = 0
    if "derivatives" in t.data:
        nderiv = t.integer("derivatives", min=0, max=4)
    else:
        t.raw("derivatives")

    sections: list[Section] = []
    if "makeweight" in t.data:
        m = t.table("makeweight")
        dc = m.number("dc", positive=True, min=CONSTANT_RANGE[0], max=CONSTANT_RANGE[1],
                      why=_WHY_CONSTANT)
        hf = m.number("hf", positive=True, min=CONSTANT_RANGE[0], max=CONSTANT_RANGE[1],
                      why=_WHY_CONSTANT)
        fc = m.number("crossover_hz", positive=True)
        mag = m.number("crossover_gain", positive=True)
        order = m.integer("order", min=1, max=3) if "order" in m.data else 1
        if "order" not in m.data:
            m.raw("order")
        m.done()
        if not (min(dc, hf) < mag < max(dc, hf)):
            raise m.fail("crossover_gain", f"a gain strictly between dc = {dc:g} and hf = {hf:g}",
                         mag)
        d, h, g = dc ** (1.0 / order), hf ** (1.0 / order), mag ** (1.0 / order)
        w0 = TWO_PI * fc * math.sqrt((g * g - h * h) / (d * d - g * g))
        sections += [Section("makeweight", (d, h, w0))] * order
    else:
        t.raw("makeweight")

    resonances = t.raw("resonance", default=[])
    if isinstance(resonances, Mapping):
        resonances = [resonances]
    if not isinstance(resonances, list):
        raise t.fail("resonance", "an array of tables [[...resonance]]", resonances)
    for i, r in enumerate(resonances):
        rt = Table(t.source, f"{t.name}.resonance[{i}]", r)
        fn = rt.number("frequency_hz", positive=True)
        zeta = rt.number("damping", positive=True, max=10.0)
        peak = rt.number("peak", positive=True)
        rt.done()
        sections.append(Section("resonance", (TWO_PI * fn, zeta, peak)))
    covers = _parse_covers(t, levels, orbital_hz)
    t.done()

    # properness: every zero (finite or at the origin) needs a pole to pair with
    nz, npl = len(zeros_hz) + nderiv, len(poles_hz)
    if nz > npl:
        key = "zeros_hz" if zeros_hz else "derivatives"
        raise t.fail(key, f"a proper weight (at most {npl} zeros and derivatives, one per pole "
                     "in poles_hz)", f"<{nz} zeros for {npl} poles: improper>")
    poles = [TWO_PI * f for f in poles_hz]
    zeros = [TWO_PI * f for f in zeros_hz]
    # pair each zero with the nearest-ranked pole, derivatives with the highest remaining poles
    pair_poles, rest = poles[:len(zeros)], poles[len(zeros):]
    for z, p in zip(zeros, pair_poles):
        sections.append(Section("lead", (z, p)))
    deriv_poles, lag_poles = rest[len(rest) - nderiv:] if nderiv else [], rest[:len(rest) - nderiv]
    for p in deriv_poles:
        sections.append(Section("deriv", (p,)))
    for p in lag_poles:
        sections.append(Section("lag", (p,)))

    if at_hz is not None:
        ref = abs(weight_response(1.0, sections, at_hz))
        if not (ref > 0 and math.isfinite(ref)):
            raise t.fail("at_hz", "a frequency where the weight is finite and non-zero", at_hz)
        const = const / ref
    w = Weight(f"{t.source}: [{t.name}]", const, tuple(sections), description)
    w = _check_assembled(w, t)
    for ct_, key, f, bound, inv, label in covers:
        mag = float(w.magnitude(f))
        have = 1.0 / mag if inv else mag
        if not have >= bound:
            what = "1/|w|" if inv else "|w|"
            raise ct_.fail(key, f"{what} >= {bound:.4g} ({label}) at {f:.4g} Hz",
                           f"{have:.4g}")
    return w


def _check_level(t: Table, key: str, name: str, levels: Mapping[str, float]) -> None:
    """Refuse an unknown level; a line level read without ``welch_segment_s`` is reported as
    that missing top-level key (the level is known, its Welch segment length is not)."""
    if name in levels:
        return
    if name in LINE_LEVEL_NAMES:
        raise InputError(t.source, "welch_segment_s", "this key to be present (a top-level "
                         f"Welch segment length in s, which the line level {name!r} of "
                         f"[{t.name}] {key} needs)", "<missing>")
    raise t.fail(key, f"one of {sorted(levels)}", name)


def _parse_covers(t: Table, levels: Mapping[str, float], orbital_hz: float | None):
    """The ``[[covers]]`` entries: levels the weight must bound (``|w| >= gain x level``, or with
    ``invert = true`` the allowed ASD ``1/|w| >= gain x level``) at ``at_hz`` or at the
    ``harmonic``-th multiple of the orbital frequency. Checked once the weight is assembled."""
    raw = t.raw("covers", default=[])
    if isinstance(raw, Mapping):
        raw = [raw]
    if not isinstance(raw, list):
        raise t.fail("covers", "an array of tables [[...covers]]", raw)
    out = []
    for i, c in enumerate(raw):
        ct_ = Table(t.source, f"{t.name}.covers[{i}]", c)
        name = ct_.string("level")
        _check_level(ct_, "level", name, levels)
        gain = ct_.number("gain", positive=True, min=FACTOR_RANGE[0], max=FACTOR_RANGE[1],
                          required=False,
                          default=1.0, why=_WHY_FACTOR)
        inv = ct_.raw("invert", default=False)
        if not isinstance(inv, bool):
            raise ct_.fail("invert", "true or false", inv)
        if "harmonic" in c:
            if "at_hz" in c:
                raise ct_.fail("harmonic", "either at_hz or harmonic, not both", c["harmonic"])
            k = ct_.integer("harmonic", min=0, max=100)
            if orbital_hz is None:
                raise ct_.fail("harmonic", "a weight read with the mission's orbital frequency",
                               k)
            f, key = k * orbital_hz, "harmonic"
            ct_.raw("at_hz")
        else:
            f, key = ct_.number("at_hz", nonnegative=True), "at_hz"
            ct_.raw("harmonic")
        ct_.done()
        label = name if gain == 1.0 else f"{gain:g} x {name}"
        out.append((ct_, key, float(f), gain * levels[name], inv, label))
    return out


def _check_assembled(w: Weight, t: Table) -> Weight:
    """Re-check the assembled factors: finite, stable poles, no right-half-plane zero."""
    A, B, C, D = w.matrices()
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(C))
            and np.all(np.isfinite(D))):
        raise t.fail("gain", "finite weight coefficients", "<non-finite realization>")
    poles = np.linalg.eigvals(A) if A.size else np.zeros(0)
    if np.any(poles.real >= 0):
        raise t.fail("poles_hz", "a stable weight (every pole in the open left half-plane)",
                     f"<pole at {poles[np.argmax(poles.real)]:.3g} rad/s>")
    zeros = []
    for sec in w.sections:
        k, p = sec.kind, sec.params
        if k == "lead":
            zeros.append(-p[0])
        elif k == "deriv":
            zeros.append(0.0)
        elif k == "makeweight":
            d, h, w0 = p
            zeros.append(-d * w0 / h)
        elif k == "resonance":
            wn, zeta, peak = p
            zeros.extend(np.roots([1.0, 2.0 * peak * zeta * wn, wn * wn]))
    zeros = np.asarray(zeros, dtype=complex)
    if zeros.size and np.any(zeros.real > 0):
        raise t.fail("resonance", "a minimum-phase weight (no zero in the right half-plane)",
                     f"<zero at {zeros[np.argmax(zeros.real)]:.3g} rad/s>")
    return Weight(w.name, w.gain, w.sections, w.description, tuple(zeros), tuple(poles))


LOOP_AXES = {"drag_free": ("x", "y", "z"), "pitch": ("x",), "roll_yaw": ("y", "z")}
"""Plant-input axes of each loop: forces (drag-free) or torques about the body axes."""


@dataclass(frozen=True)
class LoopWeights:
    """The checked weights of one loop (eq. 22 or eq. 28).

    Attributes
    ----------
    loop : str
        ``"drag_free"``, ``"pitch"`` or ``"roll_yaw"``.
    source : str
        The weight file.
    w_d : tuple of Weight
        Input-disturbance weight per plant-input axis (:data:`LOOP_AXES`).
    w_n, w_p, w_u : Weight
        Noise, performance and control weights, the same on every axis.
    w_pdot : Weight or None
        The roll/yaw acceleration weight of eq. (28); ``None`` for the other loops.
    w_s : Weight or None
        Optional sensitivity weight (table ``[w_s]``): an extra performance output
        ``z_s = w_s y`` on the measured output, so the noise-to-``z_s`` transfer is
        ``w_s S_o w_n`` (the mixed-sensitivity term bounding the peak ``|S_o|`` by
        ``1 / |w_s w_n|``). ``None`` (no table): P is exactly the one without it.
    """

    loop: str
    source: str
    w_d: tuple[Weight, ...]
    w_n: Weight
    w_p: Weight
    w_u: Weight
    w_pdot: Weight | None = None
    w_s: Weight | None = None

    @property
    def axes(self) -> tuple[str, ...]:
        return LOOP_AXES[self.loop]


def load_weights(path: str | Path, mission, row_norms: Sequence[float], *,
                 loop: str | None = None) -> LoopWeights:
    """Load and check a loop's weight file (``weights/<loop>.toml``).

    Parameters
    ----------
    path : str or Path
        The TOML file; its top-level ``loop`` key names the loop.
    mission : Mission
        Resolves the named levels.
    row_norms : array_like, shape (6,)
        Thruster configuration-matrix row l1 norms (forces, then torques).
    loop : str, optional
        When given, the file's ``loop`` must match.

    Returns
    -------
    LoopWeights

    Raises
    ------
    InputError
        For any malformed weight (naming file, table and key).
    """
    return loop_weights_from_data(load_toml(path), str(path), mission, row_norms, loop=loop)


def loop_weights_from_data(data: Mapping, source: str, mission, row_norms: Sequence[float], *,
                           loop: str | None = None) -> LoopWeights:
    """:func:`load_weights` on an already parsed weight file (``data``, named ``source``)."""
    src = str(source)
    top = Table(src, "", data)
    name = top.string("loop", choices=tuple(LOOP_AXES))
    if loop is not None and name != loop:
        raise top.fail("loop", f"{loop!r} (this file is read for the {loop} loop)", name)
    seg = (top.number("welch_segment_s", positive=True) if "welch_segment_s" in top.data
           else top.raw("welch_segment_s"))
    levels = named_levels(mission, row_norms, welch_segment_s=seg)
    orbital_hz = mission.n / TWO_PI
    td = top.table("w_d")
    w_d = tuple(parse_weight(td.table(a), levels, orbital_hz=orbital_hz)
                for a in LOOP_AXES[name])
    td.done()
    w_n = parse_weight(top.table("w_n"), levels, orbital_hz=orbital_hz)
    w_p = parse_weight(top.table("w_p"), levels, orbital_hz=orbital_hz)
    w_u = parse_weight(top.table("w_u"), levels, orbital_hz=orbital_hz)
    w_pdot = (parse_weight(top.table("w_pdot"), levels, orbital_hz=orbital_hz)
              if name == "roll_yaw" else None)
    w_s = (parse_weight(top.table("w_s"), levels, orbital_hz=orbital_hz) if "w_s" in top.data
           else top.raw("w_s"))
    top.done()
    return LoopWeights(name, src, w_d, w_n, w_p, w_u, w_pdot, w_s)
