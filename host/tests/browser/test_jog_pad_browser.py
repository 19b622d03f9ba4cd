"""The jog pad in chromium against `huepick serve` on the scripted firmware, whose jogs take a
while to arrive: a click while a jog moves sends nothing, a busy refusal is shown, Stop wins;
and the header shows the serial link dropped and back."""
import time

import pytest
from conftest import DemoPanel
from fake_firmware import TcpFirmware
from test_panel import PanelArm

from huepick.calib import save_model
from huepick.synthetic import default_camera

JOG_S = 1.5     # how long each of the scripted firmware's moves takes to arrive


@pytest.fixture(scope="module")
def scripted(tmp_path_factory):
    fake = PanelArm()
    fake.step_time = JOG_S
    transport = TcpFirmware(fake).start()
    fake.transport = transport
    logs = tmp_path_factory.mktemp("jog")
    save_model(str(logs / "camera.yaml"), default_camera())
    panel = DemoPanel(logs, ["--source", "synthetic", "--port", transport.url, "--calib", str(logs / "camera.yaml")])
    yield fake, panel
    panel.close()
    transport.close()


@pytest.fixture
def pad(browser, scripted):
    fake, panel = scripted
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = context.new_page()
    page.goto(panel.url)
    page.wait_for_selector("#link-state:has-text('panel connected')", timeout=20000)
    while fake.state != "idle":
        time.sleep(0.05)
    yield fake, panel, page
    context.close()


def jogs(fake):
    return [r for r in fake.received if r.get("cmd") == "jog"]


def test_clicks_while_a_jog_moves_send_nothing_until_it_arrives(pad):
    fake, _, page = pad
    before, tip = len(jogs(fake)), list(fake.tip)
    page.select_option("#jog-step", "5")
    x_plus = page.locator('[data-jog="dx"][data-sign="1"]')
    x_plus.click()
    page.wait_for_selector('[data-jog="dx"][data-sign="1"]:disabled', timeout=5000)
    x_plus.click(force=True)            # a disabled button: the click does nothing
    page.locator('[data-jog="dz"][data-sign="1"]').click(force=True)
    assert len(jogs(fake)) == before + 1
    page.wait_for_selector('[data-jog="dx"][data-sign="1"]:enabled', timeout=10000)
    assert fake.tip == [tip[0] + 5, tip[1], tip[2]]
    assert page.locator("#jog-state").inner_text() == ""
    x_plus.click()
    page.wait_for_selector('[data-jog="dx"][data-sign="1"]:enabled', timeout=10000)
    assert [j["dx"] for j in jogs(fake)[before:]] == [5, 5]


def test_a_jog_refused_busy_says_so_and_frees_the_pad(pad):
    fake, panel, page = pad
    other_tab = page.request.post(panel.base + "/api/jog", data={"dy": 5})
    assert other_tab.status == 200
    page.click('[data-jog="dx"][data-sign="-1"]')
    page.wait_for_selector("#jog-state:has-text('busy')", timeout=5000)
    assert page.locator('[data-jog="dx"][data-sign="-1"]').is_enabled()
    refused = jogs(fake)[-1]
    assert refused["dx"] == -10 and {"ok": False, "error": "busy", "id": refused["id"]} in fake.sent


def test_stop_ends_the_jog_at_once_and_frees_the_pad(pad):
    fake, _, page = pad
    page.click('[data-jog="dz"][data-sign="-1"]')
    page.wait_for_selector('[data-jog="dz"][data-sign="-1"]:disabled', timeout=5000)
    page.click("#stop")
    page.wait_for_selector('[data-jog="dz"][data-sign="-1"]:enabled', timeout=JOG_S * 1000 / 2)
    assert "jog ended: stopped" in page.locator("#jog-state").inner_text()
    stopped = [m for m in fake.sent if m.get("event") == "stopped"]
    assert stopped[-1]["id"] == jogs(fake)[-1]["id"]


def test_the_header_shows_the_serial_link_come_back_with_how_the_firmware_started(pad):
    fake, panel, page = pad  # the last test of the module: it drops the module's link
    page.wait_for_selector("#arm-link:has-text('arm connected')", timeout=5000)
    fake.start = "resumed"
    fake.transport.drop()  # the firmware went away; the port takes a new opening at once
    page.wait_for_selector("#arm-link:has-text('arm reconnected, the firmware started: resumed')",
                           timeout=10000)
    assert page.locator("#events li:has-text('disconnected')").count() >= 1
    assert fake.transport.connections == 2
    status = page.request.get(panel.base + "/api/status").json()
    assert status["link"] == {"error": None, "reconnections": 1}
