"""Geometry of the truth orbit: position, local orbital frame, Earth rotation, Sun, shadow.

Used by the model environment (:mod:`.environment_model`); vectorized over times.

- The orbit is circular with radius ``a`` (the mission's ``[orbit]``), Sun-synchronous: the
  inclination satisfies ``dOmega/dt = -3/2 J2 (R_E / a)^2 n cos i`` = the mean motion of the
  Sun, 2 pi per tropical year (Vallado, *Fundamentals of Astrodynamics*, eq. 9-41 with
  ``e = 0``). The ascending node at the epoch is placed at the local time ``ltan_h`` (6 h:
  dawn, 18 h: dusk) from the Sun's right ascension, and precesses at that rate. The argument
  of latitude is ``u = n t`` (``t = 0`` at the ascending node), as in the stand-in.
- The local orbital frame has x along the orbit normal ``r x v``, y along the velocity and
  z along ``-r`` (nadir, the third column of the paper's ``R_o``, Sec. 3): right-handed, rotating
  at ``+n`` about x, drag along ``-y`` as in the stand-in (``docs/models.md``, Frames).
- Earth rotation: the Earth rotation angle of the IERS Conventions (2010), eq. (5.15), with
  UT1 = UTC (|UT1 - UTC| < 0.9 s: 0.004 deg of longitude).
- The Sun: the low-precision formulae of the Astronomical Almanac (Sec. C5; 0.01 deg from
  1950 to 2050), in the mean equator and equinox of date, the same frame as the orbit. The
  equation of the origins between that equinox and the Earth rotation angle's origin (0.3 deg
  in 2024) is neglected: it shifts the Earth-fixed longitudes of density and field by 0.3 deg.
- The shadow: the conical model of Montenbruck & Gill, *Satellite Orbits* (2000), Sec. 3.4.2,
  eq. (3.85)-(3.87): the sunlit fraction of the solar disc seen past a spherical Earth,
  0 in umbra, between 0 and 1 in penumbra, 1 in sunlight.
"""

from __future__ import annotations

import numpy as np

__all__ = ["J2_EARTH", "EARTH_ROTATION_RAD_S", "AU_M", "SUN_RADIUS_M", "sun_synchronous_inclination",
           "julian_date", "earth_rotation_angle", "sun_position_eci", "circular_orbit",
           "circular_position",
           "shadow_fraction", "cylinder_eclipse_fraction"]

J2_EARTH = 1.08262668e-3
"""Second zonal harmonic of the Earth's field (EGM96, WGS-84)."""
EARTH_ROTATION_RAD_S = 7.292115e-5
"""Mean angular velocity of the Earth (WGS-84), for the co-rotating atmosphere."""
AU_M = 1.495978707e11
"""Astronomical unit (IAU 2012 Resolution B2)."""
SUN_RADIUS_M = 6.957e8
"""Nominal solar radius (IAU 2015 Resolution B3)."""
_TROPICAL_YEAR_S = 365.2421897 * 86400.0
_J2000_JD = 2451545.0


def sun_synchronous_inclination(radius_m: float, mu: float, earth_radius_m: float) -> float:
    """Inclination (rad) of the circular Sun-synchronous orbit of radius ``radius_m``."""
    n = np.sqrt(mu / radius_m**3)
    rate = 2.0 * np.pi / _TROPICAL_YEAR_S
    c = -rate / (1.5 * J2_EARTH * (earth_radius_m / radius_m) ** 2 * n)
    if not -1.0 <= c <= 1.0:
        raise ValueError(f"sun_synchronous_inclination: no Sun-synchronous circular orbit at "
                         f"radius {radius_m!r} m")
    return float(np.arccos(c))


def julian_date(epoch: np.datetime64, t_s) -> np.ndarray:
    """Julian dates (UTC) of ``epoch + t_s`` seconds."""
    e = np.datetime64(epoch, "ms").astype("int64") / 86400e3      # days since 1970-01-01
    return 2440587.5 + e + np.asarray(t_s, dtype=float) / 86400.0


def earth_rotation_angle(jd) -> np.ndarray:
    """Earth rotation angle (rad) at Julian dates ``jd`` (UT1 = UTC), IERS 2010 eq. (5.15)."""
    d = np.asarray(jd, dtype=float) - _J2000_JD
    frac = np.mod(d, 1.0)
    return 2.0 * np.pi * np.mod(0.7790572732640 + 0.00273781191135448 * d + frac, 1.0)


def sun_position_eci(jd) -> np.ndarray:
    """Geocentric Sun position (m) at Julian dates ``jd``, mean equator of date, (k, 3).

    Astronomical Almanac low-precision formulae: mean longitude ``L``, mean anomaly ``g``,
    ecliptic longitude ``lambda = L + 1.915 sin g + 0.020 sin 2g`` (deg), obliquity
    ``23.439 - 4e-7 d``, distance ``1.00014 - 0.01671 cos g - 0.00014 cos 2g`` AU.
    """
    d = np.atleast_1d(np.asarray(jd, dtype=float)) - _J2000_JD
    L = np.deg2rad(280.460 + 0.9856474 * d)
    g = np.deg2rad(357.528 + 0.9856003 * d)
    lam = L + np.deg2rad(1.915 * np.sin(g) + 0.020 * np.sin(2.0 * g))
    eps = np.deg2rad(23.439 - 4.0e-7 * d)
    R = (1.00014 - 0.01671 * np.cos(g) - 0.00014 * np.cos(2.0 * g)) * AU_M
    return np.stack([R * np.cos(lam), R * np.cos(eps) * np.sin(lam),
                     R * np.sin(eps) * np.sin(lam)], axis=1)


