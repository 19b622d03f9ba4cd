"""The scripted firmware answers the straight-line protocol as docs/protocol.md has it: jog,
``"line": true`` moves and the ``ik`` setting, so that the host's tests speak the real protocol."""
import pytest

from huepick.link import ArmLink


@pytest.fixture
def arm(firmware):
    with ArmLink.open(firmware.url, boot_timeout=2) as link:
        yield firmware.arm, link


def test_a_jog_moves_the_tip_by_exactly_the_asked_amounts_and_holds_the_pitch(arm):
    fake, link = arm
    start = link.request({"cmd": "status"})
    reply = link.request({"cmd": "jog", "dx": 5, "dz": -5})
    assert reply == {"ok": True, "id": reply["id"]}
    link.wait_event("arrived", timeout=1, request_id=reply["id"])
    moved = link.request({"cmd": "status"})
    assert [b - a for a, b in zip(start["tip"], moved["tip"])] == [5, 0, -5]
    assert moved["pitch"] == start["pitch"]
    turned = link.request({"cmd": "jog", "dpitch": -10})
    link.wait_event("arrived", timeout=1, request_id=turned["id"])
    assert link.request({"cmd": "status"})["pitch"] == start["pitch"] - 10


@pytest.mark.parametrize("jog, refusal", [
    ({}, {"error": "missing_value", "key": "dx"}),
    ({"speed": 30}, {"error": "missing_value", "key": "dx"}),
    ({"dy": 5001}, {"error": "bad_value", "key": "dy"}),
    ({"dpitch": -181}, {"error": "bad_value", "key": "dpitch"}),
    ({"dx": "5"}, {"error": "bad_value", "key": "dx"}),
    ({"dx": 400}, {"error": "unreachable", "why": "too_far"}),
])
def test_a_bad_jog_is_refused_and_moves_nothing(arm, jog, refusal):
    fake, link = arm
    tip = list(fake.tip)
    reply = link.request({"cmd": "jog", **jog}, check=False)
    assert reply == {"ok": False, **refusal, "id": reply["id"]}
    assert fake.tip == tip and fake.state == "idle"


@pytest.mark.parametrize("firmware", [{"step_time": 0.3}], indirect=True)
def test_a_jog_or_a_line_move_while_the_arm_moves_is_refused_busy(arm):
    fake, link = arm
    first = link.request({"x": 100, "y": 40, "z": 30, "line": True})
    assert link.request({"cmd": "status"})["state"] == "moving"
    for request in ({"cmd": "jog", "dx": 5}, {"cmd": "move", "x": 90, "y": 0, "line": True}):
        assert link.request(request, check=False)["error"] == "busy"
    arrived = link.wait_event("arrived", timeout=2, request_id=first["id"])
    assert len(arrived["angles"]) == 4
    assert link.request({"cmd": "status"})["tip"] == [100, 40, 30]
    assert link.request({"cmd": "jog", "dy": -40})["ok"] is True


@pytest.mark.parametrize("firmware", [{"step_time": 0.3}], indirect=True)
def test_stop_ends_a_jog_with_stopped_for_its_id(arm):
    _, link = arm
    jog = link.request({"cmd": "jog", "dz": 20})
    assert link.request({"cmd": "stop"})["ok"] is True
    assert link.wait_event("stopped", timeout=1, request_id=jog["id"])["id"] == jog["id"]


def test_the_ik_setting_takes_the_two_solvers_only(arm):
    _, link = arm
    assert link.request({"cmd": "get", "key": "ik"})["ik"] == 0
    assert link.request({"cmd": "set", "ik": 1})["ok"] is True
    assert link.request({"cmd": "get", "key": "ik"})["ik"] == 1
    assert link.request({"cmd": "set", "ik": 2}, check=False)["error"] == "bad_value"
    assert link.request({"cmd": "get", "key": "ik"})["ik"] == 1
