"""Every figure read as a design review reads it, on the matplotlib Figure each function returns:
each requirement line present where it applies, labelled with its value and source; legends
outside the data; no series drawn on top of another indistinguishably (same data and style, or
hidden in the rendered pixels). The checks themselves are shown failing on mutated figures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import ROOT
from mgrs_design.plots.panels import legend_outside, new_figure
from mgrs_design.plots.review import (REQUIREMENT_GID, duplicate_series, hidden_series,
                                      legend_overlaps, requirement_lines, review)


def _labels(fig) -> list[str]:
    return [r.label for r in requirement_lines(fig)]


def _two_series(*, second_style: str = "-", second_color: str = "C0", same_data: bool = True):
    fig = new_figure(6.0, 3.5)
    ax = fig.subplots()
    x = np.linspace(0.0, 1.0, 200)
    ax.plot(x, np.sin(6 * x), "-", color="C0", lw=1.5, label="continuous")
    y = np.sin(6 * x) if same_data else np.cos(6 * x)
    ax.plot(x, y, second_style, color=second_color, lw=1.5, label="discrete")
    ax.set_title("two series")
    legend_outside(ax)
    return fig


# -- the checks can fail ------------------------------------------------------------------------
def test_two_identical_series_in_the_same_style_are_flagged():
    fig = _two_series()
    assert any("same data in the same style" in p for p in duplicate_series(fig))
    hidden = hidden_series(fig)         # each copy adds nothing the other does not draw
    assert len(hidden) == 2 and all("is hidden under other series" in p for p in hidden)
    assert review(fig) != []


def test_a_same_coloured_copy_drawn_over_a_series_hides_it_whatever_its_colour_is_called():
    """Different colour names, one colour: the lower series is hidden under the upper one."""
    fig = _two_series(second_color="#1f77b4")          # C0 spelled out
    assert duplicate_series(fig) != [] and hidden_series(fig) != []


def test_tiny_values_are_compared_as_themselves_not_against_an_absolute_floor():
    """Two spectra of order 1e-13 that differ by a factor 2, same style: not duplicates."""
    fig = new_figure(5.0, 3.0)
    ax = fig.subplots()
    f = np.logspace(-3, 0, 50)
    ax.loglog(f, 1e-13 / f, "-", color="C0", label="a")
    ax.loglog(f, 2e-13 / f, "-", color="C0", label="b")
    legend_outside(ax)
    assert duplicate_series(fig) == []
    ax.loglog(f, 1e-13 / f, "-", color="C0", label="a again")
    assert len(duplicate_series(fig)) == 1


def test_identical_data_in_distinct_styles_passes():
    fig = _two_series(second_style="--", second_color="C1")
    assert duplicate_series(fig) == [] and hidden_series(fig) == []


def test_a_legend_over_the_data_is_flagged_and_one_beside_it_is_not():
    fig = _two_series(second_style="--", second_color="C1", same_data=False)
    assert legend_overlaps(fig) == []
    fig.axes[0].legend(loc="center")
    (problem,) = legend_overlaps(fig)
    assert "legend covers the data area" in problem


def test_a_requirement_line_without_value_or_source_is_flagged():
    fig = new_figure(5.0, 3.0)
    ax = fig.subplots()
    ax.plot([0, 1], [0, 2], label="data")
    ax.axhline(1.0, gid=REQUIREMENT_GID, label="requirement")
    ax.axhline(1.5, gid=REQUIREMENT_GID, label="eq. (18): r_c ASD <= 1e-07 m/rtHz in B")
    legend_outside(ax)
    problems = review(fig, expected_requirements=3)
    assert any("'requirement' names no a value and no a source" in p for p in problems)
    assert any("expected 3 requirement lines, found 2" in p for p in problems)
    assert not any("eq. (18)" in p for p in problems)


# -- margins ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def margins():
    from mgrs_design.inputs.mission import load_mission
    return load_mission(ROOT / "weights" / "mission.toml").margins


def test_drag_free_margins_figure_draws_the_input_requirement_only_on_the_input_margin(margins):
    """The both-at-once disk margin (about 0.38 on drag-free) carries no requirement line: the
    mission requires only the input margin; every curve is visible and legends are outside."""
    from mgrs_design.plots.margins import margins_figure

    doc = json.loads((ROOT / "designs" / "drag_free.json").read_text())
    fig = margins_figure(doc, margins)
    assert review(fig, expected_requirements=3) == []
    disk_in, disk_out, disk_both = fig.axes[:3]
    assert [r.axes_title.split("\n")[0] for r in requirement_lines(fig)] == [
        "drag_free: disk margin at the plant input",
        "drag_free (continuous): loop at a time, input channels",
        "drag_free (continuous): loop at a time, output channels"]
    assert "[margins] disk_input_alpha = 0.5" in _labels(fig)[0]
    assert "gain_margin_db = 6" in _labels(fig)[1] and "phase_margin_deg = 30" in _labels(fig)[1]
    both = doc["metrics"]["margins"]["continuous"]["disk_both"]["alpha"]
    assert both < 0.5 and "no requirement in [margins]" in disk_both.get_title()
    assert "met" in disk_in.get_title() and "NOT" not in disk_in.get_title()


# -- Monte Carlo ------------------------------------------------------------------------------
def test_monte_carlo_figure_labels_each_requirement_with_its_value_and_source(rng):
    from mgrs_design.plots.robustness import loop_figure_of
    from mgrs_design.robust.loop_mc import Requirements

    n = 400
    metrics = {"hinf": rng.uniform(0.4, 1.1, n), "in_band_index": rng.uniform(0.2, 0.8, n),
               "disk_alpha": rng.uniform(0.55, 0.85, n),
               "delay_margin_s": rng.uniform(10.0, 16.0, n)}
    fig = loop_figure_of(metrics, requirements=Requirements(1.0, 0.5, 1.0), loop="pitch",
                         title="pitch")
    assert review(fig, expected_requirements=4) == []
    hinf, band, disk, delay = _labels(fig)
    assert "||N||inf < 1" in hinf and "eq. (23)" in hinf
    assert "in B" in band and "eq. (18)" in band and "not gated" in band
    assert "[margins] disk_input_alpha = 0.5" in disk
    assert "[margins] delay_margin_samples" in delay and "= 1 s" in delay
    n_below = int(np.sum(metrics["hinf"] < 1.0))
    assert f"{n_below} of {n} below 1" in fig.axes[0].get_title()


def test_monte_carlo_figure_of_a_model_without_margin_requirements_draws_no_margin_line(rng):
    """The paper's Sec. 6.2 model requires stability and ||N||inf < 1 only: the margins are
    drawn as reported, with no requirement line."""
    from mgrs_design.plots.robustness import loop_figure_of
    from mgrs_design.robust.loop_mc import Requirements

    n = 200
    metrics = {k: rng.uniform(0.5, 1.5, n) for k in ("hinf", "in_band_index", "disk_alpha",
                                                       "delay_margin_s")}
    fig = loop_figure_of(metrics, requirements=Requirements(1.0, None, None), loop="drag_free")
    assert review(fig, expected_requirements=2) == []
    assert all("no requirement in this model" in ax.get_xlabel() for ax in fig.axes[2:4])


def test_monte_carlo_figure_draws_the_certificate_over_frequency_against_one(rng):
    """With a mixed-mu certificate the figure adds its bounds over frequency: the upper bounds of
    mu_RS and mu_RP, the complex bound, the lower bounds, and the line 1 of the main-loop
    theorem (a requirement line the review counts)."""
    from mgrs_design.plots.robustness import loop_figure_of
    from mgrs_design.robust.loop_mc import Requirements

    n = 100
    metrics = {k: rng.uniform(0.5, 0.9, n) for k in ("hinf", "in_band_index", "disk_alpha",
                                                       "delay_margin_s")}
    f = [0.0, 1e-4, 1e-3, 1e-2, 1e-1]
    over = {"frequency_hz": f, "mu_rs_upper": [0.3, 0.5, 0.7, 0.9, 0.4],
            "mu_rp_upper": [0.5, 0.6, 0.8, 0.95, 0.7], "mu_rp_complex": [0.9, 1.4, 2.0, 6.0, 1.1],
            "mu_rp_lower": [{"frequency_hz": 1e-2, "mu_rp_lower": 0.94, "mu_rp_upper": 0.95,
                             "gap": 0.95 / 0.94}]}
    fig = loop_figure_of(metrics, requirements=Requirements(1.0, 0.5, 1.0), loop="roll_yaw",
                         certificate={"mu_over_frequency": over})
    assert review(fig, expected_requirements=5) == []
    mu = fig.axes[-1]
    assert mu.get_xscale() == "log" and mu.get_ylim()[1] == pytest.approx(3.0)
    labels = [t.get_text() for t in mu.get_legend().get_texts()]
    assert any("upper bound of mu_RP" in t for t in labels)
    assert any("lower bound of mu_RP" in t for t in labels)
    assert any("main-loop theorem" in t for t in labels)
    assert len(mu.lines) == 5


# -- the validation run -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def requirements():
    from mgrs_design.inputs.mission import load_mission
    return load_mission(ROOT / "weights" / "mission.toml").requirements


def test_gated_asd_figure_shows_all_three_angles_and_each_requirement(requirements):
    from mgrs_design.plots.simulation import requirement_asd_figure

    g = np.random.default_rng(7)
    fs, n = 10.0, 2 ** 14
    r_c = 1e-8 * g.standard_normal((n, 3))
    angles = 1e-4 * g.standard_normal((n, 3))
    angles[:, 2] = angles[:, 1]          # roll = yaw: still two visible series
    rates = 1e-6 * g.standard_normal((n, 3))
    fig = requirement_asd_figure(fs, r_c, angles, rates, segments=3, per_decade=10,
                                 requirements=requirements, band_hz=requirements.band_hz,
                                 title="gated")
    assert review(fig, expected_requirements=3) == []
    rc, angle, rate = _labels(fig)
    assert rc.startswith("eq. (18)") and "1e-07 m/rtHz" in rc
    assert angle.startswith("eq. (27)") and "0.1 rad/rtHz" in angle
    assert rate.startswith("eq. (27)") and "rad/s/rtHz" in rate
    names = [ln.get_label() for ln in fig.axes[1].get_lines() if ln.get_gid() is None]
    assert names == ["pitch theta", "roll phi", "yaw psi"]
    req_line = next(ln for ln in fig.axes[0].get_lines() if ln.get_gid() == REQUIREMENT_GID)
    assert list(req_line.get_xdata()) == list(requirements.band_hz)     # over B only


def test_thrust_figure_is_one_panel_per_thruster_with_both_bounds():
    from mgrs_design.plots.simulation import thrust_figure

    g = np.random.default_rng(3)
    t_h = np.linspace(0.0, 1.0, 6000)
    thrust = 10.0 + 3.0 * g.standard_normal((t_h.size, 9))
    thrust[:, 4] = thrust[:, 3]                        # two equal thrusters: separate panels
    fig = thrust_figure(t_h, np.clip(thrust, 1.0, 55.0), 500, 1.0, 55.0, title="thrust")
    panels = [ax for ax in fig.axes if ax.axison]
    assert len(panels) == 9
    assert review(fig, expected_requirements=18) == []
    assert all("max_thrust_n = 55 uN" in lab or "min_thrust_n = 1 uN" in lab
               for lab in _labels(fig))
    assert all(lab.endswith("weights/mission.toml)") for lab in _labels(fig))


def test_residual_asd_figure_draws_the_requirement_over_the_band_in_each_axis(requirements):
    from mgrs_design.plots.simulation import residual_asd_figure

    g = np.random.default_rng(5)
    f = np.linspace(0.0, 5.0, 4001)
    asd = 4e-13 * (1.0 + 0.3 * g.standard_normal((f.size, 3)) ** 2)
    fig = residual_asd_figure(f, asd, 10, requirements.residual_acceleration_m_s2_rthz,
                              requirements.band_hz, 3.4e-4, title="residual")
    assert review(fig, expected_requirements=3) == []
    assert all("[requirements] residual acceleration" in lab and "1e-12" in lab
               for lab in _labels(fig))


def test_budget_figure_requirements_and_legends(requirements):
    from mgrs_design.plots.budget import budget_figure

    f = np.logspace(-3, 0.7, 60)
    shape = np.ones((f.size, 3))
    report = {"f_hz": f.tolist(), "band_hz": list(requirements.band_hz),
              "sources": ["thruster", "doss"],
              "projected": {"thruster": {"rc": (3e-8 * shape).tolist(),
                                         "residual": (2e-13 * shape).tolist()},
                            "doss": {"rc": (2e-8 * shape).tolist(),
                                     "residual": (3e-13 * shape).tolist()}},
              "measured": {"total": {"rc": (3.6e-8 * shape).tolist(),
                                     "residual": (3.6e-13 * shape).tolist()}},
              "requirement": {"rc": requirements.control_error_m_rthz,
                              "residual": requirements.residual_acceleration_m_s2_rthz},
              "estimator": {"hours": 1.0, "seed": 0}}
    fig = budget_figure(report, 0)
    assert review(fig, expected_requirements=2) == []
    rc, residual = _labels(fig)
    assert rc.startswith("eq. (18): r_c ASD <= 1e-07 m/rtHz in B")
    assert residual.startswith("[requirements] residual acceleration <= 1e-12")


def test_attribution_figure_keeps_a_run_equal_to_the_baseline_visible():
    """A term whose removal changes nothing: the two envelopes coincide and both stay seen."""
    from mgrs_design.plots.attribution import attribution_figure

    g = np.random.default_rng(11)
    t = np.linspace(0.0, 8 * 3600.0, 30000)
    r = 1e-7 * g.standard_normal((t.size, 3))
    e = 1e-4 * g.standard_normal((t.size, 3))
    trace = (t, r, t, e, 1000, 1000)
    summary = {"rc_steady_max_m": [1e-7] * 3, "euler_steady_max_deg": [0.005] * 3}
    run = {"summary": summary, "yaw_offset_deg": 0.001}
    report = {"runs": {"all": run, "erp": run}, "hours": 8.0, "seed": 0, "controller": "json",
              "offset_fraction": 0.25}
    fig = attribution_figure(report, {"all": trace, "erp": trace}, "erp")
    assert review(fig, expected_requirements=0) == []


# -- the design figures -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def design_specs():
    from mgrs_design.artifact import read_design
    from mgrs_design.synthesis.design import load_inputs
    from mgrs_design.plots.design import LOOPS, figure_specs

    loops, inputs = {}, {}
    for loop in LOOPS:
        d = read_design(ROOT / "designs" / f"{loop}.json")
        loops[loop] = (d.P.to_statespace(), d.K.to_statespace(), d.plant_inputs,
                       d.plant_outputs)
        inputs[loop] = load_inputs(loop, ROOT)
    return figure_specs(loops, inputs)


@pytest.mark.parametrize("name, expected", [
    ("weights_drag_free.png", ["eq. (18): r_c ASD <= 1e-07 m/rtHz in B"]),
    ("weights_attitude.png", ["eq. (27): angle ASD <= 0.1 rad/rtHz in B",
                              "Sec. 6.3 relaxed bound"]),
    ("sv_drag_free.png", []),
    ("sv_attitude.png", ["eq. (27): rate ASD <= 0.0001 rad/s/rtHz in B"] * 2),
])
def test_design_figures_pass_the_review(design_specs, name, expected):
    from mgrs_design.plots.panels import panels_figure

    panels, kw = design_specs[name]
    fig = panels_figure(panels, **kw)
    assert review(fig, expected_requirements=len(expected)) == []
    labels = _labels(fig)
    assert all(lab.startswith(e) for lab, e in zip(labels, expected)), labels


def test_equal_pitch_and_roll_yaw_weights_are_drawn_once_and_said_so(design_specs):
    """The pitch and roll/yaw noise weights are one weight in weights/*.toml: one curve, so
    neither hides under the other, labelled as both; a weight that differs keeps two curves."""
    from mgrs_design.plots.design import pair_curves
    from mgrs_design.plots.panels import Curve

    panels, _ = design_specs["weights_attitude.png"]
    noise = next(p for p in panels if p is not None and p.title.startswith("attitude noise"))
    assert [c.label for c in noise.curves] == ["|w_n| pitch = roll/yaw (one weight)"]
    f = np.logspace(-3, 0, 5)
    a, b = Curve("a", f, 1.0 / f), Curve("b", f, 2.0 / f, "--")
    assert [c.label for c in pair_curves(a, b, "same")] == ["a", "b"]
    assert [c.label for c in pair_curves(a, a, "same")] == ["same"]