def circular_position(t_s, *, radius_m: float, mu: float, inclination_rad: float,
                      raan0_rad: float) -> np.ndarray:
    """Positions (m, ECI) of :func:`circular_orbit` alone, shape (k, 3) (the per-step path)."""
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    u = np.sqrt(mu / radius_m**3) * t
    raan = raan0_rad + 2.0 * np.pi / _TROPICAL_YEAR_S * t
    ci, si = np.cos(inclination_rad), np.sin(inclination_rad)
    cO, sO = np.cos(raan), np.sin(raan)
    cu, su = np.cos(u), np.sin(u)
    r = np.empty((t.size, 3))
    r[:, 0] = radius_m * (cO * cu - sO * su * ci)
    r[:, 1] = radius_m * (sO * cu + cO * su * ci)
    r[:, 2] = radius_m * (su * si)
    return r


def circular_orbit(t_s, *, radius_m: float, mu: float, inclination_rad: float,
                   raan0_rad: float):
    """Positions, velocities and the LORF axes (ECI) of the circular orbit at times ``t_s``.

    Returns
    -------
    r, v : ndarray, shape (k, 3)
        Position (m) and inertial velocity (m/s).
    axes : ndarray, shape (k, 3, 3)
        ``axes[k, i]`` is the LORF unit axis i (x normal, y along v, z nadir) in ECI.
    """
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    n = np.sqrt(mu / radius_m**3)
    u = n * t
    raan = raan0_rad + 2.0 * np.pi / _TROPICAL_YEAR_S * t
    ci, si = np.cos(inclination_rad), np.sin(inclination_rad)
    cO, sO = np.cos(raan), np.sin(raan)
    cu, su = np.cos(u), np.sin(u)
    rhat = np.stack([cO * cu - sO * su * ci, sO * cu + cO * su * ci, su * si], axis=1)
    that = np.stack([-cO * su - sO * cu * ci, -sO * su + cO * cu * ci, cu * si], axis=1)
    h = np.stack([sO * si, -cO * si, np.full_like(u, ci)], axis=1)
    axes = np.stack([h, that, -rhat], axis=1)
    return radius_m * rhat, radius_m * n * that, axes


def shadow_fraction(r, sun, earth_radius_m: float) -> np.ndarray:
    """Sunlit fraction of the solar disc (0 umbra, 1 sunlight), Montenbruck & Gill 3.4.2.

    Parameters
    ----------
    r, sun : ndarray, shape (k, 3)
        Satellite and Sun positions (m), geocentric.
    """
    r = np.atleast_2d(r)
    d = np.atleast_2d(sun) - r
    rn, dn = np.linalg.norm(r, axis=1), np.linalg.norm(d, axis=1)
    a = np.arcsin(SUN_RADIUS_M / dn)                          # eq. (3.85)
    b = np.arcsin(earth_radius_m / rn)                        # eq. (3.86)
    c = np.arccos(np.clip(-np.einsum("ij,ij->i", r, d) / (rn * dn), -1.0, 1.0))   # eq. (3.87)
    out = np.ones_like(c)
    out[c < b - a] = 0.0
    part = (c < a + b) & (c >= np.abs(b - a))
    if np.any(part):
        ap, bp, cp = a[part], b[part], c[part]
        x = (cp**2 + ap**2 - bp**2) / (2.0 * cp)
        y = np.sqrt(np.maximum(ap**2 - x**2, 0.0))
        area = (ap**2 * np.arccos(np.clip(x / ap, -1.0, 1.0))
                + bp**2 * np.arccos(np.clip((cp - x) / bp, -1.0, 1.0)) - cp * y)
        out[part] = 1.0 - area / (np.pi * ap**2)
    annular = c < a - b                                       # Earth inside the solar disc
    out[annular] = 1.0 - (b[annular] / a[annular]) ** 2
    return np.clip(out, 0.0, 1.0)


def cylinder_eclipse_fraction(radius_m: float, earth_radius_m: float, beta_rad: float) -> float:
    """Share of a circular orbit in the cylindrical shadow at Sun-beta angle ``beta_rad``.

    ``acos(sqrt(h^2 + 2 R h) / (a cos beta)) / pi`` with ``h = a - R`` (a point Sun at
    infinity; 0 when ``|beta|`` exceeds ``asin(R / a)``), e.g. Vallado, Sec. 5.3.
    """
    h = radius_m - earth_radius_m
    x = np.sqrt(h * h + 2.0 * earth_radius_m * h) / (radius_m * np.cos(beta_rad))
    return float(np.arccos(x) / np.pi) if x < 1.0 else 0.0
