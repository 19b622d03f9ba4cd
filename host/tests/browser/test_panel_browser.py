"""The panel in chromium against `huepick serve --demo`: what a user sees and does."""
import math
import time

from huepick import arm
from huepick.panel.vision import PLATE_RADIUS_MM

FRAME_US = 20000          # the firmware's motion frame
PICK_TIMEOUT_S = 90.0     # a whole pick in real time, on a busy machine


def wait_for(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"{what} within {timeout} s")


def status(page, demo):
    response = page.request.get(demo.base + "/api/status")
    assert response.status == 200
    return response.json()


def loose_object(page, demo, color):
    objects = [o for o in status(page, demo)["objects"]
               if o["color"] == color and o["world"] and o["on_plate"] is None]
    assert objects, f"no {color} object left on the table"
    return objects[0]


def click_pixel(page, u, v):
    """Clicks the camera view where the image's pixel (u, v) is shown."""
    box = page.locator("#camera").bounding_box()
    width, height = page.evaluate("[document.querySelector('#camera').naturalWidth, "
                                  "document.querySelector('#camera').naturalHeight]")
    page.mouse.click(box["x"] + (u + 0.5) * box["width"] / width, box["y"] + (v + 0.5) * box["height"] / height)


def wait_idle(page, demo):
    wait_for(lambda: status(page, demo)["arm"]["state"] == "idle", PICK_TIMEOUT_S, "the arm did not stand still")


def tip_from_pulses(settings, arm_status):
    """Where the servo pulses put the tip: the servos' calibration and forward kinematics."""
    angles = {servo: arm.pulse_to_angle(pulse, settings, servo)
              for servo, pulse in zip(arm.SERVOS, arm_status["pulses"])}
    return arm.tip_position(settings, angles)


def test_a_jog_moves_the_tip_by_the_asked_millimetres(page, demo):
    wait_idle(page, demo)
    page.click("#home")
    wait_idle(page, demo)
    settings = page.request.get(demo.base + "/api/settings").json()
    page.select_option("#jog-step", "10")

    def standing_tip():
        arm_status = status(page, demo)["arm"]  # state and pulses of one and the same reply
        return arm_status["state"] == "idle" and tip_from_pulses(settings, arm_status)

    for button, step in (('[data-jog="dz"][data-sign="1"]', (0, 0, 10)),
                         ('[data-jog="dx"][data-sign="-1"]', (-10, 0, 0)),
                         ('[data-jog="dy"][data-sign="1"]', (0, 10, 0))):
        before = standing_tip()
        page.click(button)
        after = wait_for(lambda: (tip := standing_tip()) and math.dist(tip, before) > 5 and tip, 20,
                         f"{button} did not move the tip")
        moved = [a - b for a, b in zip(after, before)]
        assert math.dist(moved, step) < 0.5, (button, moved)


def test_the_page_loads_and_the_camera_view_updates(page, demo):
    first = page.locator("#camera").screenshot()
    frame = status(page, demo)["camera"]["frame"]
    wait_for(lambda: status(page, demo)["camera"]["frame"] > frame + 5, 10, "the camera gave no new frames")
    assert page.locator("#camera").screenshot() != first
    page.wait_for_selector("#objects tbody tr", timeout=10000)
    assert page.locator("#objects tbody tr").count() == len(status(page, demo)["objects"])
    assert "panel connected" in page.locator("#link-state").inner_text()


def test_clicking_an_object_picks_it_and_the_camera_then_sees_it_on_the_plate(page, demo):
    wait_idle(page, demo)
    target = loose_object(page, demo, "red")
    plate = status(page, demo)["sort"]["plates"]["red"]
    plate_xy = status(page, demo)["plates"][str(plate)]
    on_plate_before = sum(1 for o in status(page, demo)["objects"] if o["on_plate"] == plate)
    click_pixel(page, *target["pixel"])
    wait_for(lambda: status(page, demo)["arm"]["state"] == "picking", 10, "the click started no pick")
    wait_idle(page, demo)

    def placed():
        objects = status(page, demo)["objects"]
        still_there = any(o["world"] and math.dist(o["world"], target["world"]) < 5 for o in objects)
        on_plate = [o for o in objects if o["color"] == "red" and o["on_plate"] == plate]
        return not still_there and len(on_plate) == on_plate_before + 1 and on_plate
    on_plate = wait_for(placed, 10, "the camera did not see the object on its plate")
    assert any(math.dist(o["world"], plate_xy) < PLATE_RADIUS_MM for o in on_plate)
    page.wait_for_selector(f"#objects tbody tr:has-text('on plate {plate}')", timeout=5000)


