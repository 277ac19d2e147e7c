"""The tuning page's HTTP API (Starlette's TestClient, in process): the token on every route,
the redesign equal to the Python tuning API's, the loader's one-line messages for bad edits,
bad bodies refused, saves through the gate, and two saves at once."""

from __future__ import annotations

import json
import threading

import pytest

from serve_fixtures import init_project, tree_bytes

# Starlette's TestClient still runs on httpx and says so
pytestmark = pytest.mark.filterwarnings("ignore:Using `httpx` with `starlette.testclient`")

TOKEN = "test-token-0123456789"
H = {"X-Token": TOKEN}
PITCH_CORNER = {"w_u": {"zeros_hz[0]": 0.02, "zeros_hz[1]": 0.02}}


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """``(client, session, root)`` on a fresh project (read-only tests)."""
    from starlette.testclient import TestClient

    from mgrs_design.serve.app import create_app
    from mgrs_design.serve.session import TuningSession

    root = init_project(tmp_path_factory.mktemp("serve") / "proj")
    session = TuningSession(root)
    with TestClient(create_app(session, TOKEN)) as client:
        yield client, session, root


@pytest.fixture(scope="module")
def client(served):
    return served[0]


ROUTES = [("GET", "/"), ("GET", "/static/app.js"), ("GET", "/static/plotly.min.js"),
          ("GET", "/api/loops"), ("POST", "/api/loops/pitch/design"),
          ("POST", "/api/loops/pitch/save"), ("POST", "/api/loops/pitch/mc"),
          ("POST", "/api/loops/pitch/simulate"), ("GET", "/api/jobs/x"),
          ("POST", "/api/jobs/x/cancel"), ("GET", "/no/such/route")]


@pytest.mark.parametrize("method,path", ROUTES)
@pytest.mark.parametrize("given", [None, "wrong", TOKEN[:-1], TOKEN + "x"])
def test_every_route_answers_403_without_the_token_and_does_nothing(served, method, path,
                                                                    given):
    client, session, root = served
    before = tree_bytes(root)
    headers = {} if given is None else {"X-Token": given}
    r = client.request(method, path, headers=headers,
                       json={"weights": {"w_u": {"gain": 1.0e3}}, "version": "x"})
    assert r.status_code == 403
    assert "token" in r.json()["error"]
    assert tree_bytes(root) == before


def test_the_token_is_accepted_from_the_query_string_too(client):
    assert client.get(f"/api/loops?token={TOKEN}").status_code == 200
    assert client.get("/api/loops?token=nope").status_code == 403


def test_page_and_scripts_are_served_with_the_token_filled_in(client):
    page = client.get(f"/?token={TOKEN}")
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    assert f'src="/static/app.js?token={TOKEN}"' in page.text
    js = client.get("/static/plotly.min.js", headers=H)
    from mgrs_design.serve.app import plotly_js_path
    assert js.content == plotly_js_path().read_bytes()      # the package's file, no network
    assert client.get("/static/../app.py", headers=H).status_code == 404


def test_loops_lists_the_three_loops_with_weights_versions_and_figures(client, served):
    _, session, root = served
    r = client.get("/api/loops", headers=H)
    assert r.status_code == 200
    data = r.json()
    assert [lp["loop"] for lp in data["loops"]] == ["drag_free", "pitch", "roll_yaw"]
    pitch = data["loops"][1]
    from mgrs_design.serve.session import file_version
    assert pitch["version"] == file_version(root / "weights" / "pitch.toml")
    params = {p["path"]: p for p in pitch["weights"]["w_u"]["parameters"]}
    assert params["zeros_hz[0]"]["value"] == 0.01 and params["zeros_hz[0]"]["unit"] == "Hz"
    assert params["gain"]["low"] < 1e3 < params["gain"]["high"]
    committed = json.loads((root / "designs" / "pitch.json").read_text())
    assert pitch["compare"]["reference"]["gamma"] == committed["gamma"]
    assert pitch["compare"]["reference_label"] == "committed design"


