"""A real browser on the panel: Debian's chromium driven by playwright, and `huepick serve --demo`
(the synthetic camera and the real firmware in the simulated Uno) started once for the module."""
import json
import os
import re
import signal
import subprocess
import sys

import pytest

CHROMIUM = os.environ.get("HUEPICK_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run", "--disable-sync"]
HOST_DIR = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class DemoPanel:
    """A running `huepick serve --demo` and where its simulated Uno logs what it does; with
    ``serve_args``, `huepick serve` on those instead (``logs`` then holds nothing)."""

    def __init__(self, logs, serve_args=None):
        self.logs = logs
        arguments = ["--demo", "--sim-log", str(logs)] if serve_args is None else serve_args
        self.process = subprocess.Popen(
            [sys.executable, "-m", "huepick", "serve", "--listen", "127.0.0.1:0", *arguments],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=HOST_DIR)
        printed = self.process.stdout.readline().strip()
        match = re.fullmatch(r"panel: (http://127\.0\.0\.1:\d+)/\?token=([\w-]+)", printed)
        if not match:
            self.process.kill()
            raise AssertionError(f"serve --demo printed {printed!r}; stderr: {self.process.stderr.read()}")
        self.url = printed.split(" ", 1)[1]
        self.base, self.token = match.groups()

    def uart(self):
        """[(t_us, dir, message)] of every line the simulated Uno received or sent."""
        lines = []
        with open(self.logs / "uart.jsonl") as handle:
            for raw in handle:
                entry = json.loads(raw)
                try:
                    lines.append((entry["t_us"], entry["dir"], json.loads(entry["line"])))
                except ValueError:
                    continue
        return lines

    def pulses(self):
        from huepick import arm
        with open(self.logs / "trace.csv") as handle:
            return arm.read_trace(handle)

    def close(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    panel = DemoPanel(tmp_path_factory.mktemp("sim"))
    yield panel
    panel.close()


@pytest.fixture(scope="module")
def browser():
    assert os.path.exists(CHROMIUM), (
        f"the browser tests need Debian's chromium at {CHROMIUM} (apt-get install chromium), "
        "or HUEPICK_CHROMIUM=/path/to/chromium")
    from playwright.sync_api import sync_playwright
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        yield browser
        browser.close()


@pytest.fixture
def page(browser, demo):
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = context.new_page()
    page.goto(demo.url)
    page.wait_for_function("document.querySelector('#camera').naturalWidth > 0", timeout=20000)
    yield page
    context.close()

