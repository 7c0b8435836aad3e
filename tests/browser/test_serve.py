"""`asad serve` in a real browser: headless Chromium driven over WebDriver.

Run by .ci/run (which installs Debian's chromium and chromium-driver and
selenium in its venv):

    ASAD_BIN=target/release/asad ARTEFACTS=target/serve-e2e pytest -q tests/browser

It loads the page, clicks a goal, waits for the agent to arrive, and checks
the step count against the table's own distance (`asad query --json`) and
the final position against the goal; it saves a screenshot of each page in
ARTEFACTS. In learning mode it watches the fraction of pairs known rise to 1.
"""

import json
import os
import re
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

ASAD = os.environ.get("ASAD_BIN", "target/release/asad")
ARTEFACTS = Path(os.environ.get("ARTEFACTS", "target/serve-e2e"))
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("CHROMEDRIVER", "/usr/bin/chromedriver")


def asad(*args):
    return subprocess.run([ASAD, *args], check=True, capture_output=True, text=True).stdout


class Server:
    """`asad serve ARGS --port 0` in the background; its address from stderr."""

    def __init__(self, *args):
        self.proc = subprocess.Popen(
            [ASAD, "serve", *args, "--port", "0"], stderr=subprocess.PIPE, text=True
        )
        line = self.proc.stderr.readline()
        m = re.search(r"http://(127\.0\.0\.1:\d+)/", line)
        assert m, f"no address in {line!r}"
        self.url = f"http://{m.group(1)}"

    def api(self, path):
        with urllib.request.urlopen(self.url + path, timeout=10) as r:
            return json.load(r)

    def close(self):
        self.proc.terminate()
        assert self.proc.wait(timeout=10) == 0, "serve stops cleanly on SIGTERM"


@pytest.fixture(scope="module")
def browser():
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,1000"]:
        opts.add_argument(a)
    d = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    yield d
    d.quit()


def text(d, id_):
    return d.find_element(By.ID, id_).text


def wait_text(d, id_, want, timeout=60):
    WebDriverWait(d, timeout, poll_frequency=0.1).until(lambda d: text(d, id_) == want)


def click_cell(d, label):
    """A real mouse click at the centre of the state's cell."""
    canvas = d.find_element(By.ID, "cells")
    c = d.execute_script("return window.asad.cellCenter(arguments[0])", label)
    size = canvas.size
    ActionChains(d).move_to_element_with_offset(
        canvas, int(c["x"] - size["width"] / 2), int(c["y"] - size["height"] / 2)
    ).click().perform()


def test_click_a_goal_and_the_arm_goes_there(browser, tmp_path):
    table = tmp_path / "arm.tbl"
    asad("learn", "paper-arm:20", "--until-exact", "-o", str(table))
    srv = Server(str(table))
    try:
        d = browser
        d.get(srv.url)
        wait_text(d, "status", "ready", timeout=30)
        start = text(d, "position")
        # The goal: the farthest state the table reaches from the start.
        dist = srv.api(f"/api/distances?from={start}")
        labels = srv.api("/api/world")["labels"]
        far = max((x, i) for i, x in enumerate(dist["distances"]) if x is not None)[1]
        goal = labels[far]
        click_cell(d, goal)
        wait_text(d, "status", "arrived")
        q = json.loads(asad("query", str(table), start, goal, "--json"))
        assert int(text(d, "steps")) == q["distance"] == q["path_steps"]
        assert text(d, "position") == goal
        assert text(d, "learned") == str(q["distance"])
        assert text(d, "true") == str(q["distance"]), "the table is exact"
        ARTEFACTS.mkdir(parents=True, exist_ok=True)
        d.save_screenshot(str(ARTEFACTS / "arm-table.png"))

        # A click in the workspace: the arm reaches for the point, ending in
        # the configuration the server picks for it.
        ws = d.find_element(By.ID, "workspace")
        ActionChains(d).move_to_element_with_offset(ws, -60, -80).click().perform()
        WebDriverWait(d, 60, poll_frequency=0.1).until(
            lambda d: text(d, "status") == "arrived" and text(d, "goal") != goal
        )
        here = text(d, "position")
        assert here == text(d, "goal")
        back = json.loads(asad("query", str(table), goal, here, "--json"))
        assert int(text(d, "steps")) == back["distance"]
        d.save_screenshot(str(ARTEFACTS / "arm-workspace-click.png"))
    finally:
        srv.close()


def test_learning_mode_fills_the_table_then_drives(browser):
    # Slow enough (about 4 s to exact) that the page sees it rise.
    srv = Server("grid:20x20:0.2:3", "--steps-per-second", "1000")
    try:
        d = browser
        d.get(srv.url)
        wait_text(d, "status", "ready", timeout=30)
        seen = []
        deadline = time.time() + 90
        while time.time() < deadline:
            f = d.find_element(By.ID, "fraction").get_attribute("data-fraction")
            if f:
                seen.append(float(f))
                if seen[-1] == 1.0:
                    break
            time.sleep(0.1)
        assert seen and seen[-1] == 1.0, f"fraction known: {seen[-5:]}"
        assert min(seen) < 1.0, "it rose to 1 while the page watched"
        assert all(a <= b for a, b in zip(seen, seen[1:])), "and never fell"
        assert srv.api("/api/status")["fraction_exact"] == 1.0
        start = text(d, "position")
        dist = srv.api(f"/api/distances?from={start}")
        labels = srv.api("/api/world")["labels"]
        far = max((x, i) for i, x in enumerate(dist["distances"]) if x is not None)[1]
        click_cell(d, labels[far])
        wait_text(d, "status", "arrived")
        assert text(d, "position") == labels[far]
        assert int(text(d, "steps")) == dist["distances"][far] == int(text(d, "true"))
        ARTEFACTS.mkdir(parents=True, exist_ok=True)
        d.save_screenshot(str(ARTEFACTS / "grid-learning.png"))
    finally:
        srv.close()


