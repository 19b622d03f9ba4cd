"""A scripted stand-in for the arm's firmware, speaking the serial protocol over a pty or TCP.

It is deliberately small: it answers every line with one reply, echoes "id",
emits "arrived" after a move, jog, joint or home, the pick steps after a pick
and "stopped" when a stop halts either; a jog moves the tip by exactly the asked
amounts, and a jog or a ``"line":true`` move is refused with ``busy`` unless the arm
is at rest, as the firmware's straight-line motion starts only from rest; with ``step_time`` each event comes that
many seconds after the one before, so that a test can interrupt a pick. Lines
end at LF, CR or CRLF; every line it sends ends in CRLF, as the firmware's do.
Switches make it misbehave the ways a real link does: no banner, silence,
noise, disconnects.
"""

from __future__ import annotations

import collections
import json
import math
import os
import select
import socket
import termios
import threading
import time
import tty
from typing import Callable, Deque, List, Optional, Tuple

PICK_STEPS = ("open", "hover", "descend", "close", "lift", "carry", "lower",
              "release", "raise", "home", "done")
REACH_MM = 300.0
PLATES = 4
HOME_TIP = (120.0, 0.0, 80.0)
JOINTS = ("base", "shoulder", "elbow", "wrist", "roll", "grip")
DEFAULT_SETTINGS = {"arm_x": 0.0, "arm_y": 0.0, "arm_yaw": 0.0, "grasp_z": 15.0, "hover_z": 60.0,
                    "plate_x": 60.0, "plate_y": -150.0, "plate_z": 20.0,
                    "plate2_x": 150.0, "plate2_y": -150.0, "plate2_z": 20.0,
                    "plate3_x": -60.0, "plate3_y": -150.0, "plate3_z": 20.0,
                    "plate4_x": -150.0, "plate4_y": -150.0, "plate4_z": 20.0, "pitch": 90.0, "ik": 0}
IK_SOLVERS = (0, 1)        # the "ik" setting: 0 closed form, 1 the Jacobian iteration
MAX_MM = 5000.0            # |dx|, |dy|, |dz| of a jog
MAX_DPITCH = 180.0         # |dpitch| of a jog
# the keys each request takes besides "cmd" and "id"
MOVE_KEYS = {"x", "y", "z", "pitch", "speed", "line"}
JOG_KEYS = ("dx", "dy", "dz", "dpitch")
REQUEST_KEYS = {None: MOVE_KEYS, "move": MOVE_KEYS, "pick": {"x", "y", "z", "plate", "to"},
                "jog": {*JOG_KEYS, "speed"}, "joint": {"joint", "deg"}, "pulse": {"ch", "us"},
                "grip": {"open"}, "home": set(), "stop": set(), "status": set(), "get": {"key"},
                "save": set(), "defaults": set(), "help": set()}
BUSY_WHILE_PICKING = {None, "move", "pick", "jog", "joint", "pulse", "grip", "home", "set", "defaults"}
BUSY_WHILE_MOVING = {"set", "save", "defaults"}


def _line(obj: dict) -> str:
    return json.dumps(obj, separators=(",", ":"))


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


