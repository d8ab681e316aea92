"""The phone page in a real browser (Debian's Chromium, driven by Playwright) against ``stoch-pi run`` on the sim
backend: touch the joystick and the simulated robot walks and turns (the TCP console's status says so), lift
the finger and it stands, LIMP limps it, a hidden or closed tab stops it, a wrong token is refused.

``.ci/run`` installs Chromium from Debian's packages; where it is missing the tests are skipped with the reason.
``STOCH_PI_SCREENSHOTS=DIR`` saves the phone and desktop screenshots there (the README's are made so).
"""

import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import needs_sim_distribution

playwright = pytest.importorskip("playwright.sync_api", reason="the browser tests need playwright (pip)")
CHROMIUM = shutil.which("chromium")
pytestmark = [
    needs_sim_distribution,
    pytest.mark.skipif(CHROMIUM is None, reason="no chromium here: apt install chromium (.ci/run does)"),
]
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync"]  # fmt: skip
PHONE = {"viewport": {"width": 390, "height": 844}, "device_scale_factor": 2, "is_mobile": True, "has_touch": True}
TOKEN = "phone-page-token-0123456789"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Robot:
    """``stoch-pi run --backend sim --web ... --listen ...`` in a process of its own, and its TCP console."""

    def __init__(self, tmp_path: Path, web_host="127.0.0.1", token=False):
        self.web, self.tcp = _free_port(), _free_port()
        cmd = [sys.executable, "-m", "stoch_pi", "run", "--backend", "sim", "--mode", "stand", "--realtime",
               "--web", f"{web_host}:{self.web}", "--listen", f"127.0.0.1:{self.tcp}", "--deadman", "0"]  # fmt: skip
        if token:
            path = tmp_path / "token"
            path.write_text(TOKEN)
            path.chmod(0o600)
            cmd += ["--token-file", str(path)]
        self.log = (tmp_path / "run.log").open("w")
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        self.url = f"http://127.0.0.1:{self.web}/"
        end = time.monotonic() + 60
        while True:
            try:
                self.sock = socket.create_connection(("127.0.0.1", self.tcp), timeout=2)
                break
            except OSError:
                assert self.proc.poll() is None and time.monotonic() < end, (tmp_path / "run.log").read_text()
                time.sleep(0.2)
        self.file = self.sock.makefile("rwb")
        if token:
            self.ask(f"auth {TOKEN}")
        self.wait(lambda s: s["mode"] == "stand" and not s["pose_move"], 30)

    def ask(self, line: str) -> dict:
        self.file.write(line.encode() + b"\n")
        self.file.flush()
        return json.loads(self.file.readline())

    def status(self) -> dict:
        return self.ask("status")

    def wait(self, predicate, timeout: float) -> float:
        """Seconds until the status satisfies ``predicate``; fails after ``timeout``."""
        t0 = time.monotonic()
        while True:
            status = self.status()
            if predicate(status):
                return time.monotonic() - t0
            assert time.monotonic() - t0 < timeout, status
            time.sleep(0.01)

    def close(self):
        self.sock.close()
        self.proc.terminate()
        self.proc.wait(20)
        self.log.close()


@pytest.fixture
def browser():
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield b
        b.close()


@pytest.fixture
def robot(tmp_path):
    r = Robot(tmp_path)
    yield r
    r.close()


class Finger:
    """A real touch on the page (CDP's touch events, as a phone's screen sends them)."""

    def __init__(self, page):
        self.page, self.cdp = page, page.context.new_cdp_session(page)
        box = page.locator("#ring").bounding_box()
        self.cx, self.cy, self.r = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2, box["width"] / 2

    def _touch(self, kind, x=None, y=None):
        points = [] if x is None else [{"x": x, "y": y, "id": 1}]
        self.cdp.send("Input.dispatchTouchEvent", {"type": kind, "touchPoints": points})

    def drag(self, forward: float, left: float, steps: int = 8):
        self._touch("touchStart", self.cx, self.cy)
        for i in range(1, steps + 1):
            f = i / steps
            self._touch("touchMove", self.cx - left * self.r * f, self.cy - forward * self.r * f)
            time.sleep(0.02)

    def lift(self):
        self._touch("touchEnd")


def _open(browser, url, **context):
    page = browser.new_context(**(context or PHONE)).new_page()
    page.goto(url)
    page.wait_for_function("() => document.getElementById('mode').textContent.startsWith('stand')", timeout=30000)
    return page


