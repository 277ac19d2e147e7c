"""``[synthesis] method = "dk"`` through ``mgrs-design design`` and ``check``.

Sources: the D-K record of :meth:`mgrs_design.hinf.dk.DKResult.record`; every norm of the
exported design recomputed independently from the file's matrices with SLICOT AB13DD
(``control.linfnorm``); the CLI's documented exit statuses (a user's mistake is one line naming
file and key, exit 2); the house rule that the same inputs give byte-identical artifacts.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import control as ct
import numpy as np
import pytest

from mgrs_design.artifact.designset import design_set_files
from mgrs_design.cli import main
from mgrs_design.commands.design import format_summary
from mgrs_design.errors import InputError
from mgrs_design.robust.dk_design import design_loops, rebuild_failures, synthesize_dk
from mgrs_design.synthesis.design import load_inputs, synthesize

REPO = Path(__file__).resolve().parents[1]
# one K step after the H-infinity design, scalings of order <= 2: the shortest D-K design
_DK = '\n[synthesis]\nmethod = "dk"\nmax_iter = 1\nmax_order = 2\n'


def _project(root: Path, extra: str) -> Path:
    shutil.copytree(REPO / "weights", root / "weights")
    shutil.copytree(REPO / "designs", root / "designs")
    pitch = root / "weights" / "pitch.toml"
    pitch.write_text(pitch.read_text() + extra)
    return root


@pytest.fixture(scope="module")
def dk_project(tmp_path_factory):
    root = _project(tmp_path_factory.mktemp("dk"), _DK)
    rc = main(["design", "pitch", "--root", str(root)])
    return root, rc


def test_dk_weight_file_makes_a_design_whose_artifact_holds_the_dk_history(dk_project):
    root, rc = dk_project
    assert rc == 0
    doc = json.loads((root / "designs" / "pitch.json").read_text())
    dk = doc["metrics"]["mu_synthesis"]
    its = dk["iterations"]
    assert [it["index"] for it in its] == [0, 1]            # max_iter = 1: one K step after 0
    assert set(its[0]["scaling_orders"]) == {0}             # iteration 0: D = I
    assert max(its[1]["scaling_orders"]) <= 2 and its[1]["scaling_orders"][-1] == 0
    assert len(its[1]["scaling_orders"]) == dk["channels"] + 1     # + the performance block
    assert dk["mu"] == min(it["peak_mu"] for it in its)
    assert its[dk["best_iteration"]]["peak_mu"] == dk["mu"]
    assert isinstance(dk["converged"], bool) and dk["stop_reason"]
    assert dk["exported_peak_mu"] > 0
    assert doc["metrics"]["controller_states_full"] == its[dk["best_iteration"]][
        "controller_order"]


def test_dk_designs_exported_controller_closes_a_certified_loop(dk_project):
    root, _ = dk_project
    doc = json.loads((root / "designs" / "pitch.json").read_text())
    gp, Kc = doc["generalized_plant"], doc["controller"]["continuous"]
    P = ct.ss(*(np.asarray(gp[k], dtype=float) for k in "ABCD"))
    K = ct.ss(*(np.asarray(Kc[k], dtype=float) for k in "ABCD"))
    CL = P.lft(K, gp["n_control"], gp["n_measurement"])
    assert np.all(np.linalg.eigvals(CL.A).real < 0)
    gamma = float(ct.linfnorm(CL)[0])                       # AB13DD, not our engine
    assert doc["gamma"] == pytest.approx(gamma, rel=1e-6) and gamma < 1.0
    assert doc["metrics"]["controller_states"] == K.nstates


def test_check_accepts_the_dk_design(dk_project):
    root, _ = dk_project
    assert main(["check", "--no-certificate", "--root", str(root)]) == 0


def test_dk_design_is_byte_identical_when_made_again(dk_project):
    root, _ = dk_project
    made = design_loops(["pitch"], root, write=False)
    files = design_set_files([doc for _, doc, _ in made])
    assert files["pitch.json"].encode("utf-8") == (root / "designs" / "pitch.json").read_bytes()
    assert files["pitch.h"].encode("utf-8") == (root / "designs" / "pitch.h").read_bytes()


def test_a_bad_method_is_one_line_naming_the_file_and_key_and_exit_2(tmp_path, capsys):
    root = _project(tmp_path, '\n[synthesis]\nmethod = "musyn"\n')
    before = (root / "designs" / "pitch.json").read_bytes()
    assert main(["design", "pitch", "--root", str(root)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1, err
    assert "[synthesis] method" in err[0] and "pitch.toml" in err[0] and "musyn" in err[0]
    assert (root / "designs" / "pitch.json").read_bytes() == before


def test_the_h_infinity_pipeline_refuses_a_dk_file_with_its_default_engine(tmp_path):
    root = _project(tmp_path, _DK)
    with pytest.raises(InputError) as exc:
        synthesize(load_inputs("pitch", root))
    assert exc.value.key == "[synthesis] method" and exc.value.source.endswith("pitch.toml")


def test_dk_stopped_by_its_iteration_bound_says_it_did_not_converge(tmp_path):
    root = _project(tmp_path, '\n[synthesis]\nmethod = "dk"\nmax_iter = 0\n')
    dk = synthesize_dk(load_inputs("pitch", root)).metrics["mu_synthesis"]
    assert len(dk["iterations"]) == 1 and not dk["converged"]
    assert "max_iter=0" in dk["stop_reason"]
    line = format_summary({"loop": "pitch", "gamma": 0.5, "peak_frequency_hz": 1e-3,
                           "metrics": {"mu_synthesis": dk}})
    assert "NOT converged" in line and f"{dk['iterations'][0]['peak_mu']:.4g}" in line


def test_check_rebuild_accepts_the_dk_design(dk_project):
    root, _ = dk_project
    assert rebuild_failures(root, ["pitch"]) == []
    assert main(["check", "--no-certificate", "--root", str(root), "--rebuild"]) == 0
