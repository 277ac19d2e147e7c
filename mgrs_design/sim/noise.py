"""Seeded noise sources shaped from white noise (Sec. 7), generated up front, vectorized.

Levels are unilateral ASDs. A white sequence of standard deviation ``sigma`` sampled at ``fs``
has the one-sided ASD ``sigma * sqrt(2 / fs)``; shaped noise multiplies the spectrum of unit
white noise by the target ASD in the frequency domain (exact shaping, circular in time).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["white", "shaped", "pink_corner_asd", "corner_rise_asd"]


def white(rng: np.random.Generator, n: int, fs: float, asd: float, m: int = 1) -> np.ndarray:
    """``(n, m)`` samples of white noise with one-sided ASD ``asd`` up to ``fs / 2``.

    Held over each sample (zero-order hold), this is the band-limited noise the paper uses.
    """
    return rng.standard_normal((n, m)) * (asd * np.sqrt(fs / 2.0))


def shaped(rng: np.random.Generator, n: int, fs: float, asd_fn: Callable[[np.ndarray],
           np.ndarray], m: int = 1) -> np.ndarray:
    """``(n, m)`` samples whose one-sided ASD is ``asd_fn(f)`` (``f`` in Hz, ``f > 0``).

    The zero-frequency bin is set to zero (zero-mean noise).
    """
    w = white(rng, n, fs, 1.0, m)
    spec = np.fft.rfft(w, axis=0)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    gain = np.zeros_like(f)
    gain[1:] = asd_fn(f[1:])
    return np.fft.irfft(spec * gain[:, None], n=n, axis=0)


def pink_corner_asd(level: float, corner_hz: float) -> Callable[[np.ndarray], np.ndarray]:
    """``level * sqrt(1 + corner / f)``: flat ``level`` above ``corner``, 1/f in power below.

    The stand-in for the DOSS noise of Fig. 5: about 20 nm/rtHz in the band, pink below it.
    """
    def asd(f):
        return level * np.sqrt(1.0 + corner_hz / np.asarray(f, dtype=float))
    return asd


def corner_rise_asd(floor: float, corner_hz: float, exponent: float
                    ) -> Callable[[np.ndarray], np.ndarray]:
    """``floor * sqrt(1 + (corner / f)^(2 exponent))``: flat above ``corner``, rising as
    ``f^-exponent`` below it (the truth's thruster and DOSS noise shapes)."""
    def asd(f):
        return floor * np.sqrt(1.0 + (corner_hz / np.asarray(f, dtype=float)) ** (2 * exponent))
    return asd
