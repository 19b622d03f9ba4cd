"""The panel's controller, HTTP API, token guard and demo scene, against a scripted firmware."""
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.request

import pytest
from fake_firmware import FakeArm, PtyFirmware, TcpFirmware
from starlette.testclient import TestClient

from huepick import arm
from huepick.calib import save_model
from huepick.colors import parse_color
from huepick.link import ArmLink, LinkClosed
from huepick.panel.controller import ArmController, plates_of
from huepick.panel.registration import arm_frame_tip, fit_arm_pose
from huepick.panel.server import COOKIE, Panel, build_app
from huepick.panel.vision import Vision
from huepick.synthetic import ArmScene, SceneFeed, SceneObject, SyntheticCamera, default_camera

SETTINGS = {"L1": 105.0, "L2": 98.0, "L3": 150.0, "base_h": 70.0, "arm_x": 40.0, "arm_y": -110.0,
            "arm_yaw": 90.0, "plate_x": -80.0, "plate_y": -50.0, "plate2_x": 150.0, "plate2_y": -30.0,
            "grip_open": 60.0, "grip_closed": 0.0, "base_lo": -90.0, "base_hi": 90.0,
            **{f"{s}_zero": 1500.0 for s in arm.SERVOS},
            **{f"{s}_us_deg": (-11.11 if s in ("shoulder", "wrist") else 11.11) for s in arm.SERVOS}}


class PanelArm(FakeArm):
    """The scripted firmware with what the panel uses besides moves and picks: get, set,
    joint, a status with the tip, a save that fails; ``hold_status`` keeps a status reply
    back until the next line."""

    def __init__(self):
        super().__init__()
        self.tip = [100.0, 0.0, 50.0]
        self.hold_status = False
        self._held = []

    def handle(self, raw):
        request = json.loads(raw)
        ident = {"id": request["id"]} if "id" in request else {}
        command = request.get("cmd")

        def reply(**fields):
            return json.dumps({"ok": True, **ident, **fields})

        if command == "status":
            self.received.append(request)
            line = reply(state=self.state, angles=[0, 0, 60, 60], pulses=[1500] * 6, grip="open", tip=self.tip)
            if self.hold_status:
                self.hold_status = False
                self._held.append(line)
                return []
            return [line]
        held, self._held = self._held, []
        if command == "get":
            self.received.append(request)
            return [reply(**SETTINGS)] + held
        if command == "set":
            self.received.append(request)
            return [reply()] + held
        if command == "joint":
            self.received.append(request)
            return [reply()] + held
        if command == "save":  # as a firmware whose EEPROM does not take the write
            self.received.append(request)
            return [json.dumps({"ok": False, **ident, "error": "eeprom"})] + held
        return super().handle(raw) + held


@pytest.fixture
def served():
    fake = PanelArm()
    transport = PtyFirmware(fake).start()
    controller = ArmController(ArmLink.open(transport.url), poll_idle=60.0, poll_busy=60.0)
    controller.start()
    scene = ArmScene([SceneObject("red", x=80.0, y=30.0, radius=14.0)])
    camera = SyntheticCamera(default_camera(), seed=3)
    vision = Vision(SceneFeed(camera, scene), camera.model, {"red": parse_color("red")},
                    lambda: (controller.settings, controller.status)).start()
    panel = Panel(controller, vision, {"red": 1})
    vision.wait_newer(0, 10.0)
    yield fake, panel, TestClient(build_app(panel), base_url="http://127.0.0.1:8000")
    vision.close()
    controller.close()
    transport.close()


def authorized(panel):
    return {"Authorization": f"Bearer {panel.token}"}


def sent(fake, command):
    return [r for r in fake.received if r.get("cmd") == command]


# -- who may move the arm ------------------------------------------------------------

def test_every_route_refuses_a_request_without_the_token(served):
    _, panel, client = served
    for method, path in (("get", "/"), ("get", "/api/status"), ("post", "/api/stop"),
                         ("post", "/api/pick"), ("get", "/static/panel.js")):
        response = getattr(client, method)(path)
        assert response.status_code == 401, path
        assert response.json()["error"] == "unauthorized"
    wrong = client.get("/api/status", headers={"Authorization": "Bearer " + "x" * len(panel.token)})
    assert wrong.status_code == 401


