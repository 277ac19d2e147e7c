"""Welch ASD and shaped noise of the simulator against analytic results."""

from __future__ import annotations

import numpy as np
import pytest

from scipy.signal import get_window
from scipy.stats import chi2

from mgrs_design.sim import noise
from mgrs_design.sim.spectra import (band_mask, band_max, exceedance_probability,
                                     log_binned_asd, log_bins, weighted_exponential_sf,
                                     welch_asd, welch_bin_weights, welch_dof, welch_layout)


def _mean_psd_tolerance(n_bins: int, segments: int) -> float:
    """Relative tolerance (5 sigma) on the band-mean PSD of a Welch estimate of white noise.

    Each bin of a Welch estimate with K segments is a chi-square variable with about 2K degrees
    of freedom (relative standard deviation 1/sqrt(K)); a Hamming window correlates
    neighbouring bins, which at most halves the number of independent ones.
    """
    return 5.0 / np.sqrt(segments * n_bins / 2.0)


def test_analytic_white_noise_asd_level(rng):
    """White noise of std sigma at fs has the one-sided ASD sigma sqrt(2 / fs) (Parseval)."""
    fs, n, level = 10.0, 288_000, 4e-13
    x = noise.white(rng, n, fs, level, 3)
    assert np.std(x) == pytest.approx(level * np.sqrt(fs / 2), rel=5 / np.sqrt(n / 2))
    f, asd = welch_asd(x, fs)
    band = (f >= 0.01) & (f <= 1.0)
    mean_psd = np.mean(asd[band] ** 2, axis=0)
    tol = _mean_psd_tolerance(int(band.sum()), 3)
    np.testing.assert_allclose(mean_psd, level**2, rtol=tol)


def test_paper_sec7_three_four_hour_segments_for_eight_hours():
    """Sec. 7: 8 h at 10 Hz -> three 4-hour Hamming segments with 50 % overlap."""
    fs, n = 10.0, 8 * 3600 * 10
    f, _ = welch_asd(np.zeros(n) + np.arange(n) % 7, fs)
    df = f[1] - f[0]
    assert df == pytest.approx(1.0 / (4 * 3600.0), rel=1e-12)   # segment length 4 h


def test_analytic_welch_of_a_sine_peaks_at_its_frequency():
    """A sine of amplitude a sits at its frequency; its lines integrate to a^2 / 2 (Parseval).

    f0 falls on a bin (900 / 3600 s) and every segment holds whole periods, so the periodic
    Hamming window 0.54 - 0.46 cos(2 pi k / N) (three DFT lines: 0.54 and two of 0.23)
    spreads the power over exactly the bin and its two neighbours, in the proportions
    0.54^2 : 0.23^2 (analytic; the rest is rounding, measured 3e-15 relative).
    """
    fs, n, f0, a = 10.0, 72_000, 0.25, 3e-12
    t = np.arange(n) / fs
    f, asd = welch_asd(a * np.sin(2 * np.pi * f0 * t), fs)
    k = int(np.argmax(asd))
    df = f[1] - f[0]
    assert f[k] == pytest.approx(f0, rel=1e-12)
    p = np.ravel(asd) ** 2 * df
    rtol = 1e-9                                        # far above the rounding, far below 1
    assert np.sum(p[k - 1:k + 2]) == pytest.approx(a**2 / 2, rel=rtol)
    np.testing.assert_allclose(p[[k - 1, k + 1]] / p[k], (0.23 / 0.54) ** 2, rtol=rtol)
    assert np.sum(p) - np.sum(p[k - 1:k + 2]) <= rtol * a**2 / 2