class FakeArm:
    """The protocol logic; transports feed it lines and send what it returns."""

    def __init__(self, banner: bool = True, silent: bool = False, noise: bool = False,
                 stale_reply: bool = False, hang_up_after: int = 0, step_time: float = 0.0,
                 start: str = "home"):
        self.banner = banner
        self.start = start                  # the banner's "start": "home", or "resumed" after a reset
        self.hang_up_after = hang_up_after  # drop the connection once, after this many requests
        self.silent = silent
        self.noise = noise
        self.stale_reply = stale_reply
        self.step_time = step_time
        self.received: List[dict] = []
        self.sent: List[dict] = []          # every reply and event, in order
        self.settings = dict(DEFAULT_SETTINGS)
        self.tip = list(HOME_TIP)
        self.pitch = self.settings["pitch"]
        self.state = "idle"
        self._motion_id: Optional[int] = None
        self._scheduled: Deque[Tuple[float, str, Optional[Callable[[], None]]]] = collections.deque()

    def greeting(self) -> List[str]:
        lines = []
        if self.noise:
            lines.append("\x00\xffgarbage from the bootloader")
        if self.banner:
            lines.append(_line({"event": "boot", "fw": "huepick", "version": "0.1.0",
                                "settings": "defaults", "why": "blank", "start": self.start}))
        return lines

    # -- motion -----------------------------------------------------------
    def _schedule(self, state: str, ident: dict, events: List[dict], tip=None, pitch=None) -> None:
        self._scheduled.clear()  # a new motion replaces the one under way
        self.state = state
        self._motion_id = ident.get("id")
        start = time.monotonic()
        for number, event in enumerate(events, 1):
            last = number == len(events)
            self._scheduled.append((start + number * self.step_time, _line(event),
                                    (lambda: self._finish(tip, pitch)) if last else None))

    def _finish(self, tip, pitch=None) -> None:
        if tip is not None:
            self.tip = list(tip)
        if pitch is not None:
            self.pitch = pitch
        self.state = "idle"
        self._motion_id = None

    def due(self, now: Optional[float] = None) -> List[str]:
        """The scheduled events whose time has come."""
        now = time.monotonic() if now is None else now
        out = []
        while self._scheduled and self._scheduled[0][0] <= now:
            _, text, then = self._scheduled.popleft()
            out.append(text)
            if then:
                then()
        return out

    def _angles(self, x: float, y: float) -> List[float]:
        return [round(math.degrees(math.atan2(y, x)), 1), 10.0, 20.0, 60.0]

    def _reachable(self, x: float, y: float) -> bool:
        return math.hypot(x - self.settings["arm_x"], y - self.settings["arm_y"]) <= REACH_MM

    # -- requests ---------------------------------------------------------
    def handle(self, raw: str) -> List[str]:
        if self.silent:
            return []
        if raw in ("help", "?"):
            raw = '{"cmd":"help"}'
        try:
            request = json.loads(raw)
        except ValueError:
            return [_line({"ok": False, "error": "bad_json"})]
        if not isinstance(request, dict):
            return [_line({"ok": False, "error": "bad_json"})]
        self.received.append(request)
        ident = {"id": request["id"]} if "id" in request else {}
        out = [_line({"ok": True, "id": 999999})] if self.stale_reply else []
        reply, events = self._answer(request, ident)
        out.append(_line(reply))
        out.extend(_line(event) for event in events)
        return out

    def _answer(self, request: dict, ident: dict) -> Tuple[dict, List[dict]]:
        """(reply, events to send right after it)."""
        command = request.get("cmd")

        def refuse(error, **more):
            return {"ok": False, "error": error, **more, **ident}, []

        if command not in REQUEST_KEYS and command != "set":
            return refuse("unknown_command")
        if command != "set":
            for key in request:
                if key not in REQUEST_KEYS[command] | {"cmd", "id"}:
                    return refuse("unknown_key", key=key)
        if (self.state == "picking" and command in BUSY_WHILE_PICKING) or \
                (self.state == "moving" and command in BUSY_WHILE_MOVING):
            return refuse("busy")
        if command == "stop":
            halted = self.state in ("moving", "picking")
            halted_id = self._motion_id
            self._scheduled.clear()
            self._finish(None)
            events = [{"event": "stopped", **({"id": halted_id} if halted_id is not None else {})}] \
                if halted else []
            return {"ok": True, **ident, "angles": self._angles(*self.tip[:2])}, events
        if command in (None, "move", "pick"):
            for key in ("x", "y"):
                if key not in request:
                    return refuse("missing_value", key=key)
                if not _number(request[key]):
                    return refuse("bad_value", key=key)
            x, y = request["x"], request["y"]
            if not self._reachable(x, y):
                return refuse("unreachable", why="too_far")
            if command != "pick":
                if request.get("line") is True and self.state != "idle":
                    return refuse("busy")
                tip = (x, y, request.get("z", self.settings["grasp_z"]))
                return self._move(ident, tip, request.get("pitch", self.settings["pitch"]))
            destination = self._destination(request)
            if isinstance(destination, tuple) and isinstance(destination[0], str):
                return refuse(destination[0], key=destination[1])
            if not self._reachable(*destination):
                return refuse("unreachable", why="too_far")
            self._schedule("picking", ident, [{"event": "pick", "step": step, **ident}
                                              for step in PICK_STEPS], HOME_TIP)
            return {"ok": True, **ident}, []
        if command == "jog":
            steps = {key: request[key] for key in JOG_KEYS if key in request}
            if not steps:
                return refuse("missing_value", key="dx")
            for key, value in steps.items():
                if not _number(value) or abs(value) > (MAX_DPITCH if key == "dpitch" else MAX_MM):
                    return refuse("bad_value", key=key)
            if self.state != "idle":
                return refuse("busy")
            tip = [c + steps.get(key, 0.0) for c, key in zip(self.tip, JOG_KEYS)]
            if not self._reachable(tip[0], tip[1]):
                return refuse("unreachable", why="too_far")
            return self._move(ident, tip, self.pitch + steps.get("dpitch", 0.0))
        if command == "joint":
            joint = request.get("joint")
            if joint not in JOINTS and joint not in range(len(JOINTS)):
                return refuse("bad_value", key="joint")
            if not _number(request.get("deg")) or abs(request["deg"]) > 90:
                return refuse("bad_value", key="deg")
            angles = self._angles(*self.tip[:2])
            self._schedule("moving", ident, [{"event": "arrived", **ident, "angles": angles}])
            return {"ok": True, **ident, "angles": angles}, []
        if command == "pulse":
            if request.get("ch") not in range(16):
                return refuse("bad_value", key="ch")
            if not _number(request.get("us")) or not 500 <= request["us"] <= 2500:
                return refuse("bad_value", key="us")
            self.state = "raw"
            return {"ok": True, **ident, "angles": self._angles(*self.tip[:2])}, []
        if command == "home":
            self._schedule("moving", ident, [{"event": "arrived", **ident,
                                              "angles": [0, 0, 60, 60]}], HOME_TIP)
            return {"ok": True, **ident, "angles": [0, 0, 60, 60]}, []
        if command == "grip":
            return {"ok": True, **ident}, []
        if command == "status":
            return {"ok": True, **ident, "state": self.state, "angles": self._angles(*self.tip[:2]),
                    "pulses": [1500] * 6, "grip": "open", "tip": [round(c, 1) for c in self.tip],
                    "pitch": round(self.pitch, 1)}, []
        if command == "get":
            if "key" in request:
                if request["key"] not in self.settings:
                    return refuse("unknown_key", key=request["key"])
                return {"ok": True, **ident, request["key"]: self.settings[request["key"]]}, []
            return {"ok": True, **ident, **self.settings}, []
        if command == "set":
            changes = {k: v for k, v in request.items() if k not in ("cmd", "id")}
            for key, value in changes.items():
                if key not in self.settings:
                    return refuse("unknown_key", key=key)
                if not _number(value) or (key == "ik" and value not in IK_SOLVERS):
                    return refuse("bad_value", key=key)
            self.settings.update(changes)
            return {"ok": True, **ident}, []
        if command == "defaults":
            self.settings = dict(DEFAULT_SETTINGS)
            return {"ok": True, **ident}, []
        if command == "help":
            return {"ok": True, **ident, "commands": [" ".join([word or "move", *sorted(keys)])
                                                      for word, keys in REQUEST_KEYS.items()
                                                      if word != "move"]}, []
        return {"ok": True, **ident}, []  # save

    def _move(self, ident: dict, tip, pitch: float) -> Tuple[dict, List[dict]]:
        """A point, line or jog move to ``tip``: ok now, arrived when it is there."""
        angles = self._angles(tip[0], tip[1])
        self._schedule("moving", ident, [{"event": "arrived", **ident, "angles": angles}], tip, pitch)
        return {"ok": True, **ident}, []

    def _destination(self, request: dict):
        """Where a pick puts the object: (x, y), or (error, key) when the request is wrong."""
        if "to" in request:
            to = request["to"]
            if "plate" in request or not (isinstance(to, list) and len(to) == 2
                                          and all(_number(c) for c in to)):
                return "bad_value", "to"
            return tuple(to)
        plate = request.get("plate", 1)
        if plate not in range(1, PLATES + 1) or isinstance(plate, bool):
            return "bad_value", "plate"
        prefix = "plate" if plate == 1 else f"plate{plate}"
        return self.settings[f"{prefix}_x"], self.settings[f"{prefix}_y"]

    def record(self, text: str) -> None:
        try:
            self.sent.append(json.loads(text))
        except ValueError:
            pass


