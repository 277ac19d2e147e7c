"""``check`` recomputes every figure a design stores: an edited figure fails, naming its key.

Each case edits one stored figure of a copy of the committed ``designs/pitch.json`` and reseals
the set (the header regenerated, ``SHA256SUMS`` rewritten: a tamperer who covers his tracks,
so that only the recomputation can tell), then runs the gate on that design and asserts that it
fails with a line naming the edited key. The unedited copy passes the same gate
(``test_the_unedited_copy_passes_every_figure_check``), so each failure is the edit's.
"""

from __future__ import annotations

import json

import pytest

from mgrs_design.artifact import read_design, write_header
from mgrs_design.artifact.outputset import MANIFEST_NAME, manifest_text
from mgrs_design.certification.gate import check_design
from mgrs_design.cli import main
from mgrs_design.commands._progress import without_progress
from mgrs_design.errors import ArtifactError
from mgrs_design.inputs.mission import load_mission

from helpers import copy_project

LOOPS = ("drag_free", "pitch", "roll_yaw")


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    return copy_project(tmp_path_factory.mktemp("figures"))


@pytest.fixture
def root(project, tmp_path):
    import shutil

    shutil.copytree(project / "weights", tmp_path / "weights")
    shutil.copytree(project / "designs", tmp_path / "designs")
    return tmp_path


def _seal(root) -> None:
    d = root / "designs"
    files = {f"{lp}{e}": (d / f"{lp}{e}").read_bytes() for lp in LOOPS for e in (".json", ".h")}
    (d / MANIFEST_NAME).write_text(manifest_text(files))


def _edit(root, edit, loop: str = "pitch"):
    p = root / "designs" / f"{loop}.json"
    doc = json.loads(p.read_text())
    edit(doc)
    p.write_text(json.dumps(doc, indent=2))
    write_header(p.with_suffix(".h"), read_design(p))
    _seal(root)
    return p


def _fails(root, loop: str = "pitch") -> list[str]:
    from mgrs_design.artifact.outputset import load_manifest

    mission = load_mission(root / "weights" / "mission.toml")
    fails, _ = check_design(root / "designs" / f"{loop}.json", root, mission,
                            manifest=load_manifest(root / "designs")["files"])
    return fails


def _scale(key: str, factor: float):
    def edit(doc):
        doc["metrics"][key] *= factor
    return edit


def _set(key: str, value, where: str = "metrics"):
    def edit(doc):
        (doc[where] if where else doc)[key] = value
    return edit


def test_the_unedited_copy_passes_every_figure_check(root):
    assert _fails(root) == []