def test_redesign_equals_the_python_tuning_api_for_the_same_edit(client, served):
    import mgrs_design as mg

    _, _, root = served
    r = client.post("/api/loops/pitch/design", headers=H, json={"weights": PITCH_CORNER})
    assert r.status_code == 200, r.json()
    got = r.json()
    proj = mg.load_project(root)
    w_u = proj.weight("pitch", "w_u").with_corner(0.01, 0.02)
    ref = proj.with_weight("pitch", "w_u", w_u).design("pitch")       # cold, from scratch
    doc = ref.document()
    assert got["gamma"] == pytest.approx(ref.gamma, rel=1e-9)
    assert got["order"] == doc["metrics"]["controller_states"]
    assert got["in_band_index"] == pytest.approx(doc["metrics"]["in_band_index"], rel=1e-9)
    for key in ("margin_gain_db", "margin_phase_deg", "margin_disk_input_alpha"):
        assert got["metrics"][key] == pytest.approx(doc["metrics"][key], rel=1e-9), key
    lat = got["margins"]["discrete"]["loop_at_a_time"][0]
    assert lat["gain_margin_db"] == pytest.approx(
        doc["metrics"]["margins"]["discrete"]["loop_at_a_time"][0]["gain_margin_db"], rel=1e-9)
    c = got["curves"]
    assert len(c["f_hz"]) == len(c["sigma_S"]) == len(c["sigma_T"]) == len(c["inv_w_p"])
    assert set(c["weights"]) == {"w_d.x", "w_n", "w_p", "w_u"}


def test_the_plots_answer_is_the_same_design_without_its_document(client):
    edit = {"w_u": {"zeros_hz[0]": 0.011, "zeros_hz[1]": 0.011}}
    fast = client.post("/api/loops/pitch/design", headers=H,
                       json={"weights": edit, "detail": "plots"}).json()
    full = client.post("/api/loops/pitch/design", headers=H, json={"weights": edit}).json()
    assert fast["detail"] == "plots" and full["detail"] == "full"
    assert fast["gamma"] == full["gamma"] and fast["order"] == full["order"]
    assert fast["curves"]["sigma_S"] == full["curves"]["sigma_S"]
    assert fast["margins"] is None and fast["metrics"]["margin_gain_db"] is None
    assert full["metrics"]["margin_gain_db"] is not None
    again = client.post("/api/loops/pitch/design", headers=H,
                        json={"weights": edit, "detail": "plots"}).json()
    assert again["detail"] == "full"                 # once documented, the whole answer
    r = client.post("/api/loops/pitch/design", headers=H, json={"weights": {}, "detail": "x"})
    assert r.status_code == 400 and "detail: expected" in r.json()["error"]


def test_an_unedited_redesign_is_the_weight_files_design(client, served):
    _, session, _ = served
    r = client.post("/api/loops/roll_yaw/design", headers=H, json={"weights": {}})
    assert r.status_code == 200
    assert r.json()["gamma"] == session.loop_info("roll_yaw")["design"]["gamma"]


BAD_EDITS = [
    ({"w_u": {"zeros_hz[0]": -1.0}}, "w_u", "zeros_hz", "[w_u] zeros_hz: expected a number in"),
    ({"w_u": {"zeros_hz[0]": "abc"}}, "w_u", "zeros_hz", "[w_u] zeros_hz"),
    ({"w_u": {"gain": 1.0e5}}, "w_u", "covers[0].harmonic", "[w_u.covers[0]] harmonic: expected"),
    ({"w_u": {"gian": 3.0}}, "w_u", "gian", "[w_u] gian: expected one of its parameters"),
    ({"w_u": {"zeros_hz[7]": 3.0}}, "w_u", "zeros_hz[7]", "[w_u] zeros_hz[7]"),
    ({"w_u": {"covers[0].harmonic": 2}}, "w_u", "covers[0].harmonic", "[w_u] covers[0]"),
    ({"w_x": {"gain": 3.0}}, None, None, "[w_x]: expected one of the weights"),
    ({"w_u": 3.0}, "w_u", None, "[w_u]: expected an object"),
    ({"w_u": {"gain": None}}, "w_u", "gain", "[w_u] gain"),
]


@pytest.mark.parametrize("edits,weight,param,text", BAD_EDITS)
def test_a_bad_edit_gets_the_loaders_one_line_message_naming_the_field(client, edits, weight,
                                                                      param, text):
    r = client.post("/api/loops/pitch/design", headers=H, json={"weights": edits})
    assert r.status_code == 422
    err = r.json()
    assert text in err["error"]
    assert "\n" not in err["error"] and "Traceback" not in err["error"]
    assert err["error"].startswith(str(client.get("/api/loops", headers=H).json()
                                       ["loops"][1]["file"]) + " (edited): ")
    assert (err["weight"], err["parameter"]) == (weight, param)


