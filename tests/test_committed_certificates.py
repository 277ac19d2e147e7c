"""The committed certificates: ``mgrs-design certify`` writes ``designs/<loop>.certificate.npz``
into the design set, bound to its design, and ``check`` re-verifies each from the file alone.

One real certificate (the pitch loop's, the fastest: some 10 s) is made once for the module on
a copy of the committed design set; each test mutates its own copy. The refusals are the
independent verifier's (:mod:`mgrs_design.artifact.mu_certificate_check`, which shares no code
with the maker): a D entry of the first frequency raised 1e4-fold (the first parameter's rows
of the scaled ``D^1/2 M D^-1/2`` grow a hundredfold) breaks the D-G inequality there; a beta
lowered by 10 % asks the scalings of that frequency for a level they do not reach (the maker
lists scalings that are nearly tight at the level: their interval then reaches furthest); a
block boundary moved by one channel leaves scalings off the new block diagonal.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import shutil

import numpy as np
import pytest

from helpers import copy_project, edit_pitch_weight
from mgrs_design.artifact.outputset import MANIFEST_NAME, load_manifest, manifest_text
from mgrs_design.cli import main

CERT = "pitch.certificate.npz"


@pytest.fixture(scope="module")
def certified(tmp_path_factory):
    """A copy of the committed design set with the pitch certificate made by ``certify``:
    ``(root, exit status, stdout, stderr, the set's files before)``."""
    root = copy_project(tmp_path_factory.mktemp("certified") / "p")
    d = root / "designs"
    for p in d.glob("*.certificate.npz"):     # the pitch one is made here; the set resealed
        p.unlink()
    files = {n: (d / n).read_bytes() for n in load_manifest(d)["files"] if (d / n).is_file()}
    (d / MANIFEST_NAME).write_text(manifest_text(files))
    before = {p.name: p.read_bytes() for p in (root / "designs").iterdir()}
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["certify", "pitch", "--root", str(root), "--json"])
    return root, rc, out.getvalue(), err.getvalue(), before


@pytest.fixture
def root(certified, tmp_path):
    dst = tmp_path / "p"
    shutil.copytree(certified[0], dst)
    return dst


def _check(capsys, root, *extra):
    rc = main(["check", "--root", str(root), *extra])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return rc, cap.out, cap.err


def _pitch_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if CERT in ln]


def _mutate(root, edit, *, reseal: bool = True) -> None:
    """Edit the arrays of the pitch certificate; with ``reseal`` rewrite ``SHA256SUMS`` for the
    new bytes too (so only the verifier can tell)."""
    d = root / "designs"
    with np.load(d / CERT) as z:
        arrays = {k: z[k].copy() for k in z.files}
    edit(arrays)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    (d / CERT).write_bytes(buf.getvalue())
    if reseal:
        files = {n: (d / n).read_bytes() for n in load_manifest(d)["files"]}
        (d / MANIFEST_NAME).write_text(manifest_text(files))


def test_certify_writes_a_verified_certificate_bound_to_its_design(certified):
    root, rc, out, err, before = certified
    doc = json.loads(out)
    assert rc == 0 and doc["verdict"]["status"] == "PASS", err
    c = doc["pitch"]
    d = root / "designs"
    assert c["verified"] is True and c["robust_performance"] is True
    assert c["file"] == str(d / CERT)
    assert c["design_sha256"] == hashlib.sha256((d / "pitch.json").read_bytes()).hexdigest()
    assert "certify: [1/1] certify pitch" in err                 # the progress line
    with np.load(d / CERT) as z:
        assert str(z["design_sha256"][()]) == c["design_sha256"]
        assert str(z["loop"][()]) == "pitch" and str(z["model"][()]) == "mission"
        assert float(z["beta"].max()) == c["verified_level"]


def test_certify_adds_its_file_to_the_set_and_leaves_every_other_member_as_it_was(certified):
    root, _, _, _, before = certified
    d = root / "designs"
    listed = load_manifest(d)["files"]
    assert set(listed) == {n for n in before if n != MANIFEST_NAME} | {CERT}
    assert listed[CERT] == hashlib.sha256((d / CERT).read_bytes()).hexdigest()
    for name, raw in before.items():
        if name != MANIFEST_NAME:
            assert (d / name).read_bytes() == raw, name