def test_stop_halts_a_pick_within_one_frame_of_the_stop_line(page, demo):
    wait_idle(page, demo)
    target = loose_object(page, demo, "blue")
    click_pixel(page, *target["pixel"])
    wait_for(lambda: status(page, demo)["pick_step"] in ("hover", "descend"), 30, "the pick did not start moving")
    time.sleep(0.3)
    page.click("#stop")
    stopped = wait_for(lambda: [m for _, d, m in demo.uart() if d == "tx" and m.get("event") == "stopped"],
                       5, "the firmware reported no stopped event")
    assert stopped
    time.sleep(1.0)  # let the simulated arm run on for a while, were it not stopped
    [stop_us] = [t for t, d, m in demo.uart() if d == "rx" and m.get("cmd") == "stop"][-1:]
    pulses = demo.pulses()
    assert any(stop_us - 200000 < t <= stop_us for t, _, _ in pulses), "the arm was not moving before the stop"
    late = [row for row in pulses if row[0] > stop_us + FRAME_US]
    assert late == [], f"pulses changed more than one frame after the stop line: {late[:3]}"
    assert status(page, demo)["arm"]["state"] == "idle"


def test_space_and_escape_send_stop(page, demo):
    def stops():
        return sum(1 for _, d, m in demo.uart() if d == "rx" and m.get("cmd") == "stop")
    before = stops()
    page.keyboard.press("Escape")
    wait_for(lambda: stops() == before + 1, 5, "Escape sent no stop")
    page.locator("h1").click()
    page.keyboard.press("Space")
    wait_for(lambda: stops() == before + 2, 5, "Space sent no stop")


def test_a_request_without_the_token_gets_401(browser, demo):
    context = browser.new_context()
    try:
        page = context.new_page()
        for path in ("/", "/api/status", "/api/stream"):
            response = page.goto(demo.base + path)
            assert response.status == 401, path
        assert context.request.post(demo.base + "/api/stop").status == 401
        assert context.request.post(demo.base + "/api/pick", data={"x": 80, "y": 30}).status == 401
    finally:
        context.close()


def test_sort_all_puts_every_object_on_its_plate(page, demo):
    wait_idle(page, demo)
    assert any(o["on_plate"] is None for o in status(page, demo)["objects"])
    page.click("#sort")

    def sorted_all():
        state = status(page, demo)
        return (not state["sort"]["running"] and state["arm"]["state"] == "idle"
                and all(o["on_plate"] == state["sort"]["plates"][o["color"]] for o in state["objects"]))
    wait_for(sorted_all, 4 * PICK_TIMEOUT_S, "sort all did not put every object on its plate")
    assert "none left" in status(page, demo)["sort"]["message"]
    page.wait_for_selector("#sort-state:has-text('none left')", timeout=5000)


def test_settings_are_edited_set_and_saved_only_after_the_confirmation(page, demo):
    wait_idle(page, demo)

    def saves():
        return sum(1 for _, d, m in demo.uart() if d == "rx" and m.get("cmd") == "save")
    original = page.request.get(demo.base + "/api/settings").json()["speed"]
    field = page.locator('#settings-table input[data-key="speed"]')
    field.fill(str(original - 10))
    page.click("#settings-set")
    wait_for(lambda: page.request.get(demo.base + "/api/settings").json()["speed"] == original - 10, 5,
             "the edited setting was not set")
    before = saves()
    page.once("dialog", lambda dialog: dialog.dismiss())
    page.click("#settings-save")
    time.sleep(0.5)
    assert saves() == before
    page.once("dialog", lambda dialog: dialog.accept())
    page.click("#settings-save")
    wait_for(lambda: saves() == before + 1, 5, "the confirmed save was not sent")
    page.wait_for_selector("#settings-state:has-text('saved to EEPROM')", timeout=5000)
    page.request.post(demo.base + "/api/set", data={"speed": original})


def wizard_step(page, step, times=1):
    for _ in range(times):
        page.click(f'#wizard [data-step="{step}"]')
        page.wait_for_function(f"document.querySelector('#wizard-state').textContent.startsWith('{step}: ')"
                               " && !document.querySelector('#wizard-state').textContent.endsWith('…')",
                               timeout=30000)
        state = page.locator("#wizard-state").inner_text()
        assert state == f"{step}: done", state


