"""Design equivalence: the same design from another CPU passes, a changed design does not.

The reference designs are the committed ones; "another machine" is imitated by exact
transformations (a state similarity of the controller, as another BLAS makes a balanced
realization come out) and by measured perturbations of the size another kernel set gives
(``mgrs_design.certification.equivalence.SYSTEM_RTOL_DEFAULT``)."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from mgrs_design.certification.equivalence import SYSTEM_RTOL_DEFAULT, design_equivalence

from helpers import ROOT

LOOPS = ("drag_free", "pitch", "roll_yaw")


@pytest.fixture(scope="module")
def committed():
    return {loop: json.loads((ROOT / "designs" / f"{loop}.json").read_text()) for loop in LOOPS}


def _transform(ctrl: dict, T: np.ndarray) -> None:
    """(T^-1 A T, T^-1 B, C T, D) in place: the same transfer function."""
    A, B, C = (np.array(ctrl[k], dtype=float) for k in "ABC")
    Ti = np.linalg.inv(T)
    ctrl["A"], ctrl["B"], ctrl["C"] = (Ti @ A @ T).tolist(), (Ti @ B).tolist(), (C @ T).tolist()


@pytest.mark.parametrize("loop", LOOPS)
def test_a_design_is_equivalent_to_itself_at_zero_distance(committed, loop):
    eq = design_equivalence(committed[loop], committed[loop])
    assert eq.equivalent, eq.summary()
    assert max(eq.distances.values()) == 0.0     # each response evaluated apart: exactly 0


def test_controllers_in_other_state_coordinates_are_equivalent(committed):
    """Signs flipped and a rotation between two states (what another BLAS does to a balanced
    realization) leave the controller and every figure as they are."""
    doc = copy.deepcopy(committed["pitch"])
    rng = np.random.default_rng(7)
    for key in ("continuous", "discrete"):
        n = len(doc["controller"][key]["A"])
        Q, _ = np.linalg.qr(rng.standard_normal((2, 2)))
        T = np.diag(rng.choice([-1.0, 1.0], n))
        T[:2, :2] = Q
        _transform(doc["controller"][key], T)
    eq = design_equivalence(committed["pitch"], doc)
    assert eq.equivalent, eq.summary()
    assert 0.0 < max(eq.distances.values()) < 1e-7     # rounding only (the bound is 1e-4)


def test_a_changed_controller_is_a_different_design(committed):
    """The drag-free controller's output scaled by 1 + 1e-3 (ten times the bound): the
    distances exceed SYSTEM_RTOL_DEFAULT and the comparison names them."""
    doc = copy.deepcopy(committed["drag_free"])
    for key in ("continuous", "discrete"):
        doc["controller"][key]["C"] = (np.array(doc["controller"][key]["C"]) * 1.001).tolist()
    eq = design_equivalence(committed["drag_free"], doc)
    assert not eq.equivalent
    named = {d.quantity for d in eq.differences}
    assert any(q.startswith("controller (relative L-infinity distance") for q in named)
    assert any(q.startswith("controller_discrete (relative L-infinity distance") for q in named)
    assert eq.distances["controller"] == pytest.approx(1e-3, rel=1e-6)
    assert eq.distances["controller"] > SYSTEM_RTOL_DEFAULT


@pytest.mark.parametrize("key, factor", [
    ("gamma", 1 + 1e-5),                       # beyond the loops' distance plus two brackets
    ("metrics.margins.continuous.disk_input.alpha", 1 + 1e-4),
    ("metrics.s_bandwidth_hz", 1 - 1e-4),
    ("metrics.reduction.hankel_singular_values[0]", 1 + 1e-4),
])
def test_a_stored_figure_beyond_its_tolerance_is_named_with_both_values(committed, key, factor):
    doc = copy.deepcopy(committed["pitch"])
    node, parts = doc, key.replace("[", ".[").split(".")
    for part in parts[:-1]:
        node = node[int(part[1:-1])] if part.startswith("[") else node[part]
    last = parts[-1]
    idx = int(last[1:-1]) if last.startswith("[") else last
    stored = node[idx]
    node[idx] = stored * factor
    eq = design_equivalence(committed["pitch"], doc)
    [diff] = [d for d in eq.differences if d.quantity == key]
    assert diff.stored == stored and diff.fresh == stored * factor
    assert key in str(diff) and repr(stored) in str(diff)


def test_a_figure_within_its_tolerance_is_the_same_design(committed):
    """Moves of the size measured between kernel sets (the figures' relative differences
    were at most 2.4e-7 on margins): equivalent."""
    doc = copy.deepcopy(committed["pitch"])
    m = doc["metrics"]["margins"]["continuous"]
    m["disk_input"]["alpha"] *= 1 + 3e-7
    m["loop_at_a_time"][0]["phase_margin_deg"] *= 1 - 3e-7
    doc["metrics"]["peak_s_hz"] *= 1 + 1e-5
    assert design_equivalence(committed["pitch"], doc).equivalent


def test_the_peak_of_a_plateau_is_compared_by_value(committed):
    """roll/yaw's ||N||inf is a plateau from DC to 1 mHz (sigma_max 0.424097 at 1 nHz, 0.424070
    at 1 mHz): its peak frequency is not well defined. A stored peak anywhere on the plateau
    is the same design; a peak where the gain is well below gamma is not."""
    doc = copy.deepcopy(committed["roll_yaw"])
    assert doc["peak_frequency_hz"] == 0.0
    doc["peak_frequency_hz"] = 1e-7
    assert design_equivalence(committed["roll_yaw"], doc).equivalent
    doc["peak_frequency_hz"] = 1.0      # sigma_max(N) = 0.407 there, gamma 0.424
    eq = design_equivalence(committed["roll_yaw"], doc)
    assert [d.quantity for d in eq.differences] == ["peak_frequency_hz"]


@pytest.mark.parametrize("key, value", [
    (("provenance", "version"), "9.9.9"),
    (("metrics", "controller_states"), 6),
    (("metrics", "in_band_row"), "z_u_x"),
])
def test_exact_fields_must_match(committed, key, value):
    doc = copy.deepcopy(committed["pitch"])
    doc[key[0]][key[1]] = value
    eq = design_equivalence(committed["pitch"], doc)
    assert ".".join(key) in {d.quantity for d in eq.differences}


def test_synthesis_brackets_must_overlap(committed):
    doc = copy.deepcopy(committed["pitch"])
    m = doc["metrics"]
    width = m["gamma_upper"] - m["gamma_lower"]
    m["gamma_lower"] += 2 * width
    m["gamma_upper"] += 2 * width
    eq = design_equivalence(committed["pitch"], doc)
    assert "metrics.gamma_lower/gamma_upper" in {d.quantity for d in eq.differences}
    assert math.isfinite(width) and width > 0
