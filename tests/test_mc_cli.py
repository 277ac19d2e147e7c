"""``mgrs-design mc``: outputs, reproducibility across jobs and Dask, user errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from helpers import ROOT
from mgrs_design.cli import main



def _run(tmp: Path, name: str, *extra: str) -> tuple[int, Path]:
    out = tmp / name
    rc = main(["mc", "--samples", "24", "--seed", "3", "--out", str(out),
               "--figures", str(out / "figures"), *extra])
    return rc, out


def _files(out: Path) -> dict[str, bytes]:
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file()}


def test_mc_jobs_1_and_2_give_byte_identical_files(tmp_path, capsys):
    rc1, out1 = _run(tmp_path, "j1", "--jobs", "1")
    rc2, out2 = _run(tmp_path, "j2", "--jobs", "2")
    capsys.readouterr()
    assert rc1 == rc2
    f1, f2 = _files(out1), _files(out2)
    assert set(f1) == {"samples.csv", "summary.json", "SHA256SUMS", "figures/mc_histogram.png",
                       "figures/mc_scatter.png"}
    assert f1 == f2
    s = json.loads(f1["summary.json"])
    for key in ("samples", "seed", "stable", "max_hinf", "quantiles", "worst_case", "ranges"):
        assert key in s
    assert s["samples"] == 24 and s["seed"] == 3
    rows = f1["samples.csv"].decode().strip().splitlines()
    assert len(rows) == 25
    hinf = np.array([float(r.split(",")[12]) for r in rows[1:]])
    assert s["max_hinf"] == hinf.max()
    assert rc1 == (0 if s["passed"] else 1)


def test_mc_json_flag_prints_the_summary(tmp_path, capsys):
    rc, out = _run(tmp_path, "js", "--json", "--no-figures")
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("count", ["0", "-4", "ten"])
def test_mc_bad_sample_count_exits_2_with_one_line(count, capsys):
    rc = main(["mc", "--samples", count, "--no-figures", "--out", "/nonexistent/never"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and "--samples" in err[0] and count in err[0]


def test_mc_inverted_ranges_in_mission_file_exit_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "mission.toml"
    text = (ROOT / "weights" / "mission.toml").read_text()
    assert "stiffness_s2 = [0.5e-6, 1.5e-6]" in text
    bad.write_text(text.replace("stiffness_s2 = [0.5e-6, 1.5e-6]",
                                "stiffness_s2 = [1.5e-6, 0.5e-6]"))
    rc = main(["mc", "--samples", "5", "--mission", str(bad), "--no-figures",
               "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and "stiffness_s2" in err[0] and str(bad) in err[0]
    assert not (tmp_path / "o").exists()


def test_mc_dask_without_scheduler_exits_2(capsys):
    rc = main(["mc", "--samples", "5", "--executor", "dask", "--no-figures"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--scheduler" in err[0]


def test_mc_dask_local_cluster_matches_local_run(tmp_path, capsys):
    """Scale-out: the same seed through a Dask LocalCluster on loopback gives the same files."""
    distributed = pytest.importorskip("distributed")
    rc1, out1 = _run(tmp_path, "local", "--no-figures")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        rc2, out2 = _run(tmp_path, "dask", "--no-figures", "--executor", "dask",
                         "--scheduler", cluster.scheduler_address)
    capsys.readouterr()
    assert rc1 == rc2
    assert _files(out1) == _files(out2)


def test_mc_unreachable_scheduler_exits_2(capsys):
    pytest.importorskip("distributed")
    rc = main(["mc", "--samples", "5", "--executor", "dask", "--scheduler",
               "tcp://127.0.0.1:9", "--no-figures", "--out", "/nonexistent/never"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--scheduler" in err[0]