# one edit per stored figure: (what is edited, the key the failure must name)
EDITS = {
    "discrete_stable": (_set("discrete_stable", False), "metrics.discrete_stable"),
    "stable": (_set("stable", False), "metrics.stable"),
    "controller_states": (_set("controller_states", 3), "metrics.controller_states"),
    "plant_states": (_set("plant_states", 11), "metrics.plant_states"),
    "in_band_index": (_scale("in_band_index", 1.0001), "metrics.in_band_index"),
    "s_bandwidth_hz": (_scale("s_bandwidth_hz", 1.0001), "metrics.s_bandwidth_hz"),
    "t_bandwidth_hz": (_scale("t_bandwidth_hz", 0.9999), "metrics.t_bandwidth_hz"),
    "lower_bound_hz": (_scale("lower_bound_hz", 1.0001), "metrics.lower_bound_hz"),
    "rate_norm": (_scale("rate_norm", 1.0001), "metrics.rate_norm"),
    "in_band_implied_asd": (_scale("in_band_implied_asd", 0.9999),
                            "metrics.in_band_implied_asd"),
    "peak_s": (_scale("peak_s", 1.0001), "metrics.peak_s"),
    "peak_t": (_scale("peak_t", 1.0001), "metrics.peak_t"),
    "s_max_in_band": (_scale("s_max_in_band", 1.0001), "metrics.s_max_in_band"),
    "t_max_in_band": (_scale("t_max_in_band", 1.0001), "metrics.t_max_in_band"),
    "n_norm": (_scale("n_norm", 1.0001), "metrics.n_norm"),
    "max_inverse_wp_in_band": (_scale("max_inverse_wp_in_band", 1.0001),
                               "metrics.max_inverse_wp_in_band"),
    "top-level peak_frequency_hz": (_set("peak_frequency_hz", 0.3, where=""),
                                    "peak_frequency_hz"),
    "metrics.peak_frequency_hz": (_set("peak_frequency_hz", 0.3), "metrics.peak_frequency_hz"),
    "peak_s_hz": (_scale("peak_s_hz", 2.0), "metrics.peak_s_hz"),
    "peak_t_hz": (_scale("peak_t_hz", 0.5), "metrics.peak_t_hz"),
    "rate_peak_hz": (_scale("rate_peak_hz", 3.0), "metrics.rate_peak_hz"),
    "discrete_peak_frequency_hz": (_set("discrete_peak_frequency_hz", 0.3),
                                   "metrics.discrete_peak_frequency_hz"),
    "discrete_spectral_radius": (_set("discrete_spectral_radius", 0.99999),
                                 "metrics.discrete_spectral_radius"),
    "discrete_gamma_sweep": (_scale("discrete_gamma_sweep", 1.0001),
                             "metrics.discrete_gamma_sweep"),
    "norm_solver": (_set("norm_solver", "frequency sweep"), "metrics.norm_solver"),
    "in_band_frequency_hz": (_set("in_band_frequency_hz", 0.5),
                             "metrics.in_band_frequency_hz"),
    "in_band_frequency_hz out of the band": (_set("in_band_frequency_hz", 5.0),
                                             "metrics.in_band_frequency_hz"),
    "in_band_row": (_set("in_band_row", "z_u_x"), "metrics.in_band_row"),
    "out_of_band_peak_row": (_set("out_of_band_peak_row", "z_e_theta"),
                             "metrics.out_of_band_peak_row"),
    "out_of_band_peak_hz": (_scale("out_of_band_peak_hz", 1.5), "metrics.out_of_band_peak_hz"),
    "margin_gain_db": (_scale("margin_gain_db", 1.001), "metrics.margin_gain_db"),
    "margin_phase_deg": (_scale("margin_phase_deg", 1.001), "metrics.margin_phase_deg"),
    "margin_delay_s": (_scale("margin_delay_s", 1.001), "metrics.margin_delay_s"),
    "margin_disk_input_alpha": (_scale("margin_disk_input_alpha", 1.001),
                                "metrics.margin_disk_input_alpha"),
    "gamma_full_order below the engine's lower bound": (
        _scale("gamma_full_order", 0.99), "metrics.gamma_full_order"),
    "gamma_full_order breaking the reduction rule": (
        _scale("gamma_full_order", 0.995), "metrics.gamma_full_order"),
    "gamma_lower above gamma_upper": (_scale("gamma_lower", 1.01), "metrics.gamma_lower"),
    "gamma_engine below the engine's feasible level": (_scale("gamma_engine", 0.99),
                                                       "metrics.gamma_engine"),
    "controller_states_full": (_set("controller_states_full", 12),
                               "metrics.reduction.order_full"),
    "version": (_set("version", "0.0.9", where="provenance"), "provenance.version"),
}


def _reduction(key, value):
    def edit(doc):
        doc["metrics"]["reduction"][key] = value
    return edit


EDITS["reduction.order"] = (_reduction("order", 6), "metrics.reduction.order")
EDITS["reduction.error_bound"] = (_reduction("error_bound", 1e-3), "metrics.reduction.error_bound")
EDITS["reduction.hankel_singular_values"] = (
    _reduction("hankel_singular_values", [1.0, 0.5]), "metrics.reduction.hankel_singular_values")


