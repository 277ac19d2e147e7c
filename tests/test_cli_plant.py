"""``mgrs-design plant``: JSON output against the plants, one-line errors for bad mission files."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import fresh_process_output
from mgrs_design.cli import main
from mgrs_design.models import drag_free_plant, pitch_plant, roll_yaw_plant

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "weights" / "mission.toml"
BUILDERS = {"drag-free": drag_free_plant, "pitch": pitch_plant, "roll-yaw": roll_yaw_plant}
KEYS = {"A", "B", "C", "D", "inputs", "outputs", "poles_real", "poles_imag"}


def _run_json(capsys, which, *extra):
    rc = main(["plant", which, "--json", *extra])
    out, err = capsys.readouterr()
    assert rc == 0 and err == ""
    return json.loads(out), out


@pytest.mark.parametrize("which", sorted(BUILDERS))
def test_cli_plant_json_matches_plant(capsys, mission, which):
    data, _ = _run_json(capsys, which, "--mission", str(MISSION))
    assert KEYS <= set(data)
    sys_ = BUILDERS[which](mission)
    for key in "ABCD":
        # JSON floats round-trip exactly, so the matrices must be identical.
        np.testing.assert_array_equal(np.array(data[key], dtype=float), np.asarray(getattr(sys_, key)))
    assert data["inputs"] == list(sys_.input_labels)
    assert data["outputs"] == list(sys_.output_labels)
    poles = np.array(data["poles_real"]) + 1j * np.array(data["poles_imag"])
    expected = np.linalg.eigvals(np.asarray(sys_.A))
    assert len(poles) == len(expected)
    # Same multiset of eigenvalues (one-to-one matching of least total distance, so a
    # repeated pole cannot stand in for a missing one), sorted by modulus.
    from scipy.optimize import linear_sum_assignment
    scale = np.abs(expected).max()
    dist = np.abs(poles[:, None] - expected[None, :])
    rows, cols = linear_sum_assignment(dist)
    assert np.max(dist[rows, cols]) <= 1e-12 * scale
    assert np.all(np.diff(np.abs(poles)) >= 0)


def test_cli_plant_json_is_the_same_in_a_fresh_process(capsys):
    """Same inputs, same bytes: ``plant roll-yaw --json`` in another interpreter (another
    ``PYTHONHASHSEED``) prints exactly what this process prints."""
    _, here = _run_json(capsys, "roll-yaw")
    there = fresh_process_output("import sys; from mgrs_design.cli import main; "
                                 "sys.exit(main(['plant', 'roll-yaw', '--json']))")
    assert there == here.strip()


@pytest.mark.parametrize("which", sorted(BUILDERS))
def test_cli_plant_text_lists_signals_with_units_and_poles(capsys, which):
    assert main(["plant", which]) == 0
    out = capsys.readouterr().out
    assert "open-loop poles" in out
    unit = {"drag-free": "u_Tx [m/s^2]", "pitch": "M_x [N m]", "roll-yaw": "phi [rad]"}[which]
    assert unit in out
    assert "[?]" not in out


def test_cli_plant_subprocess_json(mission):
    proc = subprocess.run([sys.executable, "-m", "mgrs_design", "plant", "drag-free", "--json"],
                          cwd=ROOT, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    np.testing.assert_array_equal(np.array(data["A"]), np.asarray(drag_free_plant(mission).A))


# -- bad mission files --------------------------------------------------------------------------
BAD_FILES = {
    # case: (pattern, replacement, key named in the message)
    "missing_key": (r"^satellite_kg\s*=.*\n", "", "[masses] satellite_kg"),
    "unknown_key": (r"^\[masses\]\n", "[masses]\ncolour_kg = 1.0\n", "[masses] colour_kg"),
    "negative_mass": (r"^satellite_kg\s*=.*$", "satellite_kg = -100.0", "[masses] satellite_kg"),
    "text_for_number": (r"^isp_s\s*=.*$", 'isp_s = "four thousand"', "[thrusters] isp_s"),
}


def _bad_copy(tmp_path, case) -> tuple[Path, str]:
    pattern, replacement, key = BAD_FILES[case]
    text, count = re.subn(pattern, replacement, MISSION.read_text(), count=1, flags=re.MULTILINE)
    assert count == 1, f"mission.toml no longer has a line matching {pattern!r}"
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    return path, key


def _check_one_line(rc, err, path, key):
    assert rc == 2
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert str(path) in lines[0] and key in lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_cli_plant_bad_mission_exits_2_with_one_line(tmp_path, capsys, case):
    path, key = _bad_copy(tmp_path, case)
    rc = main(["plant", "drag-free", "--mission", str(path)])
    out, err = capsys.readouterr()
    assert out == ""
    _check_one_line(rc, err, path, key)


@pytest.mark.parametrize("case", ["text_for_number"])
def test_cli_plant_bad_mission_subprocess(tmp_path, case):
    path, key = _bad_copy(tmp_path, case)
    proc = subprocess.run([sys.executable, "-m", "mgrs_design", "plant", "drag-free",
                           "--mission", str(path)],
                          cwd=ROOT, capture_output=True, text=True, check=False)
    assert proc.stdout == ""
    _check_one_line(proc.returncode, proc.stderr, path, key)


def test_cli_plant_unknown_plant_is_usage_error(capsys):
    assert main(["plant", "yaw-only"]) == 2
    assert "invalid choice" in capsys.readouterr().err
