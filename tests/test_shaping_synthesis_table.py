"""The ``[synthesis]`` table of a weight file: the method and the D-K bounds, checked."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from mgrs_design.synthesis.design import load_inputs
from mgrs_design.errors import InputError
from mgrs_design.shaping import load_weights
from mgrs_design.shaping.weights import SynthesisMethod

REPO = Path(__file__).resolve().parents[1]
_DK = '\n[synthesis]\nmethod = "dk"\n'


@pytest.fixture
def pitch_file(tmp_path):
    shutil.copytree(REPO / "weights", tmp_path / "weights")
    return tmp_path / "weights" / "pitch.toml"


def _load(path, mission):
    return load_weights(path, mission, load_inputs("pitch", REPO).row_norms, loop="pitch")


def test_no_table_is_the_h_infinity_design(pitch_file, mission):
    assert _load(pitch_file, mission).synthesis is None


def test_dk_table_with_its_defaults_and_its_bounds(pitch_file, mission):
    text = pitch_file.read_text()
    pitch_file.write_text(text + _DK)
    assert _load(pitch_file, mission).synthesis == SynthesisMethod("dk")
    pitch_file.write_text(text + _DK + "max_iter = 3\nmax_order = 2\nmu_rtol = 0.01\n")
    assert _load(pitch_file, mission).synthesis == SynthesisMethod("dk", 3, 2, 0.01)


@pytest.mark.parametrize("extra, key", [
    ('\n[synthesis]\nmethod = "musyn"\n', "[synthesis] method"),
    ("\n[synthesis]\nmax_iter = 3\n", "[synthesis] method"),
    (_DK + "max_iter = -1\n", "[synthesis] max_iter"),
    (_DK + "max_order = 9\n", "[synthesis] max_order"),
    (_DK + "mu_rtol = 0.5\n", "[synthesis] mu_rtol"),
    (_DK + "max_iters = 3\n", "[synthesis] max_iters"),
])
def test_bad_synthesis_table_is_an_input_error_naming_file_and_key(pitch_file, mission, extra,
                                                                    key):
    pitch_file.write_text(pitch_file.read_text() + extra)
    with pytest.raises(InputError) as exc:
        _load(pitch_file, mission)
    assert exc.value.source == str(pitch_file) and exc.value.key == key