@pytest.mark.parametrize("case", sorted(EDITS))
def test_an_edited_stored_figure_fails_the_gate_naming_its_key(root, case):
    edit, key = EDITS[case]
    path = _edit(root, edit)
    fails = _fails(root)
    assert any(line.startswith(f"{path}: {key}:") for line in fails), fails


def test_a_peak_frequency_anywhere_on_the_plateau_of_its_peak_passes(root):
    # the stored frequency of a peak is checked by the gain there: the pitch loop's N peaks on
    # a low-frequency plateau, so a nearby frequency on the plateau is as good a witness
    doc = json.loads((root / "designs" / "pitch.json").read_text())
    f = doc["peak_frequency_hz"]
    _edit(root, _set("peak_frequency_hz", f * (1 + 1e-4), where=""))
    assert [x for x in _fails(root) if ": peak_frequency_hz:" in x] == []


def test_a_duplicate_key_in_a_design_file_is_refused_naming_it(root):
    p = root / "designs" / "pitch.json"
    text = p.read_text()
    p.write_text(text.replace('\n  "gamma": ', '\n  "gamma": 0.9999,\n  "gamma": ', 1))
    _seal(root)
    with pytest.raises(ArtifactError, match=r"pitch\.json: gamma: expected each key once"):
        _fails(root)


def test_check_with_a_duplicate_key_exits_2_with_one_line(root, capsys):
    p = root / "designs" / "pitch.json"
    p.write_text(p.read_text().replace('\n  "gamma": ', '\n  "gamma": 0.9999,\n  "gamma": ', 1))
    _seal(root)
    rc = main(["check", "--no-certificate", "--root", str(root)])
    err = without_progress(capsys.readouterr().err)
    assert rc == 2
    assert [e for e in err if "pitch.json" in e] == [
        f"mgrs-design check: error: {p}: gamma: expected each key once in a JSON object, "
        "found it twice"]


def test_check_names_an_edited_figure_on_the_command_line(root, capsys):
    path = _edit(root, _set("controller_states", 3))
    rc = main(["check", "--no-certificate", "--root", str(root)])
    err = without_progress(capsys.readouterr().err)
    assert rc == 1
    assert any(e.startswith(f"mgrs-design check: FAIL: {path}: metrics.controller_states: "
                            "expected 7 (the states of controller.continuous), found 3")
               for e in err), err


# -- check --json ----------------------------------------------------------------------------
def test_check_json_is_one_object_with_a_verdict_per_loop(root, capsys):
    rc = main(["check", "--no-certificate", "--root", str(root), "--json"])
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert rc == 0 and doc["passed"] is True and doc["status"] == 0
    assert {k: v["verdict"] for k, v in doc["loops"].items()} == dict.fromkeys(LOOPS, "pass")
    assert all(v["failures"] == [] for v in doc["loops"].values()) and doc["failures"] == []
    assert sum(line.startswith("ok ") for line in cap.err.splitlines()) == 3


def test_check_json_names_a_failing_loop_and_its_failures(root, capsys):
    path = _edit(root, _set("controller_states", 3))
    (root / "designs" / "roll_yaw.json").unlink()
    rc = main(["check", "--no-certificate", "--root", str(root), "--json"])
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert rc == 1 and doc["passed"] is False and doc["status"] == 1
    assert doc["loops"]["drag_free"]["verdict"] == "pass"
    assert doc["loops"]["roll_yaw"]["verdict"] == "missing"
    pitch = doc["loops"]["pitch"]
    assert pitch["verdict"] == "fail"
    assert any(f.startswith(f"{path}: metrics.controller_states:") for f in pitch["failures"])
    # the failures are on stderr too, one FAIL line each
    fails = [e for e in cap.err.splitlines() if e.startswith("mgrs-design check: FAIL: ")]
    assert len(fails) == len(pitch["failures"]) + len(doc["loops"]["roll_yaw"]["failures"]) + \
        len(doc["failures"])