def split_lines(buffer: bytes, after_cr: bool) -> Tuple[List[bytes], bytes, bool]:
    """Complete lines of ``buffer`` ended by LF, CR or CRLF (one ending), the rest, and whether
    the last ending was a CR (so that an LF arriving next belongs to it)."""
    lines = []
    while buffer:
        if after_cr and buffer[:1] == b"\n":
            buffer = buffer[1:]
        after_cr = False
        ends = [i for i in (buffer.find(b"\n"), buffer.find(b"\r")) if i >= 0]
        if not ends:
            break
        end = min(ends)
        lines.append(buffer[:end])
        after_cr = buffer[end:end + 1] == b"\r"
        buffer = buffer[end + 1:]
    return lines, buffer, after_cr


class _Transport:
    def __init__(self, arm: FakeArm):
        self.arm = arm
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None

    BOOT_DELAY = 0.1  # s; pyserial flushes its input when it opens a port, as a real Uno boots later

    def _serve(self, read, write) -> None:
        """Reads lines with ``read`` until it returns b'' or stop is set; answers with ``write``."""
        def send(texts):
            for text in texts:
                self.arm.record(text)
                write((text + "\r\n").encode("utf-8", "replace"))

        time.sleep(self.BOOT_DELAY)
        send(self.arm.greeting())
        buffer, after_cr = b"", False
        while not self._stop.is_set():
            chunk = read()
            send(self.arm.due())
            if chunk is None:
                continue
            if not chunk:
                return
            lines, buffer, after_cr = split_lines(buffer + chunk, after_cr)
            for raw in lines:
                send(self.arm.handle(raw.decode("utf-8", "replace").strip()))
                send(self.arm.due())
                if self.arm.hang_up_after and len(self.arm.received) >= self.arm.hang_up_after:
                    self.arm.hang_up_after = 0
                    return

    def start(self):
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=2)