def test_a_touch_drag_walks_and_turns_the_robot_and_lifting_the_finger_stands_it(browser, robot):
    page = _open(browser, robot.url)
    finger = Finger(page)
    finger.drag(forward=0.9, left=0.6)
    robot.wait(lambda s: s["mode"] == "walk", 5)
    vx, wz = robot.status()["vel"]
    assert vx > 0.1 and wz > 0.0  # forward and to the left, as dragged
    time.sleep(4.0)  # the soft start's posture, then a few seconds of turning
    status = robot.status()
    assert status["mode"] == "walk" and status["yaw_rate_deg_s"] > 2.0, status  # the robot turns left
    assert page.locator("#mode").text_content().startswith("walk")  # the page's status agrees
    finger.lift()
    assert robot.wait(lambda s: s["mode"] == "stand", 1.0) <= 0.3
    if os.environ.get("STOCH_PI_SCREENSHOTS"):
        out = Path(os.environ["STOCH_PI_SCREENSHOTS"])
        finger.drag(forward=0.9, left=0.3)
        time.sleep(1.5)
        page.screenshot(path=str(out / "phone-page.png"))
        finger.lift()
        desktop = _open(browser, robot.url, viewport={"width": 1280, "height": 760})
        time.sleep(0.5)
        desktop.screenshot(path=str(out / "phone-page-desktop.png"))


def test_limp_limps_it_and_a_refusal_is_shown_with_its_reason(browser, robot):
    page = _open(browser, robot.url)
    page.locator("#limp").tap()
    robot.wait(lambda s: s["mode"] == "limp", 2)
    assert robot.ask("gait bound")["ok"]  # the TCP console and the page at once: stop and gaits from either
    page.wait_for_function("() => document.querySelector('#gaits button.on')?.textContent === 'bound'", timeout=3000)
    robot.ask("gait trot")
    page.evaluate("send('vel 99 0')")  # what a stale page could send: refused, and said so
    page.wait_for_function("() => document.getElementById('note').textContent.includes('vel VX must be in')",
                           timeout=3000)  # fmt: skip


def _walking(browser, robot):
    page = _open(browser, robot.url)
    finger = Finger(page)
    finger.drag(forward=0.8, left=0.0)
    robot.wait(lambda s: s["mode"] == "walk", 5)
    return page, finger


HIDE = """() => { Object.defineProperty(document, "hidden", {value: true});
                 Object.defineProperty(document, "visibilityState", {value: "hidden"});
                 document.dispatchEvent(new Event("visibilitychange")); }"""  # what the browser does


def test_a_hidden_tab_a_paused_page_and_a_closed_tab_each_stop_the_robot_within_0_3_s(browser, robot):
    page, finger = _walking(browser, robot)
    hidden = time.monotonic()  # the tab went to the background: the page says goodbye
    page.evaluate(HIDE)
    robot.wait(lambda s: s["mode"] == "stand", 1.0)
    assert time.monotonic() - hidden <= 0.3
    page.close()

    page, finger = _walking(browser, robot)
    finger.cdp.send("Debugger.enable")
    paused = time.monotonic()  # the phone locked: its scripts stop, with no goodbye; the socket stays open
    finger.cdp.send("Debugger.pause")
    robot.wait(lambda s: s["mode"] == "stand", 1.0)
    assert time.monotonic() - paused <= 0.3
    finger.cdp.send("Debugger.resume")
    page.close()

    page, _ = _walking(browser, robot)
    closed = time.monotonic()
    page.context.close()  # the tab closed, a finger still on the joystick
    robot.wait(lambda s: s["mode"] == "stand", 1.0)
    assert time.monotonic() - closed <= 0.3


def test_off_loopback_a_wrong_token_is_refused_and_the_right_one_kept(browser, tmp_path):
    robot = Robot(tmp_path, web_host="0.0.0.0", token=True)
    try:
        context = browser.new_context(**PHONE)
        page = context.new_page()
        page.goto(robot.url)
        page.wait_for_selector("#auth", state="visible", timeout=30000)  # no token yet: asked for one
        page.fill("#token", "not-the-token-at-all")
        page.click("#auth button")
        page.wait_for_selector("#auth", state="visible", timeout=30000)  # refused: asked again
        assert page.locator("#mode").text_content() == "–" and robot.status()["mode"] == "stand"
        page.fill("#token", TOKEN)
        page.click("#auth button")
        page.wait_for_function("() => document.getElementById('mode').textContent.startsWith('stand')", timeout=30000)
        page.reload()  # kept by the page: no question the second time
        page.wait_for_function("() => document.getElementById('mode').textContent.startsWith('stand')", timeout=30000)
        assert not page.locator("#auth").is_visible()
    finally:
        robot.close()