def test_toggle_a_cell_and_the_agent_notices_and_recovers(browser):
    # A world that changes: the learner is not told, it notices.
    srv = Server("grid:8x8:0", "--steps-per-second", "2000")
    try:
        d = browser
        d.get(srv.url)
        wait_text(d, "status", "ready", timeout=30)
        WebDriverWait(d, 90, poll_frequency=0.1).until(
            lambda d: srv.api("/api/status")["done"]
            and d.find_element(By.ID, "fraction").get_attribute("data-fraction") == "1"
        )
        assert d.find_element(By.ID, "detections").get_attribute("data-detections") == "0"
        # A wall at x = 3, y = 0..6, put in with real clicks in edit mode.
        here = text(d, "position")
        wall = [f"3,{y}" for y in range(7) if f"3,{y}" != here]
        d.find_element(By.ID, "edit").click()
        for i, cell in enumerate(wall):
            click_cell(d, cell)
            WebDriverWait(d, 20, poll_frequency=0.1).until(lambda d: text(d, "changes") == str(i + 1))
        d.find_element(By.ID, "edit").click()
        free = srv.api("/api/world")["cells"]["free"]
        assert all(free[int(c.split(",")[1]) * 8 + 3] == "0" for c in wall), free
        # The page sees it notice (detections rise) and recover (every pair
        # known and exact again).
        detections, fractions = [], []
        deadline = time.time() + 90
        while time.time() < deadline:
            detections.append(int(d.find_element(By.ID, "detections").get_attribute("data-detections")))
            f = d.find_element(By.ID, "fraction").get_attribute("data-fraction")
            fractions.append(float(f) if f else None)
            st = srv.api("/api/status")
            if (
                st["done"]
                and st["live"]["changes"] == len(wall)
                and detections[-1] > 0
                and fractions[-1] == 1.0
                and text(d, "exact") == "100.0%"
            ):
                break
            time.sleep(0.1)
        assert detections[-1] > 0, f"detections: {detections[-5:]}"
        assert fractions[-1] == 1.0, f"fraction known: {fractions[-5:]}"
        assert text(d, "exact") == "100.0%"
        assert st["pairs_reachable"] < 64 * 64
        # Driving across: around the wall, as many steps as the true distance now.
        start = text(d, "position")
        # The far side of the wall from where the agent stands.
        goal = "7,0" if int(start.split(",")[0]) < 3 else "0,0"
        route = srv.api(f"/api/route?from={start}&goal={goal}")
        click_cell(d, goal)
        wait_text(d, "status", "arrived")
        assert text(d, "position") == goal
        assert int(text(d, "steps")) == route["true_distance"] == route["steps"]
        assert any(c.startswith("3,") for c in [goal, start]) or route["true_distance"] >= 4
        ARTEFACTS.mkdir(parents=True, exist_ok=True)
        d.save_screenshot(str(ARTEFACTS / "grid-changed.png"))
    finally:
        srv.close()


def test_drag_an_obstacle_and_the_arm_world_changes(browser):
    srv = Server("paper-arm:20", "--steps-per-second", "0")
    try:
        d = browser
        d.get(srv.url)
        wait_text(d, "status", "ready", timeout=30)
        WebDriverWait(d, 90, poll_frequency=0.1).until(lambda d: srv.api("/api/status")["done"])
        before = srv.api("/api/world")
        arm = before["arm"]
        o = arm["obstacles"][0]
        centre = o["circle"][:2] if "circle" in o else [
            sum(p[0] for p in o["polygon"]) / len(o["polygon"]),
            sum(p[1] for p in o["polygon"]) / len(o["polygon"]),
        ]
        # Workspace point -> CSS pixels from the canvas's top-left corner.
        px = d.execute_script(
            "const [x, y] = arguments[0], c = document.getElementById('workspace');"
            "const [x0, y0, x1, y1] = window.asad.state.world.arm.workspace;"
            "const s = Math.min(c.width / (x1 - x0), c.height / (y1 - y0)), k = c.clientWidth / c.width;"
            "return [(x - x0) * s * k, (y1 - y) * s * k];",
            centre,
        )
        canvas = d.find_element(By.ID, "workspace")
        size = canvas.size
        ActionChains(d).move_to_element_with_offset(
            canvas, int(px[0] - size["width"] / 2), int(px[1] - size["height"] / 2)
        ).click_and_hold().move_by_offset(30, 0).move_by_offset(30, 0).release().perform()
        WebDriverWait(d, 20, poll_frequency=0.1).until(lambda d: text(d, "changes") == "1")
        after = srv.api("/api/world")
        assert after["arm"]["obstacles"][0] != o, "the obstacle moved"
        assert after["cells"]["free"] != before["cells"]["free"], "and the C-space with it"
        st = WebDriverWait(d, 90, poll_frequency=0.2).until(
            lambda d: (lambda s: s if s["done"] and s["live"]["changes"] == 1 else None)(srv.api("/api/status"))
        )
        assert st["fraction_exact"] == 1.0
        ARTEFACTS.mkdir(parents=True, exist_ok=True)
        d.save_screenshot(str(ARTEFACTS / "arm-dragged.png"))
    finally:
        srv.close()