def test_check_reports_the_verified_figures_and_refuses_the_missing_certificates(certified,
                                                                                 capsys):
    root = certified[0]
    rc, out, err = _check(capsys, root, "--json")
    doc = json.loads(out)
    pitch = doc["loops"]["pitch"]
    assert pitch["verdict"] == "pass", pitch["failures"]
    c = pitch["certificate"]
    assert c["verdict"] == "verified" and c["robust_performance"] and c["robust_stability"]
    assert 0 < c["peak_mu_rp_upper"] < 1 and c["frequencies"] > 0
    assert 0 < c["peak_mu_rs_upper"] < 1                  # the robust-stability part
    assert rc == 1
    for loop in ("drag_free", "roll_yaw"):
        e = doc["loops"][loop]
        assert e["certificate"]["verdict"] == "missing"
        assert e["failures"] == [f"{root / 'designs' / loop}.certificate.npz: mu certificate: "
                                 "missing: every design needs its certificate over the "
                                 f"mission box; run mgrs-design certify {loop} (make designs "
                                 "makes every certificate)"]


def _raise_one_d_entry(a):
    a["Dscale"][0, 0, 0] *= 1e4


def _lower_one_beta(a):
    a["beta"][0] *= 0.9


def _move_one_block_boundary(a):
    a["blocks"][0, 1:] += 1
    a["blocks"][1, 1:] -= 1


@pytest.mark.parametrize("edit, reason", [
    (_raise_one_d_entry, "the LMI does not hold"),
    (_lower_one_beta, "the LMI does not hold at beta"),
    (_move_one_block_boundary, "a scaling is nonzero off the block diagonal"),
], ids=["one D entry", "one beta", "one block size"])
def test_check_refuses_a_tampered_certificate(root, capsys, edit, reason):
    _mutate(root, edit)
    rc, _, err = _check(capsys, root)
    assert rc == 1
    lines = _pitch_lines(err)
    assert len(lines) == 1, lines
    assert f"{root / 'designs' / CERT}: mu certificate: refused by the independent check: " \
        in lines[0] and reason in lines[0], lines[0]
    if edit is not _move_one_block_boundary:
        assert "check: frequency 0 (" in lines[0], lines[0]        # where the edit was made
    assert "run mgrs-design certify pitch" in lines[0]


def _gate(root, loop="pitch"):
    """The certificate gates of ``check`` on one loop (what the command runs per loop)."""
    from mgrs_design.certification.mu_gate import certificate_check

    d = root / "designs"
    return certificate_check(d, loop, load_manifest(d)["files"])


def _lower_one_stability_beta(a):
    a["rs_beta"][0] *= 0.5


def _drop_one_stability_block(a):
    a["rs_blocks"] = a["rs_blocks"][:-1]


@pytest.mark.parametrize("edit, reason", [
    (_lower_one_stability_beta, "robust-stability part: frequency 0 ("),
    (_drop_one_stability_block, "robust-stability part: rs_blocks: expected the blocks of M "
                                "but the last"),
], ids=["one beta", "one block"])
def test_the_gate_refuses_a_tampered_robust_stability_part(root, edit, reason):
    _mutate(root, edit)
    c = _gate(root)
    assert c.verdict == "refused" and not c.robust_stability and not c.robust_performance
    (line,) = c.failures
    assert "mu certificate: refused by the independent check: " in line and reason in line, line


def test_check_refuses_a_certificate_changed_after_it_was_written(root):
    _mutate(root, _raise_one_d_entry, reseal=False)
    c = _gate(root)
    assert c.verdict == "refused" and not c.robust_performance
    assert c.failures[0].startswith(f"{root / 'designs' / CERT}: mu certificate: content "
                                    "digest: expected sha256 "), c.failures


def test_a_redesign_carries_the_certificate_and_check_finds_it_stale(root, capsys):
    edit_pitch_weight(root)
    old = (root / "designs" / CERT).read_bytes()
    assert main(["design", "pitch", "--root", str(root)]) == 0
    d = root / "designs"
    assert (f"  {d / CERT} certifies the previous design: run mgrs-design certify pitch"
            in capsys.readouterr().out)
    assert (d / CERT).read_bytes() == old                         # carried, still listed
    assert CERT in load_manifest(d)["files"]
    rc, _, err = _check(capsys, root)
    assert rc == 1
    (line,) = _pitch_lines(err)
    assert line.startswith(f"mgrs-design check: FAIL: {d / CERT}: mu certificate: stale: made "
                           "for the design with sha256 ")
    assert line.endswith("pitch.json is now " + hashlib.sha256((d / "pitch.json").read_bytes())
                         .hexdigest()[:16] + "... (the design changed since); run mgrs-design "
                         "certify pitch (make designs makes every certificate)")