def test_the_message_is_the_command_lines_for_the_same_value_in_the_file(served, capsys):
    from mgrs_design.cli import main

    client, _, root = served
    r = client.post("/api/loops/pitch/design", headers=H,
                    json={"weights": {"w_u": {"zeros_hz[0]": -1.0}}})
    import shutil
    other = root.parent / "cli-copy"
    shutil.copytree(root, other)
    path = other / "weights" / "pitch.toml"
    path.write_text(path.read_text().replace("zeros_hz = [0.01, 0.01]",
                                             "zeros_hz = [-1.0, 0.01]"))
    assert main(["design", "pitch", "--dry-run", "--root", str(other)]) == 2
    line = capsys.readouterr().err.strip()
    tail = r.json()["error"].split(": ", 1)[1]
    assert line.endswith(tail), (line, tail)


@pytest.mark.parametrize("body,status,text", [
    (b"{not json", 400, "invalid JSON"),
    (b"[1, 2]", 400, "expected a JSON object, found list"),
    (b'{"weights": [1]}', 400, "weights: expected an object"),
    (b'{"weights": {"w_u": {"gain": NaN}}}', 400, "invalid JSON"),
    (b'{"weights": {"w_u": {"gain": Infinity}}}', 400, "invalid JSON"),
])
def test_a_malformed_body_is_refused_with_one_line(client, body, status, text):
    r = client.post("/api/loops/pitch/design", headers={**H, "content-type":
                                                         "application/json"}, content=body)
    assert r.status_code == status
    assert text in r.json()["error"]


def test_a_body_over_the_size_limit_is_refused_before_it_is_read(client):
    from mgrs_design.serve.security import MAX_BODY_BYTES

    big = b'{"weights": {}, "pad": "' + b"x" * MAX_BODY_BYTES + b'"}'
    r = client.post("/api/loops/pitch/design", headers=H, content=big)
    assert r.status_code == 413


def test_an_unknown_loop_or_job_is_404(client):
    r = client.post("/api/loops/yaw/design", headers=H, json={"weights": {}})
    assert r.status_code == 404 and "loop: expected one of" in r.json()["error"]
    assert client.post("/api/loops/drag-free/design", headers=H,
                       json={"weights": {}}).status_code == 200        # the other spelling
    assert client.get("/api/jobs/nope", headers=H).status_code == 404
    assert client.post("/api/jobs/nope/cancel", headers=H).status_code == 404


@pytest.mark.parametrize("path,body,text", [
    ("mc", {"samples": 0}, "samples: expected an integer in [1, 2000]"),
    ("mc", {"samples": 10 ** 6}, "samples: expected an integer"),
    ("mc", {"samples": 1.5}, "samples: expected an integer"),
    ("mc", {"seed": -1}, "seed: expected an integer"),
    ("simulate", {"hours": 0}, "hours: expected a number in (0, 1.0]"),
    ("simulate", {"hours": 100}, "hours: expected a number in (0, 1.0]"),
    ("simulate", {"hours": "1"}, "hours: expected a number"),
])
def test_background_run_parameters_are_bounded(client, path, body, text):
    r = client.post(f"/api/loops/pitch/{path}", headers=H, json={"weights": {}, **body})
    assert r.status_code == 400 and text in r.json()["error"]


def _wait(client, job_id, *, until=("done", "cancelled", "failed"), timeout_s=120.0):
    import time

    t0 = time.perf_counter()
    while True:
        job = client.get(f"/api/jobs/{job_id}", headers=H).json()
        if job["state"] in until or time.perf_counter() - t0 > timeout_s:
            return job
        time.sleep(0.05)


