"""End-to-end: the firmware as a human at a serial terminal meets it (line endings, help,
errors naming their key), the bring-up commands (joint, pulse, status tip) and the reset
that is not a power-on, on the real ELF in the simulated Uno."""
import math
import signal

from arm_model import JOINTS, PCA_STEP_US
from huepick import arm as host_arm
from huepick.arm import SERVOS
from test_firmware_e2e import boot, wait_idle


def tx_lines(sim):
    return [entry["line"] for entry in sim.uart_log() if entry["dir"] == "tx"]


def test_a_line_ends_at_cr_lf_or_crlf_and_every_reply_ends_in_crlf(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    boot(sim)
    # picocom/screen send CR, others LF or CRLF; a CRLF split over two writes is still one ending.
    sim.send_raw(b'{"cmd":"status","id":1}\r')
    sim.send_raw(b'{"cmd":"status","id":2}\n')
    sim.send_raw(b'{"cmd":"status","id":3}\r\n')
    sim.send_raw(b'{"cmd":"status","id":4}\r')
    sim.send_raw(b'\n{"cmd":"status","id":5}\r\n')
    replies = sim.collect_replies(5)
    assert [m.get("id") for m in replies if "ok" in m] == [1, 2, 3, 4, 5]
    assert all(m["ok"] is True for m in replies if "ok" in m)
    assert sim.close() == 0
    lines = tx_lines(sim)
    assert lines and all(line.endswith("\r") and not line[:-1].endswith("\r") for line in lines), lines


def test_help_in_three_spellings_lists_the_commands_with_their_keys(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    boot(sim)
    answers = []
    for line in (b"help", b"?", b'{"cmd":"help"}', b"<\"cmd\":\"help\">"):
        sim.send_raw(line + b"\r")
        answers.append(sim.collect_replies(1)[-1])
    assert all(a == answers[0] for a in answers)
    commands = answers[0]["commands"]
    assert answers[0]["ok"] is True
    words = {c.split()[0]: c.split()[1:] for c in commands}
    assert words["move"] == ["x", "y", "z", "pitch", "speed", "line"]
    assert words["jog"] == ["dx", "dy", "dz", "dpitch", "speed"]
    assert words["joint"] == ["joint", "deg"] and words["pulse"] == ["ch", "us"]
    assert words["pick"] == ["x", "y", "z", "plate", "to"] and words["get"] == ["key"]
    assert {"home", "stop", "status", "grip", "set", "save", "defaults", "help"} <= set(words)


def test_an_error_caused_by_one_key_names_it(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    boot(sim)
    cases = [({"X": 120, "Y": 80}, "unknown_key", "X"), ({"x": 120, "y": "80"}, "bad_value", "y"),
             ({"x": 120}, "missing_value", "y"), ({"cmd": "set", "L1": 1000}, "bad_value", "L1"),
             ({"cmd": "set", "L9": 1}, "unknown_key", "L9"), ({"cmd": "get", "key": "nope"}, "unknown_key", "nope"),
             ({"cmd": "pulse", "ch": 2, "us": 3000}, "bad_value", "us"),
             ({"cmd": "joint", "joint": "knee", "deg": 3}, "bad_value", "joint")]
    for request, error, key in cases:
        reply, _ = sim.reply_to(request)
        assert reply == {"ok": False, "error": error, "key": key}, (request, reply)


def pulse_of(arm_settings, servo, angle):
    return arm_settings[f"{servo}_zero"] + arm_settings[f"{servo}_us_deg"] * angle


def test_joint_moves_one_joint_and_the_others_stay(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    arm = boot(sim)
    before = wait_idle(sim)["pulses"]
    reply, _ = sim.reply_to({"cmd": "joint", "joint": "elbow", "deg": 30, "id": 4})
    assert reply == {"ok": True, "id": 4}
    arrived = sim.wait_event("arrived", id=4)[-1]
    assert arrived["angles"][2] == 30.0
    after = wait_idle(sim)["pulses"]
    assert after[2] == round(pulse_of(arm.settings, "elbow", 30))
    assert [p for i, p in enumerate(after) if i != 2] == [p for i, p in enumerate(before) if i != 2]
    # By number, and refused beyond the joint's limits or its pulse range.
    assert sim.reply_to({"cmd": "joint", "joint": 3, "deg": 10})[0]["ok"] is True
    assert sim.reply_to({"cmd": "joint", "joint": "wrist", "deg": 95})[0] == {
        "ok": False, "error": "unreachable", "why": "joint_limits"}
    wait_idle(sim)
    assert sim.reply_to({"cmd": "set", "grip_max": 2200})[0] == {"ok": True}
    assert sim.reply_to({"cmd": "joint", "joint": "grip", "deg": 90})[0] == {
        "ok": False, "error": "unreachable", "why": "pulse_range"}


def test_pulse_sets_one_channel_raw_until_the_next_home(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    boot(sim)
    reply, _ = sim.reply_to({"cmd": "pulse", "ch": 2, "us": 1500, "id": 8})
    assert reply["ok"] is True
    sim.wait_event("arrived", id=8)
    status, _ = sim.reply_to({"cmd": "status"})
    assert status["state"] == "raw" and status["pulses"][2] == 1500
    assert sim.reply_to({"cmd": "pulse", "ch": 9, "us": 1500})[0] == {"ok": False, "error": "bad_value", "key": "ch"}
    assert sim.reply_to({"cmd": "pulse", "ch": 2, "us": 499})[0]["key"] == "us"
    sim.reply_to({"cmd": "home"})
    sim.wait_event("arrived")
    assert wait_idle(sim)["state"] == "idle"
    # A pick refuses every bring-up command while it runs.
    assert sim.reply_to({"cmd": "pick", "x": 120, "y": 80})[0]["ok"] is True
    for request in ({"cmd": "joint", "joint": 0, "deg": 5}, {"cmd": "pulse", "ch": 0, "us": 1500}):
        assert sim.reply_to(request)[0] == {"ok": False, "error": "busy"}
    sim.reply_to({"cmd": "stop"})


def test_status_gives_the_tip_of_the_current_angles(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    arm = boot(sim)
    sim.reply_to({"x": 150, "y": -40, "z": 30})
    sim.wait_event("arrived")
    status = wait_idle(sim)
    angles = dict(zip(JOINTS, status["angles"]))
    x, y, z = host_arm.tip_position(arm.settings, angles)
    assert all(abs(a - b) <= 0.11 for a, b in zip(status["tip"], (x, y, z))), (status["tip"], (x, y, z))
    assert math.dist(status["tip"], (150, -40, 30)) < 2.0
    assert abs(status["pitch"] - host_arm.tip_pitch(angles)) <= 0.11


def test_a_pick_goes_to_the_plate_or_point_it_names(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    boot(sim)
    for request in ({"cmd": "pick", "x": 120, "y": 60, "plate": 4, "id": 1},
                    {"cmd": "pick", "x": 120, "y": -60, "to": [150, 30], "id": 2}):
        assert sim.reply_to(request)[0]["ok"] is True
        seen = sim.wait_event("pick", step="done", timeout=120)
        carry_end = [m for m in seen if m.get("step") == "lower"]
        assert carry_end and all(m.get("id") == request["id"] for m in seen if m.get("event") == "pick")
    assert sim.reply_to({"cmd": "pick", "x": 120, "y": 60, "plate": 5})[0] == {
        "ok": False, "error": "bad_value", "key": "plate"}


def last_pulses(trace):
    pulses = {}
    for _, channel, pulse in trace:
        pulses[channel] = pulse
    return pulses


def test_a_reset_that_is_not_a_power_on_moves_nothing(start_sim, firmware_elf):
    sim = start_sim(firmware_elf)
    assert sim.next_line()["start"] == "home"  # the simulated board powers up with the Uno
    sim.reply_to({"x": 150, "y": 60, "z": 40})
    sim.wait_event("arrived")
    sim.reply_to({"cmd": "grip", "open": False})
    before = wait_idle(sim)
    trace_before = sim.trace()
    sim.process.send_signal(signal.SIGUSR1)  # a DTR toggle: the Uno resets, the PCA9685 runs on
    boot_event = sim.next_line()
    assert boot_event["event"] == "boot" and boot_event["start"] == "resumed"
    after = wait_idle(sim)
    assert all(abs(a - b) <= 0.5 for a, b in zip(after["angles"], before["angles"]))
    assert sim.close() == 0
    trace = sim.trace()
    held = last_pulses(trace_before)
    assert len(held) == len(SERVOS)
    for _, channel, pulse in trace[len(trace_before):]:
        assert abs(pulse - held[channel]) <= PCA_STEP_US + 0.01, (channel, pulse, held[channel])