def test_the_printed_url_sets_the_cookie_that_lets_the_page_in(served):
    _, panel, client = served
    opened = client.get(f"/?token={panel.token}", follow_redirects=False)
    assert opened.status_code == 303 and opened.headers["location"] == "/"
    assert COOKIE in opened.cookies
    assert "httponly" in opened.headers["set-cookie"].lower()
    page = client.get("/")
    assert page.status_code == 200 and 'id="camera"' in page.text and 'id="stop"' in page.text
    assert client.get("/api/status").status_code == 200


def test_a_token_in_the_query_opens_only_the_page(served):
    _, panel, client = served
    fresh = TestClient(client.app, base_url="http://127.0.0.1:8000")
    assert fresh.get(f"/api/status?token={panel.token}").status_code == 401


def test_requests_from_another_origin_are_refused_even_with_the_token(served):
    fake, panel, client = served
    before = len(fake.received)
    response = client.post("/api/stop", headers={**authorized(panel), "Origin": "http://evil.example"})
    assert response.status_code == 403
    assert len(fake.received) == before
    same = client.get("/api/status", headers={**authorized(panel), "Origin": "http://127.0.0.1:8000"})
    assert same.status_code == 200


def test_a_websocket_without_the_token_is_closed_before_it_opens(served):
    _, panel, client = served
    from starlette.websockets import WebSocketDisconnect
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect("/api/ws") as socket:
            socket.receive_json()


# -- the API -----------------------------------------------------------------------------

def test_status_has_the_arm_objects_camera_and_plate(served):
    _, panel, client = served
    status = client.get("/api/status", headers=authorized(panel)).json()
    assert status["arm"]["state"] == "idle" and status["arm"]["tip"] == [100.0, 0.0, 50.0]
    assert status["camera"]["width"] == 640 and status["camera"]["height"] == 480
    assert status["plate"] == {"world": [-80.0, -50.0]}
    [red] = status["objects"]
    assert red["color"] == "red" and red["on_plate"] is None
    assert math.dist(red["world"], (80.0, 30.0)) < 1.5
    u, v = red["pixel"]
    assert 0 < u < 640 and 0 < v < 480


def test_pick_goes_to_the_arm_with_its_plate(served):
    fake, panel, client = served
    reply = client.post("/api/pick", json={"x": 80, "y": 30, "plate": 2}, headers=authorized(panel))
    assert reply.status_code == 200 and reply.json()["ok"] is True
    [pick] = sent(fake, "pick")
    assert (pick["x"], pick["y"], pick["plate"]) == (80, 30, 2)


@pytest.mark.parametrize("body, why", [
    ({"x": "80", "y": 30}, "'x' must be a finite number"),
    ({"y": 30}, "'x' is missing"),
    ({"x": 80, "y": 30, "plate": 7}, "there is no plate 7"),
    ({"x": 80, "y": 30, "z": 5}, "unknown key(s) z"),
])
def test_a_bad_pick_is_refused_and_nothing_is_sent(served, body, why):
    fake, panel, client = served
    before = len(fake.received)
    reply = client.post("/api/pick", json=body, headers=authorized(panel))
    assert reply.status_code == 400
    assert why in reply.json()["why"]
    assert len(fake.received) == before


def test_a_jog_goes_to_the_firmware_as_it_is_and_moves_the_tip_by_the_asked_amounts(served):
    fake, panel, client = served
    before = len(fake.received)
    reply = client.post("/api/jog", json={"dz": 10, "dpitch": -5}, headers=authorized(panel))
    assert reply.status_code == 200 and reply.json()["ok"] is True
    [jog] = fake.received[before:]  # no status first: the firmware moves from where the tip is
    assert jog == {"cmd": "jog", "dz": 10, "dpitch": -5, "id": reply.json()["id"]}
    panel.controller.request({"cmd": "status"})
    assert panel.controller.status["tip"] == [100.0, 0.0, 60.0] and fake.pitch == 85.0
    assert client.post("/api/jog", json={"dx": -20.5, "dy": 3}, headers=authorized(panel)).status_code == 200
    assert fake.tip == [79.5, 3.0, 60.0]


@pytest.mark.parametrize("body, why", [
    ({}, "at least one of dx, dy, dz, dpitch"),
    ({"dx": "1"}, "'dx' must be a finite number"),
    ({"dx": True}, "'dx' must be a finite number"),
    ({"x": 100}, "unknown key(s) x"),
])
def test_a_bad_jog_is_refused_and_nothing_is_sent(served, body, why):
    fake, panel, client = served
    before = len(fake.received)
    reply = client.post("/api/jog", json=body, headers=authorized(panel))
    assert reply.status_code == 400 and why in reply.json()["why"]
    assert len(fake.received) == before


