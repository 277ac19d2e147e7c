"""The noise budget's sources and how one is isolated in the truth.

The budget (:mod:`.budget`) splits the r_c and residual-acceleration ASDs into the shares of
:data:`SOURCES`: the noise sources ``thruster`` (per-thruster coloured noise, force and
torque), ``quantization`` (thrust, force and torque command quanta), ``doss``,
``attitude_sensor`` (through ``delta f_eq``), ``direct`` (``f_dp``), and the environment terms
``drag`` (with its aerodynamic torque), ``srp`` (through the eclipses, with its torque), ``erp``,
``magnetic``. :func:`isolate` gives the truth with every source off but one, for the
measurement (one simulation per source) and for the projection of the environment records.
"""

from __future__ import annotations

from dataclasses import replace

__all__ = ["SOURCES", "NOISE_SOURCES", "ENVIRONMENT_SOURCES", "ENVIRONMENT_FIELDS", "isolate"]

NOISE_SOURCES = ("thruster", "quantization", "doss", "attitude_sensor", "direct")
ENVIRONMENT_SOURCES = ("drag", "srp", "erp", "magnetic")
SOURCES = NOISE_SOURCES + ENVIRONMENT_SOURCES
"""Every source of the budget, in the order of the figures."""

_NOISE_FIELDS = {"thruster": "thruster_floor_n_rthz", "doss": "doss_floor_m_rthz",
                 "attitude_sensor": "attitude_sensor_rad_rthz", "direct": "direct_asd_m_s2_rthz"}
ENVIRONMENT_FIELDS = {"drag": ("drag_mean_n",), "srp": ("srp_n",), "erp": ("erp_radial_n",),
               "magnetic": ("magnetic_torque_max_nm",)}
"""The stand-in's fields of each environment term (zeroed when the term is off)."""


def isolate(truth, source: str | None):
    """The truth with every budget source off but ``source`` (None: all off).

    Returns ``(truth, quantize)``: quantization is switched through
    :class:`~.runner.SimOptions` ``quantize``. The static terms (bias, ``r_eq``, thruster
    scale-factor and misalignment errors, stiffness) stay: they are not sources but the plant.
    """
    if source is not None and source not in SOURCES:
        raise ValueError(f"isolate: expected a source in {list(SOURCES)}, found {source!r}")
    kw = {f: 0.0 for name, f in _NOISE_FIELDS.items() if name != source}
    for name, fields in ENVIRONMENT_FIELDS.items():
        if name != source:
            kw.update({f: 0.0 for f in fields})
    off = tuple(name for name in ENVIRONMENT_SOURCES if name != source)
    kw["environment"] = replace(truth.environment, off=off)     # the model environment's terms
    return replace(truth, **kw), source == "quantization"
