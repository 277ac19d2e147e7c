"""The tuning page in a real browser: Playwright driving the system's headless Chromium
against ``mgrs-design serve`` on a fresh project (``mgrs-design init`` into a temporary
folder). Load the page, edit a W_u corner and see gamma and the margins the Python tuning API
gives for the same edit, see the loader's message beside an invalid field, save and see
``check`` pass, and the 403 without the token; Ctrl-C ends the server with one line and 130.

``MGRS_PAGE_SCREENSHOT=PATH`` also writes a screenshot of the tuned page to ``PATH``
(``docs/figures/tuning_page.png`` is made so); by default nothing outside the temporary
folder is written.
"""

from __future__ import annotations

import json
import os

import pytest

from browser import CHROMIUM_ARGS, ServedPage, chromium_path
from serve_fixtures import init_project

EDIT = {"w_u": {"zeros_hz[0]": 0.02, "zeros_hz[1]": 0.02}}


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    return init_project(tmp_path_factory.mktemp("page") / "proj")


@pytest.fixture(scope="module")
def server(project):
    served = ServedPage(project)
    yield served
    served.kill()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def page(browser, server):
    pg = browser.new_page(viewport={"width": 1500, "height": 1000})
    errors = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    pg.goto(server.url)
    pg.wait_for_selector("body[data-state=idle]", timeout=30_000)
    pg.errors = errors
    yield pg
    pg.close()


def _idle_after(pg, action):
    """Run ``action`` and wait until the page has drawn the answer it caused."""
    n = pg.evaluate("window.mgrsResponses || 0")
    action()
    pg.wait_for_function(f"(window.mgrsResponses || 0) > {n} && "
                         "document.body.dataset.state === 'idle'", timeout=30_000)


def _field(pg, weight, param):
    return pg.locator(f'input[type=number][data-weight="{weight}"][data-param="{param}"]')


def _set(pg, weight, param, text):
    f = _field(pg, weight, param)
    f.fill(text)
    f.dispatch_event("change")


def _python_api(root):
    import mgrs_design as mg

    proj = mg.load_project(root)
    w_u = proj.weight("pitch", "w_u").with_corner(0.01, 0.02)
    return proj.with_weight("pitch", "w_u", w_u).design("pitch").document()


def test_the_page_loads_with_the_three_loops_and_no_script_error(page):
    tabs = page.locator("#tabs button").all_inner_texts()
    assert tabs == ["drag_free", "pitch", "roll_yaw"]
    assert page.inner_text("#fig-gamma") != ""
    assert page.errors == []


def test_editing_a_w_u_corner_shows_the_python_apis_gamma_and_margins(page, project):
    page.click("#tabs button[data-loop=pitch]")
    _idle_after(page, lambda: _set(page, "w_u", "zeros_hz[0]", "0.02"))
    _idle_after(page, lambda: _set(page, "w_u", "zeros_hz[1]", "0.02"))
    shown = page.evaluate("window.mgrsLastDesign")
    doc = _python_api(project)
    m = doc["metrics"]
    assert shown["gamma"] == pytest.approx(doc["gamma"], rel=1e-9)
    for key in ("margin_gain_db", "margin_phase_deg", "margin_delay_s",
                "margin_disk_input_alpha", "in_band_index", "discrete_gamma"):
        assert shown["metrics"][key] == pytest.approx(m[key], rel=1e-9), key
    # and the numbers a person reads are those
    assert page.inner_text("#fig-gamma") == f"{doc['gamma']:#.6g}"
    assert page.inner_text("#fig-margin_phase_deg") == f"{m['margin_phase_deg']:#.4g}"
    assert page.inner_text("#fig-margin_disk_input_alpha") == \
        f"{m['margin_disk_input_alpha']:#.4g}"
    committed = json.loads((project / "designs" / "pitch.json").read_text())
    assert doc["gamma"] != committed["gamma"]          # the edit changed the design


def test_an_invalid_value_shows_the_loaders_message_beside_the_field(page, project):
    page.click("#tabs button[data-loop=pitch]")
    _idle_after(page, lambda: _set(page, "w_u", "zeros_hz[0]", "-1"))
    row = _field(page, "w_u", "zeros_hz[0]").locator("xpath=..")
    msg = row.locator(".msg").inner_text()
    path = project / "weights" / "pitch.toml"
    assert msg.startswith(f"{path} (edited): [w_u] zeros_hz: expected a number in [1e-08, "
                          "100000]"), msg
    assert "found -1.0" in msg
    assert "invalid" in _field(page, "w_u", "zeros_hz[0]").get_attribute("class")
    _idle_after(page, lambda: _set(page, "w_u", "zeros_hz[0]", "0.02"))     # valid again
    assert row.locator(".msg").inner_text() == ""