POLL_S = 0.01  # how often the transports look for due events while the line is quiet


class PtyFirmware(_Transport):
    """Serves a FakeArm on a pseudo-terminal; ``url`` is the path pyserial opens."""

    def __init__(self, arm: FakeArm):
        super().__init__(arm)
        self.master, slave = os.openpty()
        tty.setraw(slave)  # no echo: what the fake writes must not come back to it as input
        self.url = os.ttyname(slave)
        self._slave = slave  # kept open so the pty survives until the client opens it

    def _client_opened(self) -> bool:
        # pyserial sets the line to the requested 115200 baud when it opens the port
        return termios.tcgetattr(self._slave)[4] == termios.B115200

    def _run(self) -> None:
        while not self._client_opened():
            if self._stop.wait(0.01):
                return

        def read():
            ready, _, _ = select.select([self.master], [], [], POLL_S)
            if not ready:
                return None
            try:
                return os.read(self.master, 4096)
            except OSError:
                return b""

        self._serve(read, lambda data: os.write(self.master, data))

    def disconnect(self) -> None:
        """Like pulling the cable: the client's next read fails."""
        self.stop()
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def close(self) -> None:
        self.disconnect()


class TcpFirmware(_Transport):
    """Serves a FakeArm on localhost TCP (``socket://`` URL); can drop and come back."""

    def __init__(self, arm: FakeArm, port: int = 0):
        super().__init__(arm)
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind(("127.0.0.1", port))
        self._listener.listen(1)
        self._listener.settimeout(0.05)
        self.port = self._listener.getsockname()[1]
        self.url = f"socket://127.0.0.1:{self.port}"
        self.connections = 0
        self._client: Optional[socket.socket] = None
        self._drop = threading.Event()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                client, _ = self._listener.accept()
            except (socket.timeout, OSError):
                continue
            self.connections += 1
            self._client = client
            client.settimeout(POLL_S)

            def read():
                if self._drop.is_set():
                    return b""
                try:
                    return client.recv(4096)
                except socket.timeout:
                    return None
                except OSError:
                    return b""

            def write(data):
                try:
                    client.sendall(data)
                except OSError:
                    pass

            self._serve(read, write)
            client.close()
            self._drop.clear()

    def drop(self) -> None:
        """Close the current connection (the firmware went away); new ones are accepted again."""
        self._drop.set()
        deadline = time.monotonic() + 2
        while self._drop.is_set() and time.monotonic() < deadline:
            time.sleep(0.01)

    def close(self) -> None:
        self.stop()
        self._listener.close()