def test_a_jog_while_the_last_one_moves_is_refused_busy_and_stop_ends_it(served):
    fake, panel, client = served
    fake.step_time = 0.5  # the first jog's arrived comes half a second after its ok
    first = client.post("/api/jog", json={"dx": 10}, headers=authorized(panel))
    assert first.status_code == 200
    second = client.post("/api/jog", json={"dx": 10}, headers=authorized(panel))
    assert second.status_code == 422 and second.json()["error"] == "busy"
    assert client.post("/api/stop", headers=authorized(panel)).json()["ok"] is True
    stopped = [e for e in panel.controller.events if e.get("event") == "stopped"]
    for _ in range(100):
        if stopped:
            break
        threading.Event().wait(0.02)
        stopped = [e for e in panel.controller.events if e.get("event") == "stopped"]
    assert stopped[-1]["id"] == first.json()["id"]
    assert fake.tip == [100.0, 0.0, 50.0]  # stopped before the end: neither jog got there
    fake.step_time = 0.0
    assert client.post("/api/jog", json={"dx": 10}, headers=authorized(panel)).status_code == 200


def test_joint_is_sent_as_the_firmware_command(served):
    fake, panel, client = served
    assert client.post("/api/joint", json={"joint": "elbow", "deg": 30}, headers=authorized(panel)).status_code == 200
    assert sent(fake, "joint")[-1]["joint"] == "elbow" and sent(fake, "joint")[-1]["deg"] == 30
    assert client.post("/api/joint", json={"joint": "knee", "deg": 3}, headers=authorized(panel)).status_code == 400


def test_set_refreshes_the_settings_and_refuses_too_many_keys(served):
    fake, panel, client = served
    gets = len(sent(fake, "get"))
    assert client.post("/api/set", json={"speed": 60}, headers=authorized(panel)).status_code == 200
    assert sent(fake, "set")[-1]["speed"] == 60
    assert len(sent(fake, "get")) == gets + 1
    many = {f"k{i}": i for i in range(11)}
    assert client.post("/api/set", json=many, headers=authorized(panel)).status_code == 400


def test_a_refusal_of_the_firmware_is_passed_on_with_422(served):
    _, panel, client = served
    reply = client.post("/api/save", headers=authorized(panel))
    assert reply.status_code == 422 and reply.json()["error"] == "eeprom"


def test_tune_suggests_a_range_that_covers_the_clicked_object(served):
    _, panel, client = served
    [red] = client.get("/api/status", headers=authorized(panel)).json()["objects"]
    reply = client.post("/api/tune", json={"u": red["pixel"][0], "v": red["pixel"][1], "name": "mine"},
                        headers=authorized(panel)).json()
    tuned = parse_color(reply["range"])
    assert reply["inside"] > 0.9 and reply["outside"] < 0.02
    assert tuned.wraps  # red's hue sits around 0


def test_the_stream_is_mjpeg(served):
    _, panel, client = served
    with client.stream("GET", "/api/stream", headers=authorized(panel)) as response:
        assert response.headers["content-type"].startswith("multipart/x-mixed-replace")
        head = b""
        for chunk in response.iter_bytes():
            head += chunk
            if b"\xff\xd9" in head:
                break
    assert head.startswith(b"--frame\r\nContent-Type: image/jpeg") and b"\xff\xd8" in head
    panel.vision.close()  # ends the endless stream so that the client can go


def test_the_websocket_tells_every_tab_the_same_events(served):
    fake, panel, client = served
    with client.websocket_connect("/api/ws", headers=authorized(panel)) as first, \
            client.websocket_connect("/api/ws", headers=authorized(panel)) as second:
        assert first.receive_json()["type"] == "snapshot" and second.receive_json()["type"] == "snapshot"
        client.post("/api/pick", json={"x": 80, "y": 30}, headers=authorized(panel))

        def next_pick(socket):
            while True:
                message = socket.receive_json()
                if message["type"] == "event" and message["data"]["event"] == "pick":
                    return message["data"]
        assert next_pick(first)["step"] == next_pick(second)["step"] == "open"


# -- the controller --------------------------------------------------------------------