def test_monte_carlo_runs_in_the_background_as_the_mc_command_evaluates_samples(client, served):
    import numpy as np

    from mgrs_design.robust.loop_mc import FIELDS

    r = client.post("/api/loops/pitch/mc", headers=H,
                    json={"weights": PITCH_CORNER, "samples": 40, "seed": 3})
    assert r.status_code == 202 and r.json()["state"] == "running"
    job = _wait(client, r.json()["id"])
    assert job["state"] == "done", job.get("error")
    s = job["result"]["summary"]
    assert s["samples"] == 40 and s["seed"] == 3 and len(job["result"]["hinf"]) == 40
    assert s["max_hinf"] == pytest.approx(max(job["result"]["hinf"]))
    assert s["design_gamma"] == pytest.approx(
        client.post("/api/loops/pitch/design", headers=H,
                    json={"weights": PITCH_CORNER}).json()["gamma"], rel=1e-12)
    assert "hinf" in FIELDS and np.all(np.asarray(job["result"]["hinf"]) > 0)


def test_the_unedited_monte_carlo_is_the_mc_commands_on_the_committed_design(client, served,
                                                                            capsys):
    """Same box, seed and samples: the page's run on the weight files' design and ``mgrs-design
    mc`` on the committed one (the same design to the equivalence rule's 1e-4, docs/export.md
    section 8) give the same per-sample figures to 1e-3."""
    import csv
    import io

    from mgrs_design.cli import main

    _, _, root = served
    r = client.post("/api/loops/pitch/mc", headers=H, json={"weights": {}, "samples": 20,
                                                             "seed": 5})
    job = _wait(client, r.json()["id"])
    assert job["state"] == "done", job
    out = root.parent / "mc-out"
    status = main(["mc", "--root", str(root), "--loop", "pitch", "--samples", "20", "--seed",
                   "5", "--no-figures", "--no-certificate", "--out", str(out)])
    capsys.readouterr()
    assert status in (0, 1)
    rows = list(csv.DictReader(io.StringIO((out / "pitch" / "samples.csv").read_text())))
    assert len(rows) == 20
    for got, row in zip(job["result"]["hinf"], rows):
        assert got == pytest.approx(float(row["hinf"]), rel=1e-3)
    for got, row in zip(job["result"]["disk_alpha"], rows):
        assert got == pytest.approx(float(row["disk_alpha"]), rel=1e-3)


def test_a_background_run_can_be_cancelled(client):
    r = client.post("/api/loops/drag_free/mc", headers=H, json={"weights": {}, "samples": 2000})
    job_id = r.json()["id"]
    assert client.post(f"/api/jobs/{job_id}/cancel", headers=H).status_code == 202
    job = _wait(client, job_id)
    assert job["state"] == "cancelled" and job["progress"] < 1.0


# -- saves ------------------------------------------------------------------------------------

@pytest.fixture
def fresh(tmp_path):
    from starlette.testclient import TestClient

    from mgrs_design.serve.app import create_app
    from mgrs_design.serve.session import TuningSession

    root = init_project(tmp_path / "proj")
    with TestClient(create_app(TuningSession(root, loops=("pitch",)), TOKEN)) as c:
        yield c, root


def _version(client, loop="pitch"):
    return next(lp for lp in client.get("/api/loops", headers=H).json()["loops"]
                if lp["loop"] == loop)["version"]


def test_save_writes_the_weights_and_the_set_and_check_asks_for_the_new_certificate(fresh):
    import mgrs_design as mg
    from mgrs_design.cli import main

    client, root = fresh
    r = client.post("/api/loops/pitch/save", headers=H,
                    json={"weights": PITCH_CORNER, "version": _version(client)})
    assert r.status_code == 200, r.json()
    out = r.json()
    assert out["saved"] and not out["check"]["passed"], out
    pitch = out["check"]["loops"]["pitch"]
    assert pitch["verdict"] == "fail" and pitch["certificate"]["verdict"] == "stale"
    assert pitch["failures"] and all("mgrs-design certify pitch" in f
                                     for f in pitch["failures"])
    assert out["check"]["loops"]["roll_yaw"]["verdict"] == "pass"
    text = (root / "weights" / "pitch.toml").read_text()
    assert "zeros_hz = [0.02, 0.02]" in text
    assert out["version"] == _version(client) != ""
    proj = mg.load_project(root)
    doc = json.loads((root / "designs" / "pitch.json").read_text())
    assert doc["gamma"] == pytest.approx(proj.design("pitch").gamma, rel=1e-9)
    assert main(["check", "--no-certificate", "--root", str(root)]) == 0         # the command agrees
    assert main(["check", "--root", str(root)]) == 1


