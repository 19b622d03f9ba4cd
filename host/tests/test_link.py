import os
import threading
import time

import pytest

from huepick import link
from huepick.link import ArmError, ArmLink, LinkClosed, LinkError, LinkTimeout, stop_on_interrupt


def test_waits_for_the_banner_then_gets_one_reply_per_request(firmware):
    with ArmLink.open(firmware.url, boot_timeout=2) as arm:
        assert arm.boot["fw"] == "huepick"
        reply = arm.request({"x": 120, "y": 80})
        assert reply == {"ok": True, "id": 1}
        arrived = arm.wait_event("arrived", timeout=1, request_id=reply["id"])
        assert len(arrived["angles"]) == 4
        assert firmware.arm.received[0] == {"x": 120, "y": 80, "id": 1}


def test_pick_events_arrive_in_order(firmware):
    with ArmLink.open(firmware.url, boot_timeout=2) as arm:
        reply = arm.request({"cmd": "pick", "x": 100, "y": 20})
        done = arm.wait_event("pick", timeout=2, request_id=reply["id"], step="done")
        assert done["step"] == "done"
        steps = [e["step"] for e in arm.drain_events() if e.get("event") == "pick"]
        assert steps[:3] == ["open", "hover", "descend"] and steps[-1] == "home"


def test_a_refusal_raises_with_the_firmwares_reason(firmware):
    with ArmLink.open(firmware.url, boot_timeout=2) as arm:
        with pytest.raises(ArmError, match="unreachable \\(too_far\\)") as error:
            arm.request({"x": 900, "y": 0})
        assert error.value.error == "unreachable"
        assert arm.request({"x": 900, "y": 0}, check=False)["ok"] is False


@pytest.mark.parametrize("firmware", [{"banner": False}], indirect=True)
def test_without_a_banner_a_status_request_proves_the_firmware_is_there(firmware):
    with ArmLink.open(firmware.url, boot_timeout=0.3) as arm:
        assert arm.boot is None
        assert firmware.arm.received[0]["cmd"] == "status"


@pytest.mark.parametrize("firmware", [{"silent": True, "banner": False}], indirect=True)
def test_a_silent_port_times_out_with_a_hint(firmware):
    started = time.monotonic()
    with pytest.raises(LinkTimeout, match="no boot banner and no answer.*baud rate 115200"):
        ArmLink.open(firmware.url, boot_timeout=0.3, reply_timeout=0.3)
    assert time.monotonic() - started < 2.0


@pytest.mark.parametrize("firmware", [{"silent": True}], indirect=True)
def test_a_reply_that_never_comes_times_out(firmware):
    with ArmLink.open(firmware.url, boot_timeout=2, reply_timeout=0.3) as arm:
        with pytest.raises(LinkTimeout, match="no reply to .*within 0.3 s"):
            arm.request({"cmd": "status"})
        with pytest.raises(LinkTimeout, match="no arrived event"):
            arm.wait_event("arrived", timeout=0.2)


@pytest.mark.parametrize("firmware", [{"noise": True, "stale_reply": True}], indirect=True)
def test_noise_and_late_replies_to_other_requests_are_skipped(firmware):
    with ArmLink.open(firmware.url, boot_timeout=2) as arm:
        reply = arm.request({"cmd": "status"})
        assert reply["state"] == "idle" and reply["id"] == 1
        assert any(b"garbage" in line for line in arm.noise)


def test_a_pulled_cable_is_reported_as_closed(firmware):
    arm = ArmLink.open(firmware.url, boot_timeout=2)
    firmware.disconnect()
    with pytest.raises(LinkClosed, match="disconnected"):
        arm.request({"cmd": "status"})
    assert not arm.is_open


def test_a_port_that_does_not_exist_says_what_to_check():
    with pytest.raises(LinkClosed, match="cannot open /dev/does-not-exist.*port name"):
        ArmLink.open("/dev/does-not-exist")


def test_reconnects_when_the_port_comes_back(tcp_firmware):
    arm = ArmLink.open(tcp_firmware.url, boot_timeout=2)
    assert arm.request({"cmd": "status"})["ok"]
    tcp_firmware.drop()
    with pytest.raises(LinkError):
        arm.request({"cmd": "status"})
        arm.request({"cmd": "status"})
    banner = arm.reconnect(timeout=5, boot_timeout=2)
    assert banner["event"] == "boot"
    assert arm.request({"cmd": "status"})["ok"] and tcp_firmware.connections == 2
    arm.close()