def test_the_wizard_calibrates_the_camera_and_locates_the_table_from_the_live_view(page, demo):
    wait_idle(page, demo)
    before = sorted(o["world"] for o in status(page, demo)["objects"])
    wizard_step(page, "start_capture")
    wizard_step(page, "capture", times=8)
    assert page.locator("#wizard-views").inner_text().startswith("8 view(s)")
    wizard_step(page, "calibrate")
    rms = float(page.locator("#wizard-rms").inner_text().split()[3])
    assert rms < 0.5
    wizard_step(page, "locate")
    assert "table located" in page.locator("#wizard-table").inner_text()
    state = page.request.get(demo.base + "/api/wizard").json()
    assert state["table_rms"] < 1.0 and (demo.logs / "camera.yaml").exists()
    wizard_step(page, "reset")
    # the new calibration locates the tokens where the true camera model did
    after = wait_for(lambda: sorted(o["world"] for o in status(page, demo)["objects"]), 10,
                     "no objects after the wizard")
    assert len(after) == len(before)
    assert all(math.dist(a, b) < 2.0 for a, b in zip(after, before))


def test_the_wizard_registers_the_arm_from_the_tip_jogged_onto_three_marks(page, demo):
    wait_idle(page, demo)
    settings = page.request.get(demo.base + "/api/settings").json()
    wizard_step(page, "start_register")
    marks = page.request.get(demo.base + "/api/wizard").json()["marks"]
    def jog_to(goal, pitch):
        arm_state = status(page, demo)["arm"]
        tip = tip_from_pulses(settings, arm_state)
        step = {"dx": round(goal[0] - tip[0], 1), "dy": round(goal[1] - tip[1], 1),
                "dz": round(goal[2] - tip[2], 1), "dpitch": round(pitch - arm_state["pitch"], 1)}
        reply = page.request.post(demo.base + "/api/jog", data=step)
        assert reply.status == 200, (goal, pitch, step, reply.json())
        wait_for(lambda: (s := status(page, demo)["arm"])["state"] == "idle"
                 and math.dist(tip_from_pulses(settings, s), goal) < 1.5, 30, f"the jog to {goal} did not end")

    # As a person does it: the joints into a low pose with the gripper pointing down, then the
    # tip jogged in straight lines over each mark and down onto it. The arm's long gripper
    # reaches near its base only pointing down and far out only tilted up, so between two
    # marks the tip goes by a point farther out, tilted.
    base = (settings["arm_x"], settings["arm_y"])
    for index, joint, deg in ((1, "shoulder", 20), (2, "elbow", 70), (3, "wrist", 80)):
        assert page.request.post(demo.base + "/api/joint", data={"joint": joint, "deg": deg}).status == 200
        wait_for(lambda: (s := status(page, demo)["arm"])["state"] == "idle" and s["angles"][index] == deg, 30,
                 f"the {joint} did not arrive")
    previous = None
    for mark in (0, 1, 2):
        x, y = marks[mark]
        near = math.dist((x, y), base) < 200
        if previous is not None:
            jog_to((previous[0], previous[1], 40.0), previous[2])
            middle = ((previous[0] + x) / 2 - base[0], (previous[1] + y) / 2 - base[1])
            out = 220.0 / math.hypot(*middle)
            jog_to((base[0] + middle[0] * out, base[1] + middle[1] * out, 60.0), 50.0)
        jog_to((x, y, 40.0), 80.0 if near else 15.0)
        jog_to((x, y, 20.0), 85.0 if near else 15.0)
        previous = (x, y, 80.0 if near else 15.0)
        assert math.dist(tip_from_pulses(settings, status(page, demo)["arm"])[:2], (x, y)) < 1.0, f"not on mark {mark}"
        page.click(f"#wizard-marks button:nth-child({mark + 1})")
        page.wait_for_selector(f"#wizard-marks button:nth-child({mark + 1}):has-text('✓')", timeout=5000)
    wizard_step(page, "fit")
    pose = page.request.get(demo.base + "/api/wizard").json()["pose"]
    assert math.dist((pose["arm_x"], pose["arm_y"]), (settings["arm_x"], settings["arm_y"])) < 1.5, pose
    assert abs(pose["arm_yaw"] - settings["arm_yaw"]) < 0.5, pose
    assert pose["rms_mm"] < 1.0
    assert "residual" in page.locator("#wizard-fit").inner_text()

    def lines(command):
        return [m for _, d, m in demo.uart() if d == "rx" and m.get("cmd") == command]
    saves = len(lines("save"))
    page.once("dialog", lambda dialog: dialog.accept())
    page.click("#wizard-apply")
    page.wait_for_selector("#wizard-state:has-text('set and saved')", timeout=10000)
    assert {k: lines("set")[-1][k] for k in ("arm_x", "arm_y", "arm_yaw")} == {
        k: pose[k] for k in ("arm_x", "arm_y", "arm_yaw")}
    assert len(lines("save")) == saves + 1