def test_save_refuses_a_set_that_fails_checks_gate_and_writes_nothing(fresh):
    client, root = fresh
    before = tree_bytes(root)
    r = client.post("/api/loops/pitch/save", headers=H,
                    json={"weights": {"w_u": {"gain": 2400.0}}, "version": _version(client)})
    assert r.status_code == 200
    out = r.json()
    assert out["saved"] is False and out["check"] is None
    assert any("is not below 1" in line for line in out["gate_failures"]), out
    assert tree_bytes(root) == before


def test_save_with_a_bad_edit_or_without_a_version_writes_nothing(fresh):
    client, root = fresh
    before = tree_bytes(root)
    r = client.post("/api/loops/pitch/save", headers=H,
                    json={"weights": {"w_u": {"zeros_hz[0]": -1}}, "version": _version(client)})
    assert r.status_code == 422 and r.json()["weight"] == "w_u"
    r = client.post("/api/loops/pitch/save", headers=H, json={"weights": PITCH_CORNER})
    assert r.status_code == 400 and "version" in r.json()["error"]
    assert tree_bytes(root) == before


def test_two_saves_at_once_leave_one_whole_set_and_the_second_sees_the_first(fresh):
    from mgrs_design.cli import main

    client, root = fresh
    version = _version(client)
    edits = [{"w_u": {"zeros_hz[0]": 0.012, "zeros_hz[1]": 0.012}},
             {"w_u": {"zeros_hz[0]": 0.018, "zeros_hz[1]": 0.018}}]
    answers = [None, None]
    barrier = threading.Barrier(2)

    def save(i):
        barrier.wait()
        answers[i] = client.post("/api/loops/pitch/save", headers=H,
                                 json={"weights": edits[i], "version": version})

    threads = [threading.Thread(target=save, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    codes = sorted(a.status_code for a in answers)
    assert codes == [200, 409], [a.json() for a in answers]
    won = next(i for i, a in enumerate(answers) if a.status_code == 200)
    lost = answers[1 - won].json()["error"]
    assert "version" in lost and "saved since" in lost
    z = edits[won]["w_u"]["zeros_hz[0]"]
    assert f"zeros_hz = [{z}, {z}]" in (root / "weights" / "pitch.toml").read_text()
    assert main(["check", "--no-certificate", "--root", str(root)]) == 0         # one whole, current set
    # the page that lost reloads and saves on top of the first
    r = client.post("/api/loops/pitch/save", headers=H,
                    json={"weights": edits[1 - won], "version": _version(client)})
    assert r.status_code == 200 and r.json()["saved"]


def test_a_weight_file_changed_by_another_program_is_a_conflict(fresh):
    client, root = fresh
    version = _version(client)
    path = root / "weights" / "pitch.toml"
    path.write_text(path.read_text().replace("gain = 1.0e3", "gain = 1.01e3", 1))
    before = tree_bytes(root)
    r = client.post("/api/loops/pitch/save", headers=H,
                    json={"weights": PITCH_CORNER, "version": version})
    assert r.status_code == 409
    assert str(path) in r.json()["error"]
    assert tree_bytes(root) == before
    # reloaded, the page shows the file as it is now, and can save on top of it
    params = {p["path"]: p["value"] for p in next(
        lp for lp in client.get("/api/loops", headers=H).json()["loops"]
        if lp["loop"] == "pitch")["weights"]["w_u"]["parameters"]}
    assert params["gain"] == 1.01e3
    r = client.post("/api/loops/pitch/save", headers=H,
                    json={"weights": PITCH_CORNER, "version": _version(client)})
    assert r.status_code == 200 and r.json()["saved"], r.json()


@pytest.mark.slow
def test_a_short_simulation_runs_in_the_background_with_the_edited_controller(client):
    r = client.post("/api/loops/pitch/simulate", headers=H,
                    json={"weights": PITCH_CORNER, "hours": 0.02, "seed": 1})
    assert r.status_code == 202
    job = _wait(client, r.json()["id"], timeout_s=900)
    assert job["state"] == "done", job
    res = job["result"]
    assert res["hours"] == 0.02 and res["seed"] == 1 and res["diverged"] == ""
    assert set(res["gates"]) >= {"rc_asd", "attitude_angle", "thrust_bounds"}
    assert len(res["t_s"]) == len(res["r_c_m"]) > 10