def test_reconnecting_without_a_timeout_tries_until_it_is_cancelled(tmp_path):
    arm = ArmLink(str(tmp_path / "no-such-port"))
    cancel = threading.Event()
    threading.Timer(0.5, cancel.set).start()
    with pytest.raises(LinkClosed, match="was given up .*cannot open"):
        arm.reconnect(timeout=None, interval=0.1, cancel=cancel)
    assert cancel.is_set()  # it gave up only when told to


def test_an_echoing_loop_port_is_not_mistaken_for_firmware():
    # loop:// echoes every line: the status probe comes back, but without "ok" it is no reply
    with pytest.raises(LinkTimeout, match="no boot banner"):
        ArmLink.open("loop://", boot_timeout=0.2, reply_timeout=0.3)


def test_lines_the_firmware_cannot_take_are_refused_before_sending(firmware):
    with ArmLink.open(firmware.url, boot_timeout=2) as arm:
        with pytest.raises(ValueError, match="at most 96"):
            arm.request({"cmd": "set", **{f"key{i}": 100.5 for i in range(10)}})
        with pytest.raises(ValueError, match="NaN"):
            arm.request({"x": float("nan"), "y": 0})
        assert arm.request({"cmd": "status"})["ok"]  # the link is still fine
        assert [r["cmd"] for r in firmware.arm.received] == ["status"]  # nothing else went out


def test_a_client_that_matches_replies_itself_reads_every_line_in_order(firmware):
    seen = []
    with ArmLink.open(firmware.url, boot_timeout=2, on_event=seen.append) as arm:
        assert seen == [arm.boot]
        seen.clear()
        arm.send_line({"cmd": "pick", "x": 100, "y": 20, "id": 5})
        read = []
        deadline = time.monotonic() + 5
        while not any(m.get("step") == "done" for m in read) and time.monotonic() < deadline:
            message = arm.read_message(0.05)
            if message is not None:
                read.append(message)
        assert read[0] == {"ok": True, "id": 5}
        assert [m["step"] for m in read[1:]][:2] == ["open", "hover"] and read[-1]["step"] == "done"
        assert seen == read[1:]  # every event also went to on_event
        assert arm.wait_event("pick", timeout=0, step="hover")["id"] == 5  # and was kept


def test_an_interrupted_block_sends_stop_before_it_goes_on_up(firmware):
    said = []
    with ArmLink.open(firmware.url, boot_timeout=2) as arm:
        with pytest.raises(KeyboardInterrupt):
            with stop_on_interrupt(arm, said.append):
                arm.request({"x": 120, "y": 80})
                raise KeyboardInterrupt
    assert [m.get("cmd") for m in firmware.arm.received] == [None, "stop"]
    assert said == ["interrupted: sending stop to the arm", "the arm stopped"]


def test_an_interrupt_on_a_dead_link_says_to_cut_the_power(firmware):
    said = []
    arm = ArmLink.open(firmware.url, boot_timeout=2)
    arm.close()
    with pytest.raises(KeyboardInterrupt):
        with stop_on_interrupt(arm, said.append):
            raise KeyboardInterrupt
    assert "could not send stop" in said[-1] and "switch the servo power off" in said[-1]


class RecordingPort:
    """Stands for a pyserial port that nothing answers on; records the modem lines set before
    it is opened."""

    in_waiting = 0

    def __init__(self):
        self.before_open = {}
        self.opened = False

    def __setattr__(self, name, value):
        if name in ("dtr", "rts") and not getattr(self, "opened", True):
            self.before_open[name] = value
        object.__setattr__(self, name, value)

    def open(self):
        self.opened = True

    def write(self, data):
        return len(data)

    def flush(self):
        pass

    def read(self, size):
        return b""

    def close(self):
        pass


@pytest.mark.parametrize("before_open, lines", [(True, {"dtr": False, "rts": False}), (False, {})])
def test_dtr_and_rts_are_set_low_before_opening_where_that_works(monkeypatch, before_open, lines):
    port = RecordingPort()
    monkeypatch.setattr(link.serial, "serial_for_url", lambda url, **options: port)
    monkeypatch.setattr(link, "DTR_BEFORE_OPEN", before_open)
    arm = ArmLink("/dev/ttyACM0", reply_timeout=0.1)
    with pytest.raises(LinkTimeout):
        arm.connect(boot_timeout=0)  # the recording port answers nothing
    assert port.opened and port.before_open == lines


@pytest.mark.parametrize("url, resets", [("/dev/ttyACM0", True), ("/dev/pts/4", False),
                                         ("socket://127.0.0.1:5000", False)])
def test_where_opening_resets_the_uno_is_known(url, resets):
    assert link.resets_on_open(url) is (resets and os.name == "posix")