def test_save_writes_the_set_and_shows_checks_verdict_with_the_stale_certificate(page, project):
    """A saved design passes check's gate but leaves its committed mu certificate stale: the
    page shows check's verdict as the command gives it, with the line that says what to run."""
    from mgrs_design.cli import main

    page.click("#tabs button[data-loop=pitch]")
    _idle_after(page, lambda: _set(page, "w_u", "zeros_hz[0]", "0.02"))
    _idle_after(page, lambda: _set(page, "w_u", "zeros_hz[1]", "0.02"))
    shot = os.environ.get("MGRS_PAGE_SCREENSHOT")
    if shot:
        page.screenshot(path=shot, full_page=False)
    _idle_after(page, lambda: page.click("#save"))
    page.wait_for_selector("#check-verdict", timeout=60_000)
    assert page.inner_text("#check-verdict") == "check: FAIL", page.inner_text("#verdict")
    lines = page.inner_text("#check-lines")
    assert "pitch.certificate.npz: mu certificate: stale" in lines
    assert "run mgrs-design certify pitch" in lines
    assert "zeros_hz = [0.02, 0.02]" in (project / "weights" / "pitch.toml").read_text()
    assert main(["check", "--no-certificate", "--root", str(project)]) == 0
    assert main(["check", "--root", str(project)]) == 1


def test_the_monte_carlo_button_runs_in_the_background_and_draws_its_histograms(page):
    page.click("#tabs button[data-loop=pitch]")
    page.fill("#mc-samples", "30")
    page.click("#run-mc")
    page.wait_for_function("document.getElementById('job-status').textContent"
                           ".startsWith('Monte Carlo: 30 samples')", timeout=120_000)
    assert page.evaluate("document.getElementById('job-progress').value") == 1
    page.wait_for_function("window.mgrsPlotsMs", timeout=60_000)
    assert page.locator("#plot-job-a .main-svg").count() > 0
    assert page.locator("#plot-job-b .main-svg").count() > 0
    assert page.errors == []


def test_without_the_token_the_page_is_403(browser, server):
    pg = browser.new_page()
    r = pg.goto(server.base + "/")
    assert r.status == 403
    r = pg.goto(server.base + "/api/loops?token=" + "x" * len(server.token))
    assert r.status == 403
    pg.close()


def _http(server, path, *, token=True, body=None):
    import urllib.error
    import urllib.request

    headers = {"X-Token": server.token} if token else {}
    data = None
    if body is not None:
        data, headers["Content-Type"] = json.dumps(body).encode(), "application/json"
    req = urllib.request.Request(server.base + path, data=data, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def test_over_http_the_loops_need_the_token_and_a_redesign_is_the_python_apis(server,
                                                                             project):
    import mgrs_design as mg

    assert _http(server, "/api/loops", token=False)[0] == 403
    status, data = _http(server, "/api/loops")
    assert status == 200 and [lp["loop"] for lp in data["loops"]] == ["drag_free", "pitch",
                                                                      "roll_yaw"]
    edit = {"w_u": {"zeros_hz[0]": 0.015, "zeros_hz[1]": 0.015}}
    status, got = _http(server, "/api/loops/pitch/design", body={"weights": edit})
    assert status == 200
    proj = mg.load_project(project)
    w_u = proj.weight("pitch", "w_u").with_corner(0.02, 0.015)    # the file as saved above
    assert got["gamma"] == pytest.approx(
        proj.with_weight("pitch", "w_u", w_u).design("pitch").gamma, rel=1e-9)


def test_ctrl_c_ends_the_server_with_one_line_and_130(server, project):
    status, out, err = server.interrupt()            # the last test: the server ends here
    assert status == 130
    assert out == ""
    # one line; this server saved a set above, and the line says it was written in full
    assert err.strip().splitlines() == [
        "mgrs-design serve: interrupted (Ctrl-C); written in full before the signal: "
        f"{project / 'designs'}"], err
