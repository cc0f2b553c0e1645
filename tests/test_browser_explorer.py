"""Real-browser test of the explorer: headless Debian Chromium through Playwright.

Starts the app on a free 127.0.0.1 port, waits for the scene, moves a slider with the
keyboard, and checks that the page's lambda readout and constraint panel show what
:func:`model.evaluate.evaluate_design` gives for the design the server now holds. Saves
screenshots to ``test-artifacts/`` (and, with LUNAR_ASCENT_UPDATE_DOCS_IMG=1, the README's
``docs/img/explorer.png``).
"""
from __future__ import annotations

import os
import re
import shutil
import time
from pathlib import Path

import pytest

from model.design import DESIGN_SPACE
from model.evaluate import evaluate_design

pytestmark = [pytest.mark.browser, pytest.mark.slow]

CHROMIUM = os.environ.get("LUNAR_ASCENT_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"


def _wait(cond, timeout=30.0, dt=0.05):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        v = cond()
        if v:
            return v
        time.sleep(dt)
    raise AssertionError("timed out waiting for the page")


@pytest.fixture(scope="module")
def explorer(tmp_path_factory):
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM}")
    sync_api = pytest.importorskip("playwright.sync_api")
    from explorer.app import ExplorerApp

    app = ExplorerApp(port=0, host="127.0.0.1", sessions_dirs=[tmp_path_factory.mktemp("sessions")])
    pw = sync_api.sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    yield app, page
    browser.close()
    pw.stop()
    app.stop()


def _body(page) -> str:
    return page.inner_text("body")


def _scene_names(page) -> list[str]:
    return page.evaluate("() => window.__viserSceneTree ? Object.keys(window.__viserSceneTree.getState()) : []")


def _tidy_for_screenshot(page):
    """Close the software-rendering notice and scroll the control panel back to the top."""
    close = page.locator(".mantine-Notification-closeButton")
    if close.count():
        close.first.click()
    page.evaluate("() => document.querySelectorAll('*').forEach(e => { if (e.scrollTop > 0) e.scrollTop = 0; })")


def test_slider_through_page_updates_readouts(explorer, capfd):
    app, page = explorer
    assert app.host == "127.0.0.1" and app.url.startswith("http://127.0.0.1:")
    page.goto(app.url)
    page.wait_for_function("document.body.innerText.includes('λ =')", timeout=45000)
    _wait(lambda: "/rocket/chamber/grain" in _scene_names(page), timeout=30)
    session = _wait(lambda: next(iter(app.sessions.values()), None))
    assert session.wait_idle(30)
    ARTIFACTS.mkdir(exist_ok=True)
    panel_before = session.w_constraints.content

    # --- one slider through the page: focus + arrow keys ---------------------------------
    name = "mdot_ox0"
    k = DESIGN_SPACE.index(name)  # sliders are laid out in DESIGN_SPACE order
    slider = page.get_by_role("slider").nth(k)
    before = session.design
    assert float(slider.get_attribute("aria-valuenow")) == pytest.approx(getattr(before, name))
    slider.focus()
    n_keys = 6
    for _ in range(n_keys):
        page.keyboard.press("ArrowRight")
    step = session.w_sliders[name].step
    want = getattr(before, name) + n_keys * step
    _wait(lambda: abs(session.design.mdot_ox0 - want) < 0.5 * step)
    assert session.wait_idle(30)
    after = session.design
    assert after == before.replace(mdot_ox0=after.mdot_ox0)  # only that variable moved

    rep = evaluate_design(after).report(0)
    lam_txt = f"λ = {rep['lambda']:.4f}"
    _wait(lambda: lam_txt in _body(page))
    body = _body(page)
    assert f"{rep['dv']:.4g} m/s" in body and f"{rep['dh']:.4g} m" in body
    assert f"{rep['a_x_max_g']:.4g} g" in body
    assert rep["reason_text"] in body
    assert session.w_constraints.content != panel_before  # the panel moved with the slider
    rows = re.findall(r"(PASS|FAIL|n/a)", body.split("Constraints", 1)[1].split("View", 1)[0])
    assert len(rows) == 5
    if rep["motor_reason"] == "OK":
        assert rows[3] == ("PASS" if rep["a_x_max_g"] <= app.mission.a_x_limit_g else "FAIL")

    _tidy_for_screenshot(page)
    time.sleep(1.0)  # let the renderer draw the new meshes before the screenshot
    page.screenshot(path=str(ARTIFACTS / "explorer.png"))
    if os.environ.get("LUNAR_ASCENT_UPDATE_DOCS_IMG") == "1":  # refresh the README's screenshot on request
        (ROOT / "docs" / "img").mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ARTIFACTS / "explorer.png", ROOT / "docs" / "img" / "explorer.png")

    # --- bad input typed into the slider's number box: clipped, no traceback --------------
    lo, hi = DESIGN_SPACE.bounds(after.propellant)
    num_inputs = page.locator(".mantine-NumberInput-input")  # the number box beside each slider
    assert num_inputs.count() == len(DESIGN_SPACE)
    box = num_inputs.nth(DESIGN_SPACE.index("L_g"))
    box.fill("99")
    box.press("Enter")
    _wait(lambda: session.design.L_g != after.L_g)  # the client clamps or we clip: either way in bounds
    assert session.wait_idle(30)
    assert session.design.L_g == hi[DESIGN_SPACE.index("L_g")]
    # rapid drags: many keys without waiting
    slider = page.get_by_role("slider").nth(DESIGN_SPACE.index("t_co"))
    slider.focus()
    for _ in range(12):
        page.keyboard.press("ArrowLeft")
    assert session.wait_idle(30)
    _wait(lambda: f"λ = {evaluate_design(session.design).report(0)['lambda']:.4f}" in _body(page))

    # --- the Moon view shows the arc ------------------------------------------------------
    session.w_view.value = "Moon & ascent"
    assert session.wait_idle(30)
    _wait(lambda: "/moon/arc" in _scene_names(page))
    session.w_time.value = 0.5 * session.w_time.max
    time.sleep(1.0)
    page.screenshot(path=str(ARTIFACTS / "explorer_moon.png"))

    assert session.errors == []
    err = capfd.readouterr().err
    assert "Traceback" not in err and "exception" not in err.lower()


def test_mission_panel_payload_changes_lambda_and_m0(explorer):
    """Issue 12: type a payload into the Mission panel; the page's lambda and m_0 become
    those of the design evaluated for the new mission."""
    from model.mission_file import mission_from_keys

    app, page = explorer
    page.goto(app.url)
    page.wait_for_function("document.body.innerText.includes('λ =')", timeout=45000)
    session = _wait(lambda: next(iter(app.sessions.values()), None))
    assert session.wait_idle(30)
    before = evaluate_design(session.design, session.mission).report(0)
    _wait(lambda: f"λ = {before['lambda']:.4f}" in _body(page))
    page.get_by_role("tab", name="Mission").click()
    box = page.get_by_label("Payload [kg]")
    box.fill("300")
    box.press("Enter")
    _wait(lambda: session.mission.payload == 300.0)
    assert session.wait_idle(30)
    assert session.mission == mission_from_keys({"payload-kg": 300.0})
    rep = evaluate_design(session.design, session.mission).report(0)
    assert rep["lambda"] != before["lambda"] and rep["m_0"] < before["m_0"]
    _wait(lambda: f"λ = {rep['lambda']:.4f}" in _body(page))
    assert f"{rep['m_0']:.2f}" in _body(page)
    page.screenshot(path=str(ARTIFACTS / "explorer_mission.png"))
    assert session.errors == []