def _expected_welch_psd(n, fs, target, nperseg):
    """Expected Welch estimate of a record whose DFT lines (spacing fs / n, zero at DC) have
    the one-sided PSD ``target(f)^2``: the lines' power convolved with the window's spectral
    kernel |H(f)|^2 (E[tapered periodogram] = spectral window * true spectrum, Percival &
    Walden 1993, Ch. 6), evaluated exactly on the line grid by a length-n circular
    convolution (the segments' mean removal, which acts at DC, neglected), and returned at
    the Welch bins."""
    h = get_window("hamming", nperseg)
    kernel = np.abs(np.fft.fft(h, n)) ** 2
    kernel /= kernel.sum()
    fr = np.abs(np.fft.fftfreq(n, 1.0 / fs))
    S = np.zeros(n)
    S[1:] = target(fr[1:]) ** 2
    E = np.real(np.fft.ifft(np.fft.fft(S) * np.fft.fft(kernel)))
    return E[::n // nperseg][:nperseg // 2 + 1]


def test_analytic_pink_shaping_reproduces_its_target(rng):
    """Frequency-domain shaping gives the target ASD: band means of 16 records against the
    expected Welch estimate (the target plus the window's leakage on the 1/f slope, at most
    0.2 % here), within the 5-sigma Welch tolerance."""
    fs, n, records = 10.0, 144_000, 16
    target = noise.pink_corner_asd(2e-8, 0.01)
    x = noise.shaped(rng, n, fs, target, records)
    f, asd = welch_asd(x, fs)
    expected = _expected_welch_psd(n, fs, target, welch_layout(n)[0])
    for lo, hi in ((0.001, 0.003), (0.003, 0.01), (0.01, 0.1), (0.1, 1.0), (1.0, 4.9)):
        sel = (f >= lo) & (f < hi)
        ratio = np.mean(asd[sel] ** 2 / expected[sel, None])
        tol = _mean_psd_tolerance(int(sel.sum()), 3 * records)
        assert tol < 0.3                                   # every band is really tested
        assert ratio == pytest.approx(1.0, rel=tol)


def test_band_max_refuses_an_empty_band():
    f = np.linspace(0, 5, 11)
    with pytest.raises(ValueError, match="no frequency bin"):
        band_max(f, np.ones((11, 3)), (0.01, 0.02))
    assert band_max(f, np.arange(33.0).reshape(11, 3), (0.5, 1.0)).tolist() == [6, 7, 8]


# -- spectral statistics -----------------------------------------------------------------------
def _white_records(rng, n, records, fs=10.0):
    """``records`` columns of unit-ASD white noise (one-sided PSD 1), ``n`` samples each."""
    return rng.standard_normal((n, records)) * np.sqrt(fs / 2.0)


def _interior(f, fs=10.0):
    """Bins away from DC and Nyquist (where the one-sided estimate has another law)."""
    return (f > 0.02 * fs / 2) & (f < 0.98 * fs / 2)


def test_percival_walden_eq292b_single_bin_dof():
    """n_bins = 1 is Welch's closed form (Percival & Walden eq. 292b); no overlap gives 2 K."""
    nperseg, noverlap, k = 2000, 1000, 3
    h = get_window("hamming", nperseg)
    h = h / np.sqrt(np.sum(h**2))
    rho = np.dot(h[:nperseg - 1000], h[1000:])
    assert welch_dof(nperseg, noverlap, k) == pytest.approx(
        2 * k / (1 + 2 * (1 - 1 / k) * rho**2), rel=1e-12)
    assert welch_dof(nperseg, 0, k) == pytest.approx(2 * k, rel=1e-12)
    w = welch_bin_weights(nperseg, noverlap, k)
    assert np.sum(w) == pytest.approx(1.0, rel=1e-12)
    assert 2 / np.sum(w**2) == pytest.approx(welch_dof(nperseg, noverlap, k), rel=1e-12)


def _mc_dof(values):
    """Equivalent dof 2 mean^2 / var of samples of a PSD estimate, and its 5-sigma relative
    tolerance from the samples' own fourth moment (the standard error of a variance)."""
    m, v = np.mean(values), np.var(values)
    m4 = np.mean((values - m) ** 4)
    rel = 5.0 * np.sqrt((m4 / v**2 - 1.0) / values.size)
    return 2 * m**2 / v, rel


def test_welch1967_dof_against_white_noise_monte_carlo(rng):
    """The Welch dof of one bin (three 50 %-overlapped Hamming segments) against the spread of
    the estimate of seeded white noise; the bins of one record are nearly independent
    (correlation of adjacent bins < 0.4), the tolerance counts them as half as many."""
    n, records = 6000, 200
    x = _white_records(rng, n, records)
    f, asd = welch_asd(x, 10.0)
    nperseg, noverlap = welch_layout(n)
    p = asd[_interior(f)] ** 2
    nu_mc, rel = _mc_dof(p.ravel())
    rel *= np.sqrt(2.0)
    assert nu_mc == pytest.approx(welch_dof(nperseg, noverlap, 3), rel=rel)
    assert 5.0 < nu_mc < 6.0          # "5 to 6 degrees of freedom" in docs/validation.md


def test_welch_dof_of_a_bin_average_against_white_noise_monte_carlo(rng):
    """The dof of the average of n adjacent Welch bins (a log bin), computed from the window's
    correlations, against the spread of such averages over seeded white-noise records: blocks
    of n bins, 4 bins apart (the Hamming window correlates bins at most 2 apart), so the
    samples are independent and the tolerance of ``_mc_dof`` applies as it is."""
    n, records = 6000, 300
    x = _white_records(rng, n, records)
    f, asd = welch_asd(x, 10.0)
    nperseg, noverlap = welch_layout(n)
    p = asd[_interior(f)] ** 2
    for nb in (2, 5, 40):
        starts = np.arange(0, p.shape[0] - nb, nb + 4)
        avg = np.stack([np.mean(p[i:i + nb], axis=0) for i in starts])
        nu_mc, rel = _mc_dof(avg.ravel())
        assert nu_mc == pytest.approx(welch_dof(nperseg, noverlap, 3, n_bins=nb), rel=rel)
    # averaging correlated bins gains less than n times the dof
    assert welch_dof(nperseg, noverlap, 3, n_bins=40) < 40 * welch_dof(nperseg, noverlap, 3)


def test_log_bins_have_decade_edges_and_cover_every_positive_bin():
    f = np.arange(0, 50001) / 7200.0
    edges, index = log_bins(f, per_decade=10)
    assert np.any(np.isclose(edges[:, 0], 0.01, rtol=1e-12))
    assert np.any(np.isclose(edges[:, 1], 1.0, rtol=1e-12))
    covered = np.concatenate([np.arange(s.start, s.stop) for s in index])
    assert covered.tolist() == list(range(1, f.size))        # every f > 0 once, DC left out
    for (lo, hi), s in zip(edges, index):
        assert np.all((f[s] >= lo) & (f[s] < hi))
    assert np.allclose(np.log10(edges[:, 1] / edges[:, 0]), 0.1, rtol=1e-12)


def test_log_binned_white_noise_equals_its_level_within_its_chi2_spread(rng):
    """Eight hours at 10 Hz like the simulator: every log bin of white noise (ASD level) lies
    inside the two-sided chi-square interval of its own dof (Bonferroni over the bins and
    axes, family-wise false alarm 1e-3)."""
    fs, n, level = 10.0, 288_000, 4e-13
    x = noise.white(rng, n, fs, level, 3)
    f, asd = welch_asd(x, fs)
    fc, lb, counts, _ = log_binned_asd(f, asd, per_decade=10)
    sel = (fc >= 1e-3) & (fc <= 4.0)
    nperseg, noverlap = welch_layout(n)
    nu = welch_dof(nperseg, noverlap, 3, n_bins=counts[sel])
    alpha = 1e-3 / (sel.sum() * 3)
    q = (lb[sel] / level) ** 2 * nu[:, None]
    assert np.all(q > chi2.ppf(alpha / 2, nu)[:, None])
    assert np.all(q < chi2.isf(alpha / 2, nu)[:, None])
    # and the in-band log-binned maximum is far closer to the level than the per-bin one.
    # Bounds from the chi-square laws of the dof above, each with false alarm 1e-3 over the
    # three axes: the log bins' maximum stays below the largest upper quantile (Bonferroni),
    # the per-bin maximum over the band's n Welch bins exceeds F^-1(p^(1/n')) with n' = n / 2
    # (adjacent bins correlated: half as many independent ones, the conservative side)
    band = (0.01, 1.0)
    alpha = 1e-3 / 3
    in_band = (fc >= band[0]) & (fc <= band[1])
    nu_lb = welch_dof(nperseg, noverlap, 3, n_bins=counts[in_band])
    lb_upper = level * np.sqrt(np.max(chi2.isf(alpha / in_band.sum(), nu_lb) / nu_lb))
    nu1 = welch_dof(nperseg, noverlap, 3)
    n_half = band_mask(f, band).sum() / 2.0
    max_lower = level * np.sqrt(chi2.ppf(alpha ** (1 / n_half), nu1) / nu1)
    assert lb_upper < max_lower                     # the statistics make the claim true ...
    assert np.all(band_max(fc, lb, band) < lb_upper)                  # ... and the data agree
    assert np.all(band_max(f, asd, band) > max_lower)


def test_exact_bin_law_and_band_maximum_against_white_noise_monte_carlo(rng):
    """P(one bin > t) from the exact law (welch_bin_weights) and P(band max > t) over the
    band's bins treated as independent, against seeded white-noise records (binomial
    5-sigma tolerances); the scaled chi-square of welch_dof has the lighter tail."""
    n, records = 28_800, 600
    x = _white_records(rng, n, records)
    f, asd = welch_asd(x, 10.0)
    nperseg, noverlap = welch_layout(n)
    m = band_mask(f, (0.01, 1.0))
    n_in = int(m.sum())
    w = welch_bin_weights(nperseg, noverlap, 3)
    t = 2.05                                            # P(band max > t) near 1/2
    p_bin, p_any = exceedance_probability(1.0, t, n_in, weights=w)
    hits = asd[m] > t
    trials = hits.size / 2.0                            # adjacent bins correlated: half as many
    assert np.mean(hits) == pytest.approx(p_bin, abs=5 * np.sqrt(p_bin / trials))
    frac = np.mean(hits.any(axis=0))
    assert frac == pytest.approx(p_any, abs=5 * np.sqrt(p_any * (1 - p_any) / records))
    p_chi2, _ = exceedance_probability(1.0, t, n_in, dof=welch_dof(nperseg, noverlap, 3))
    assert p_chi2 < p_bin


def test_weighted_exponential_sf_reduces_to_chi2_and_refuses_clusters():
    """Equal weights 1/K: chi2 with 2K dof (analytic); a two-term hypoexponential by hand."""
    x = np.array([0.5, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(weighted_exponential_sf(x, [1 / 3] * 3), chi2.sf(6 * x, 6),
                               rtol=1e-12)
    a, b = 0.7, 0.3
    np.testing.assert_allclose(weighted_exponential_sf(x, [a, b]),
                               (a * np.exp(-x / a) - b * np.exp(-x / b)) / (a - b), rtol=1e-12)
    with pytest.raises(ValueError, match="partly clustered"):
        weighted_exponential_sf(1.0, [0.5, 0.25, 0.25 * (1 + 1e-6)])
