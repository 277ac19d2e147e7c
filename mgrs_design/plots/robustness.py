"""The Monte Carlo figure of one loop: histograms of the certified ||N||inf and the margins.

Drawing only (the numbers come from :mod:`mgrs_design.robust.loop_mc`); matplotlib's object
API with the Agg canvas, saved through :func:`mgrs_design.plots.panels.write_png` (no metadata,
atomic), so the same results give byte-identical PNG files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mgrs_design.plots.panels import PALETTE, legend_outside, new_figure, write_png
from mgrs_design.plots.review import REQUIREMENT_GID

__all__ = ["loop_figure", "loop_figure_of"]


def _panel(ax, values, label: str, limit: float | None, limit_label: str, color,
           *, below: bool = False) -> None:
    """One histogram with its requirement line; the title says how many samples meet it
    (``below``: the requirement is ``value < limit``, else ``value >= limit``)."""
    from matplotlib.ticker import ScalarFormatter

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    title = ""
    if v.size:
        lo, hi = float(v.min()), float(v.max())
        spread = hi - lo
        scale = max(abs(lo), abs(hi), np.finfo(float).tiny)
        if spread <= 1e-9 * scale:       # all equal to printing precision: one bar, say so
            ax.hist(v, bins=1, color=color, label="samples")
            title = f"all {v.size} samples at {lo:.6g}"
        else:
            bins = int(np.clip(np.ceil(np.sqrt(v.size)), 5, 60))
            ax.hist(v, bins=bins, color=color, label="samples")
            title = f"{v.size} samples: min {lo:.4g}, max {hi:.4g}"
    if limit is not None:
        ax.axvline(limit, color="k", ls="--", lw=1.2, label=limit_label, gid=REQUIREMENT_GID)
        if v.size:
            n = int(np.sum(v < limit) if below else np.sum(v >= limit))
            title += f"\n{n} of {v.size} {'below' if below else 'at or above'} {limit:.3g}"
    ax.set_title(title, fontsize=9)
    legend_outside(ax, where="below", fontsize=8)
    fmt = ScalarFormatter(useOffset=False)
    fmt.set_scientific(False)
    ax.xaxis.set_major_formatter(fmt)
    ax.set_xlabel(label)
    ax.set_ylabel("samples")
    ax.grid(True, alpha=0.3)


def _mu_panel(ax, over: dict) -> None:
    """The certificate's bounds over frequency: mixed-mu upper bounds of mu_RS and mu_RP, the
    complex-mu bound of mu_RP, the certified lower bounds of mu_RP, and the level 1."""
    f = np.asarray(over["frequency_hz"], dtype=float)
    pos = f > 0
    fmin = float(f[pos].min()) if np.any(pos) else 1e-6
    x = np.where(pos, f, fmin / 3.0)                 # w = 0 drawn just left of the grid
    ax.semilogx(x, over["mu_rp_complex"], color=PALETTE[3 % len(PALETTE)], lw=1.0, ls=":",
                label="complex-mu bound of mu_RP (repeated reals as independent complex)")
    ax.semilogx(x, over["mu_rs_upper"], color=PALETTE[2], lw=2.4, ls="--",
                label="mixed-mu upper bound of mu_RS")
    ax.semilogx(x, over["mu_rp_upper"], color=PALETTE[0], lw=1.4, marker=".",
                label="mixed-mu D-G upper bound of mu_RP (Fan, Tits and Doyle)")
    low = over.get("mu_rp_lower") or []
    if low:
        ax.semilogx([max(p["frequency_hz"], fmin / 3.0) for p in low],
                    [p["mu_rp_lower"] for p in low], ls="none", marker="v", ms=7,
                    color=PALETTE[1], label="certified lower bound of mu_RP (a point of the box)")
    ax.axhline(1.0, color="k", ls="--", lw=1.2, gid=REQUIREMENT_GID,
               label="1: below it, eq. (23) holds over the whole box (main-loop theorem)")
    top = max(1.2, 1.05 * max(over["mu_rp_upper"] + over["mu_rs_upper"]))
    top = max(top, min(1.05 * max(over["mu_rp_complex"]), 3.0))     # a loose bound is cut at 3
    ax.set_ylim(0.0, top)
    ax.set_xlabel("frequency [Hz] (w = 0 drawn at the left edge)")
    ax.set_ylabel("mu bound [-]")
    ax.set_title("certificate over frequency (noise at the specified levels)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    legend_outside(ax, where="below", fontsize=8)


def loop_figure_of(metrics, *, requirements, title: str = "", loop: str | None = None,
                   certificate: dict | None = None):
    """The four histograms of one loop's Monte Carlo as a Figure (:func:`loop_figure`), and
    below them the certificate's bounds over frequency when ``certificate`` (the summary's
    ``certificate``) holds ``mu_over_frequency``."""
    over = (certificate or {}).get("mu_over_frequency")
    if over:
        fig = new_figure(11.0, 13.0)
        mosaic = fig.subplot_mosaic([["a", "b"], ["c", "d"], ["mu", "mu"]],
                                    height_ratios=[1.0, 1.0, 1.1])
        axs = np.array([[mosaic["a"], mosaic["b"]], [mosaic["c"], mosaic["d"]]])
        _mu_panel(mosaic["mu"], over)
    else:
        fig = new_figure(11.0, 8.4)
        axs = fig.subplots(2, 2)
    eq = "eq. (23)" if loop in (None, "drag_free") else "eq. (23), its attitude analogue"
    delay = requirements.delay_margin_min_s
    _panel(axs[0, 0], metrics["hinf"], "certified ||N||inf [-]", requirements.hinf_max,
           f"requirement ||N||inf < {requirements.hinf_max:g} ({eq})", PALETTE[0], below=True)
    _panel(axs[0, 1], metrics["in_band_index"], "in-band index (largest z_e row norm in B) [-]",
           1.0, "index 1: the z_e ASD at 1/|w_p| in B (eq. (18) / eq. (27)\nthrough w_p); "
           "reported, bounded by ||N||inf, not gated", PALETTE[1], below=True)
    alpha = requirements.disk_alpha_min
    _panel(axs[1, 0], metrics["disk_alpha"], "disk margin alpha at the plant input [-]"
           + ("" if alpha is not None else " (no requirement in this model: reported)"), alpha,
           f"[margins] disk_input_alpha = {alpha:g} (weights/mission.toml)"
           if alpha is not None else "", PALETTE[2])
    _panel(axs[1, 1], metrics["delay_margin_s"], "delay margin [s]"
           + ("" if delay is not None else " (no requirement in this model: reported)"), delay,
           f"[margins] delay_margin_samples x dt = {delay:g} s (weights/mission.toml)"
           if delay is not None else "", PALETTE[3 % len(PALETTE)])
    fig.suptitle(title)
    return fig


def loop_figure(path: str | Path, metrics, *, requirements, title: str = "",
                loop: str | None = None, certificate: dict | None = None) -> Path:
    """Four histograms of one loop's Monte Carlo: certified ``||N||inf``, in-band index, disk
    margin alpha and delay margin, each against its requirement line (labelled with its value
    and source; the in-band index, reported and not gated, against 1). Plain tick labels (no
    offset, no scientific multiplier), so a tiny spread reads as the values themselves. With a
    mixed-mu ``certificate``, a fifth panel: its bounds over frequency."""
    return write_png(loop_figure_of(metrics, requirements=requirements, title=title, loop=loop,
                                    certificate=certificate), path)
