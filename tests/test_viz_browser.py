"""End to end: `culture-sim view` serves the page; headless Chromium presses Step and Play.

Needs Debian's Chromium (/usr/bin/chromium), Playwright for Python (driving that binary: no
browser download) and the [viz] extra; .ci/run installs all three. Where one is missing the
test is skipped with the reason, never passed; with ``CULTURE_SIM_REQUIRE_BROWSER=1`` (as
.ci/run sets) it fails instead.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import socket
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path

import pytest

CHROMIUM = os.environ.get("CULTURE_SIM_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
# As root, on a closed network: no sandbox, and none of Chromium's own background traffic.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
]

SCENARIO = """\
name: viz-e2e
seed: 3
replicates: 1
exposures: 3
agents:
  - {id: model0, lengths: [20, 20, 20], behaviour: paper.c}
  - {id: imitator0, lengths: [30, 30]}
  - {id: imitator1, lengths: [20, 20, 20]}
graph: {kind: chain}
alice: {looseness: 0.1, synchronize: true}
"""

# The PNG behind the arms picture, fetched from its blob URL: (size, 32-bit hash).
IMAGE_DIGEST = textwrap.dedent("""
    async () => {
      const img = document.querySelector('.culture-arms img');
      if (!img || !img.src) return null;
      const buf = new Uint8Array(await (await fetch(img.src)).arrayBuffer());
      let h = 0;
      for (const x of buf) h = (Math.imul(h, 31) + x) >>> 0;
      return [buf.length, h];
    }
""")


def _missing() -> str | None:
    if not Path(CHROMIUM).exists():
        return f"no Chromium at {CHROMIUM} (apt-get install chromium; .ci/run does)"
    for mod, what in (
        ("playwright", "playwright (pip install playwright)"),
        ("solara", "the [viz] extra (pip install 'culture-sim[viz]')"),
        ("culture_sim.cli", "the culture-sim command line"),
    ):
        if importlib.util.find_spec(mod) is None:
            return f"{what} is not installed"
    return None


REQUIRED = os.environ.get("CULTURE_SIM_REQUIRE_BROWSER") == "1"
if not REQUIRED:
    pytestmark = pytest.mark.skipif(_missing() is not None, reason=str(_missing()))


@pytest.fixture(autouse=True)
def _browser_present():
    if _missing() is not None:  # only reached when REQUIRED
        pytest.fail(f"CULTURE_SIM_REQUIRE_BROWSER=1 but {_missing()}")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_http(url: str, proc: subprocess.Popen, timeout: float = 90.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise AssertionError(
                f"the server exited with {proc.returncode}: "
                f"{proc.stdout.read() if proc.stdout else ''}"
            )
        try:
            with urllib.request.urlopen(url, timeout=5) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.3)
    raise AssertionError(f"no answer from {url} within {timeout:.0f} s")


@pytest.fixture
def server(tmp_path):
    """`culture-sim view` on a free loopback port; stopped (by its pid) afterwards."""
    scenario = tmp_path / "viz-e2e.yaml"
    scenario.write_text(SCENARIO)
    port = _free_port()
    env = dict(os.environ, SOLARA_TELEMETRY_MIXPANEL_ENABLE="False", PYTHONUNBUFFERED="1")
    log = open(tmp_path / "server.log", "w+")  # noqa: SIM115 - closed below
    proc = subprocess.Popen(
        [sys.executable, "-m", "culture_sim", "view", str(scenario), "--port", str(port)],
        stdout=log,
        stderr=subprocess.STDOUT,
        env=env,
        cwd=tmp_path,
    )
    try:
        _wait_http(f"http://127.0.0.1:{port}/", proc)
        yield f"http://127.0.0.1:{port}/"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=15)
        log.seek(0)
        tail = log.read()[-3000:]
        log.close()
        print(tail)


def _tick(page) -> int:
    text = page.locator(".culture-status").inner_text()
    return int(text.split("tick", 1)[1].split("/", 1)[0])


def test_step_and_play_change_the_arm_picture(server, tmp_path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS, timeout=60_000
        )
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(server, timeout=90_000)
            page.wait_for_selector(".culture-arms img", timeout=90_000)
            page.wait_for_selector(".culture-status", timeout=30_000)
            assert _tick(page) == 0
            before = page.evaluate(IMAGE_DIGEST)
            assert before is not None and before[0] > 1000

            # the first click can land before the page's websocket is wired: press again, for
            # up to 90 s (a loaded machine answers the first step slowly)
            step = page.get_by_role("button", name="Step")
            deadline = time.monotonic() + 90
            while time.monotonic() < deadline:
                step.click()
                try:
                    page.wait_for_function(
                        "() => /tick [1-9]/.test(document.querySelector('.culture-status')"
                        ".innerText)",
                        timeout=8_000,
                    )
                    break
                except Exception:  # noqa: BLE001 - playwright's TimeoutError
                    continue
            assert _tick(page) >= 1
            after = None
            for _ in range(40):  # the new picture arrives just after the status line
                after = page.evaluate(IMAGE_DIGEST)
                if after != before:
                    break
                time.sleep(0.25)
            assert after != before, "Step did not change the arm picture"

            page.get_by_role("button", name="▶").click()
            page.wait_for_function(
                r"() => { const m = /tick (\d+)/.exec(document.querySelector("
                r"'.culture-status').innerText); return m && +m[1] >= 5; }",
                timeout=60_000,
            )
            page.get_by_role("button", name="❚❚").click()
            played = page.evaluate(IMAGE_DIGEST)
            assert played not in (before, after)
            page.screenshot(path=str(tmp_path / "page.png"), full_page=True)
        finally:
            browser.close()