def test_check_json_reports_an_unreadable_design_with_status_2(root, capsys):
    p = root / "designs" / "pitch.json"
    p.write_text(p.read_text().replace('\n  "gamma": ', '\n  "gamma": 0.9999,\n  "gamma": ', 1))
    _seal(root)
    rc = main(["check", "--no-certificate", "--root", str(root), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 2 and doc["status"] == 2
    assert doc["loops"]["pitch"]["verdict"] == "unreadable"
    assert "gamma: expected each key once" in doc["loops"]["pitch"]["error"]


def test_a_spectral_radius_edited_below_its_conditioning_bound_passes_and_above_fails(root):
    # the tolerance is the eigenvalue's perturbation bound plus 1e-6 of the distance to 1:
    # an edit of 1e-13 (rounding of another LAPACK path) passes, one of 1e-9 does not
    doc = json.loads((root / "designs" / "pitch.json").read_text())
    rho = doc["metrics"]["discrete_spectral_radius"]
    _edit(root, _set("discrete_spectral_radius", rho - 1e-13))
    assert [x for x in _fails(root) if "discrete_spectral_radius" in x] == []
    _edit(root, _set("discrete_spectral_radius", rho - 1e-9))
    assert any("metrics.discrete_spectral_radius:" in x for x in _fails(root))


@pytest.mark.parametrize("loop, case", [
    ("drag_free", "rate_norm on a loop without N_rate"),
    ("drag_free", "out_of_band_peak_hz with the peak in the band"),
    ("drag_free", "s_bandwidth_hz"),
    ("roll_yaw", "controller_states"),
    ("roll_yaw", "peak_t_hz"),
])
def test_the_other_loops_refuse_an_edited_figure_too(root, loop, case):
    edit, key = {
        "rate_norm on a loop without N_rate": (_set("rate_norm", 1e-6), "metrics.rate_norm"),
        "out_of_band_peak_hz with the peak in the band": (_set("out_of_band_peak_hz", 0.5),
                                                          "metrics.out_of_band_peak_hz"),
        "s_bandwidth_hz": (_scale("s_bandwidth_hz", 1.0001), "metrics.s_bandwidth_hz"),
        "controller_states": (_set("controller_states", 24), "metrics.controller_states"),
        "peak_t_hz": (_scale("peak_t_hz", 3.0), "metrics.peak_t_hz"),
    }[case]
    path = _edit(root, edit, loop)
    fails = _fails(root, loop)
    assert any(line.startswith(f"{path}: {key}:") for line in fails), fails


@pytest.mark.parametrize("loop", ["drag_free", "roll_yaw"])
def test_the_other_unedited_loops_pass_every_figure_check(root, loop):
    assert _fails(root, loop) == []


def test_figure_rtol_loosens_the_figure_comparison_on_the_command_line(root, capsys):
    path = _edit(root, _scale("s_bandwidth_hz", 1.0001))
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    assert any(f"{path}: metrics.s_bandwidth_hz:" in e
               for e in without_progress(capsys.readouterr().err))
    assert main(["check", "--no-certificate", "--root", str(root), "--figure-rtol", "1e-3"]) == 0
    capsys.readouterr()


@pytest.mark.parametrize("block", ["generalized_plant", "generalized_plant_discrete"])
def test_a_stored_plant_other_than_the_inputs_give_is_refused(root, block):
    def edit(doc):
        A = doc[block]["A"]
        i, j = max(((i, j) for i in range(len(A)) for j in range(len(A))),
                   key=lambda ij: abs(A[ij[0]][ij[1]]))
        A[i][j] *= 1.0 + 1e-6
    path = _edit(root, edit)
    fails = _fails(root)
    assert any(line.startswith(f"{path}: {block}.A[") and "the plant built from the "
               "design's inputs" in line for line in fails), fails