def test_the_robust_performance_gate_refuses_a_verified_bound_not_below_one(root, capsys):
    # every level raised to 1.5 times the largest: the inequality holds a fortiori at each
    # listed frequency (beta^2 D grows) and each interval can only widen, so the file still
    # verifies, at a level above 1
    _mutate(root, lambda a: a.__setitem__("beta", a["beta"] * (1.5 / a["beta"].max())))
    rc, out, err = _check(capsys, root, "--json")
    c = json.loads(out)["loops"]["pitch"]
    assert rc == 1 and c["certificate"]["verdict"] == "verified"
    assert c["certificate"]["robust_performance"] is False
    # robust stability is still shown: by the file's own robust-stability part
    assert c["certificate"]["robust_stability"] is True
    assert c["certificate"]["peak_mu_rs_upper"] < 1
    assert c["certificate"]["peak_mu_rp_upper"] == pytest.approx(1.5, rel=1e-12)
    assert c["failures"] == [
        f"{root / 'designs' / CERT}: robust performance: the verified certificate bounds mu_RP "
        "by 1.5 over the whole mission box at the specified noise levels, not below 1 (robust "
        "performance not certified); retune weights/pitch.toml, then run mgrs-design design "
        "pitch and mgrs-design certify pitch"]


def test_a_certificate_of_another_loop_is_refused(root):
    d = root / "designs"
    shutil.copy2(d / CERT, d / "drag_free.certificate.npz")
    files = {n: (d / n).read_bytes() for n in [*load_manifest(d)["files"],
                                                 "drag_free.certificate.npz"]}
    (d / MANIFEST_NAME).write_text(manifest_text(files))
    c = _gate(root, "drag_free")
    assert c.verdict == "stale" and not c.robust_performance
    assert c.failures == [
        f"{d / 'drag_free.certificate.npz'}: mu certificate: expected the certificate of loop "
        "'drag_free' (drag_free.json), found loop 'pitch' ('pitch.json'); run mgrs-design "
        "certify drag_free (make designs makes every certificate)"]


@pytest.mark.slow
def test_certify_in_a_fresh_process_makes_the_same_bytes(certified, tmp_path):
    from helpers import fresh_process_output

    dst = tmp_path / "p"
    shutil.copytree(certified[0], dst)
    (dst / "designs" / CERT).unlink()           # made again, from nothing
    code = ("import hashlib; from mgrs_design.robust.design_certificate import "
            f"certify_designs; (r,) = certify_designs({str(dst)!r}, ['pitch']); "
            "print(hashlib.sha256(r.data).hexdigest())")
    want = hashlib.sha256((certified[0] / "designs" / CERT).read_bytes()).hexdigest()
    assert fresh_process_output(code, hash_seed="4242") == want


@pytest.mark.slow
def test_certify_again_keeps_the_byte_identical_certificate(root, capsys):
    d = root / "designs"
    before = {p.name: p.read_bytes() for p in d.iterdir()}
    assert main(["certify", "pitch", "--root", str(root)]) == 0
    assert f"kept {d / CERT}" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before


def test_certify_without_designs_is_one_line_and_writes_nothing(tmp_path, capsys):
    from helpers import ROOT, one_error_line

    shutil.copytree(ROOT / "weights", tmp_path / "weights")
    (tmp_path / "designs").mkdir()
    line = one_error_line(capsys, "certify", "all", "--root", tmp_path)
    assert line == (f"mgrs-design certify: error: {tmp_path / 'designs'}: no designs yet: run "
                    "mgrs-design design all")
    assert list((tmp_path / "designs").iterdir()) == []


def test_certify_never_replaces_a_file_the_set_does_not_list(root, capsys):
    from helpers import one_error_line

    stray = root / "designs" / "drag_free.certificate.npz"
    stray.write_bytes(b"mine")
    line = one_error_line(capsys, "certify", "drag_free", "--root", root)
    assert line.startswith(f"mgrs-design certify: error: {stray}: expected no file or the "
                           "certificate listed in SHA256SUMS, found a file the set does not "
                           "list")
    assert stray.read_bytes() == b"mine"