def test_stop_goes_out_while_a_queued_request_waits_for_its_reply(served):
    fake, panel, _ = served
    fake.hold_status = True  # the status reply comes only after the next line arrives
    replies = {}
    waiting = threading.Thread(target=lambda: replies.update(status=panel.controller.request({"cmd": "status"})))
    waiting.start()
    while not fake.received or fake.received[-1].get("cmd") != "status":
        threading.Event().wait(0.01)
    stopped = panel.controller.stop()
    waiting.join(timeout=5)
    assert stopped["ok"] is True
    assert replies["status"]["state"] == "idle"
    assert [r["cmd"] for r in fake.received[-2:]] == ["status", "stop"]


def test_requests_from_many_threads_each_get_their_own_reply(served):
    fake, panel, _ = served
    results = {}

    def ask(n):
        results[n] = panel.controller.request({"x": 10 + n, "y": 0})

    threads = [threading.Thread(target=ask, args=(n,)) for n in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=5)
    moves = {r["id"]: r["x"] for r in fake.received if r.get("x") is not None and "cmd" not in r}
    for n, reply in results.items():
        assert moves[reply["id"]] == 10 + n


def test_a_pick_waits_for_its_done_step(served):
    _, panel, _ = served
    reply, end = panel.controller.pick({"cmd": "pick", "x": 80, "y": 30})
    assert reply["ok"] is True and end["step"] == "done" and end["id"] == reply["id"]
    assert panel.controller.pick_step == "done"


def wait_until(condition, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "the condition did not come true"
        time.sleep(0.02)


def test_the_controller_reopens_a_dropped_port_and_shows_the_firmware_back(tmp_path):
    port = tmp_path / "ttyACM0"  # a name that stays, as udev's for a USB serial port
    first = PtyFirmware(PanelArm()).start()
    os.symlink(first.url, port)
    controller = ArmController(ArmLink.open(str(port)), poll_idle=60.0, poll_busy=60.0, reconnect_every=0.2)
    told = []
    controller.add_listener(lambda kind, message: told.append((kind, message)))
    controller.start()
    restarted = PanelArm()
    try:
        first.disconnect()  # the cable pulled, or the simulated Uno killed
        wait_until(lambda: controller.error)
        assert "trying the port again every 0.2 s" in controller.error
        with pytest.raises(LinkClosed):
            controller.request({"cmd": "status"})
        time.sleep(0.6)  # tries at a port that is not there
        assert controller.reconnections == 0 and controller.error
        restarted.start = "resumed"
        second = PtyFirmware(restarted).start()
        os.remove(port)
        os.symlink(second.url, port)  # the cable put back: the same name, a new device
        wait_until(lambda: controller.error is None and controller.reconnections == 1)
        wait_until(lambda: sent(restarted, "get") and sent(restarted, "status"))  # settings read again
        assert controller.request({"cmd": "status"})["ok"] is True
        kinds = [kind for kind, _ in told]
        assert kinds.index("error") < kinds.index("link")
        boots = [m["start"] for kind, m in told if kind == "event" and m["event"] == "boot"]
        assert boots == ["home", "resumed"]
        [(_, back)] = [(k, m) for k, m in told if k == "link"]
        assert back["up"] is True and back["boot"]["start"] == "resumed"
        second.close()
    finally:
        controller.close()
        first.close()


def test_the_page_shows_the_arm_link_state_and_the_status_carries_it(served):
    fake, panel, client = served
    assert 'id="arm-link"' in client.get("/", headers=authorized(panel)).text
    assert client.get("/api/status", headers=authorized(panel)).json()["link"] == {"error": None, "reconnections": 0}


def test_plates_are_numbered_or_the_single_one():
    assert plates_of(SETTINGS) == {1: [-80.0, -50.0], 2: [150.0, -30.0]}
    assert plates_of({"plate_x": 60, "plate_y": -150}) == {1: [60, -150]}


# -- the demo scene ----------------------------------------------------------------------

def pulses_for(settings, angles):
    return [settings[f"{s}_zero"] + angles[s] * settings[f"{s}_us_deg"] for s in arm.SERVOS]


def reaching(settings, x, y, grip, z=15.0):
    """Joint angles that put the tip on world (x, y, z), as steep as the arm allows (inverse
    kinematics of the chain arm.chain_points describes: angles from vertical, summed)."""
    heading = math.degrees(math.atan2(y - settings["arm_y"], x - settings["arm_x"])) - settings["arm_yaw"]
    reach = math.hypot(x - settings["arm_x"], y - settings["arm_y"])
    l1, l2, l3 = settings["L1"], settings["L2"], settings["L3"]
    for pitch in range(90, -1, -1):
        last = math.radians(90 + pitch)
        wrist_r, wrist_z = reach - l3 * math.sin(last), z - l3 * math.cos(last) - settings["base_h"]
        cos_elbow = (wrist_r ** 2 + wrist_z ** 2 - l1 ** 2 - l2 ** 2) / (2 * l1 * l2)
        if abs(cos_elbow) <= 1:
            elbow = math.acos(cos_elbow)
            shoulder = math.atan2(wrist_r, wrist_z) - math.atan2(l2 * math.sin(elbow), l1 + l2 * math.cos(elbow))
            return {"base": heading, "shoulder": math.degrees(shoulder), "elbow": math.degrees(elbow),
                    "wrist": math.degrees(last - shoulder - elbow), "roll": 0.0, "grip": grip}
    raise AssertionError(f"({x}, {y}, {z}) is out of the arm's reach")


def test_the_scene_follows_the_gripper_from_the_grasp_to_the_release():
    token = SceneObject("red", x=80.0, y=30.0, radius=14.0)
    other = SceneObject("blue", x=0.0, y=60.0, radius=14.0)
    scene = ArmScene([token, other])
    grasp_open = reaching(SETTINGS, 80.0, 30.0, SETTINGS["grip_open"])
    assert not scene.follow(SETTINGS, pulses_for(SETTINGS, grasp_open))
    assert scene.follow(SETTINGS, pulses_for(SETTINGS, {**grasp_open, "grip": 5.0}))
    assert scene.on_table() == [other]
    release = reaching(SETTINGS, -80.0, -50.0, 5.0)
    assert not scene.follow(SETTINGS, pulses_for(SETTINGS, release))
    assert scene.follow(SETTINGS, pulses_for(SETTINGS, {**release, "grip": 55.0}))
    tip = arm.tip_position(SETTINGS, release)
    assert scene.on_table() == [token, other]
    assert (token.x, token.y) == pytest.approx(tip[:2])
    assert scene.version == 2


def test_a_gripper_closing_on_nothing_takes_nothing():
    scene = ArmScene([SceneObject("red", x=80.0, y=30.0, radius=14.0)])
    away = reaching(SETTINGS, 20.0, -20.0, SETTINGS["grip_open"])
    scene.follow(SETTINGS, pulses_for(SETTINGS, away))
    assert not scene.follow(SETTINGS, pulses_for(SETTINGS, {**away, "grip": 0.0}))
    assert scene.carried is None and scene.version == 0


# -- registering the arm ---------------------------------------------------------------------

def test_the_arm_pose_fit_recovers_position_and_yaw_from_touched_points(rng):
    true_x, true_y, true_yaw = 40.0, -110.0, 90.0
    yaw = math.radians(true_yaw)
    world = [(0.0, 0.0), (125.0, 0.0), (0.0, 200.0), (125.0, 200.0)]
    arm_points = []
    for wx, wy in world:
        dx, dy = wx - true_x, wy - true_y
        ax = math.cos(yaw) * dx + math.sin(yaw) * dy
        ay = -math.sin(yaw) * dx + math.cos(yaw) * dy
        arm_points.append((ax + rng.normal(0, 0.5), ay + rng.normal(0, 0.5)))
    pose = fit_arm_pose(arm_points, world)
    assert pose.x == pytest.approx(true_x, abs=1.5)
    assert pose.y == pytest.approx(true_y, abs=1.5)
    assert pose.yaw == pytest.approx(true_yaw, abs=0.5)
    assert 0.1 < pose.rms_mm < 1.5
    assert pose.settings() == {"arm_x": round(pose.x, 1), "arm_y": round(pose.y, 1), "arm_yaw": round(pose.yaw, 1)}


def test_an_exact_fit_has_no_residual_and_too_few_or_bunched_points_are_refused():
    exact = fit_arm_pose([(100, 0), (0, 100), (-100, 0)], [(100, 0), (0, 100), (-100, 0)])
    assert (exact.x, exact.y, exact.yaw, exact.rms_mm) == pytest.approx((0, 0, 0, 0), abs=1e-9)
    with pytest.raises(ValueError, match="at least 3"):
        fit_arm_pose([(0, 0), (1, 1)], [(0, 0), (1, 1)])
    with pytest.raises(ValueError, match="apart"):
        fit_arm_pose([(0, 0), (1, 1), (2, 0)], [(0, 0), (1, 1), (2, 0)])


def test_the_tip_in_the_arm_frame_ignores_where_the_arm_is_set_to_stand():
    angles = {"base": 30.0, "shoulder": 20.0, "elbow": 40.0, "wrist": 120.0}
    moved = {**SETTINGS, "arm_x": 500.0, "arm_y": -300.0, "arm_yaw": 77.0}
    assert arm_frame_tip(SETTINGS, angles) == pytest.approx(arm_frame_tip(moved, angles))
    x, y = arm_frame_tip(SETTINGS, angles)
    assert math.degrees(math.atan2(y, x)) == pytest.approx(30.0)


# -- the command ------------------------------------------------------------------------------

@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_serve_sends_stop_before_it_exits_130_on_a_signal(tmp_path, signum):
    fake = PanelArm()
    transport = TcpFirmware(fake).start()
    calib = tmp_path / "camera.yaml"
    save_model(str(calib), default_camera())
    process = subprocess.Popen([sys.executable, "-m", "huepick", "serve", "--source", "synthetic",
                                "--port", transport.url, "--calib", str(calib), "--listen", "127.0.0.1:0"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               cwd=os.path.dirname(os.path.dirname(__file__)))
    try:
        printed = process.stdout.readline().strip()
        match = re.fullmatch(r"panel: (http://127\.0\.0\.1:\d+)/\?token=([\w-]+)", printed)
        assert match, printed + process.stderr.read() if process.poll() is not None else printed
        base, token = match.groups()
        request = urllib.request.Request(base + "/api/status", headers={"Authorization": f"Bearer {token}"})
        with urllib.request.urlopen(request, timeout=10) as response:
            assert json.load(response)["arm"]["state"] == "idle"
        stops_before = len(sent(fake, "stop"))
        process.send_signal(signum)
        assert process.wait(timeout=20) == 130
        assert len(sent(fake, "stop")) == stops_before + 1
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        transport.close()


def test_a_frame_of_another_size_than_the_calibration_gets_no_world_positions():
    import cv2
    camera = SyntheticCamera(default_camera(), seed=1)
    frame, _ = camera.render([SceneObject("red", x=80.0, y=30.0, radius=14.0)])
    vision = Vision(None, default_camera(), {"red": parse_color("red")}, lambda: (SETTINGS, None))
    [red] = vision.process(frame, 1).objects
    assert math.dist(red["world"], (80.0, 30.0)) < 1.5
    view = vision.process(cv2.resize(frame, (320, 240)), 2)
    [red] = view.objects
    assert red["world"] is None
    assert "calibrated at 640x480" in view.problem


def test_a_firmware_that_reports_no_arm_geometry_still_gets_its_camera_view():
    camera = SyntheticCamera(default_camera(), seed=1)
    frame, _ = camera.render([SceneObject("red", x=80.0, y=30.0, radius=14.0)])
    plates_only = {"arm_x": 0.0, "arm_y": 0.0, "plate_x": 60.0, "plate_y": -150.0}  # no L1 .. L3
    vision = Vision(None, default_camera(), {"red": parse_color("red")},
                    lambda: (plates_only, {"angles": [0, 0, 60, 60]}))
    view = vision.process(frame, 1)
    [red] = view.objects
    assert math.dist(red["world"], (80.0, 30.0)) < 1.5 and view.jpeg[:2] == b"\xff\xd8"


def test_sort_all_gives_up_on_an_object_that_stays_where_it_was_picked(served):
    fake, panel, client = served  # the scripted firmware's picks end "done" and move nothing
    assert client.post("/api/sort", headers=authorized(panel)).json()["ok"] is True
    for _ in range(200):
        if not client.get("/api/status", headers=authorized(panel)).json()["sort"]["running"]:
            break
        threading.Event().wait(0.05)
    sort = client.get("/api/status", headers=authorized(panel)).json()["sort"]
    assert not sort["running"]
    assert len(sent(fake, "pick")) == 2 and sort["picked"] == 2
    assert sort["message"] == "sorted: 2 picked; 1 left, refused or missed"
