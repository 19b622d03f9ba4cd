"""A scripted stand-in for the arm's firmware, speaking the serial protocol (README.md) over a pty or TCP.

It is deliberately small: it answers every line with one reply, echoes "id",
emits "arrived" after a move and the pick steps after a pick. Switches make it
misbehave the ways a real link does: no banner, silence, noise, disconnects.
"""

from __future__ import annotations

import json
import math
import os
import select
import socket
import termios
import threading
import time
import tty
from typing import List, Optional

PICK_STEPS = ("open", "hover", "descend", "close", "lift", "carry", "lower",
              "release", "raise", "home", "done")
REACH_MM = 300.0


class FakeArm:
    """The protocol logic; transports feed it lines and send what it returns."""

    def __init__(self, banner: bool = True, silent: bool = False, noise: bool = False,
                 stale_reply: bool = False, hang_up_after: int = 0):
        self.banner = banner
        self.hang_up_after = hang_up_after  # drop the connection once, after this many requests
        self.silent = silent
        self.noise = noise
        self.stale_reply = stale_reply
        self.received: List[dict] = []

    def greeting(self) -> List[str]:
        lines = []
        if self.noise:
            lines.append("\x00\xffgarbage from the bootloader")
        if self.banner:
            lines.append('{"event":"boot","fw":"huepick","version":"0.1.0","settings":"defaults","why":"blank"}')
        return lines

    def handle(self, raw: str) -> List[str]:
        if self.silent:
            return []
        try:
            request = json.loads(raw)
        except ValueError:
            return ['{"ok":false,"error":"bad_json"}']
        if not isinstance(request, dict):
            return ['{"ok":false,"error":"bad_json"}']
        self.received.append(request)
        ident = {"id": request["id"]} if "id" in request else {}

        def line(obj):
            return json.dumps(obj, separators=(",", ":"))

        out = []
        if self.stale_reply:
            out.append(line({"ok": True, "id": 999999}))
        command = request.get("cmd")
        if command is None:
            if "x" not in request or "y" not in request:
                return out + [line({"ok": False, "error": "missing_value", **ident})]
            if math.hypot(request["x"], request["y"]) > REACH_MM:
                return out + [line({"ok": False, "error": "unreachable", "why": "too_far", **ident})]
            angles = [round(math.degrees(math.atan2(request["y"], request["x"])), 1), 10.0, 20.0, 60.0]
            out.append(line({"ok": True, **ident, "angles": angles, "pitch": 90}))
            out.append(line({"event": "arrived", **ident, "angles": angles}))
        elif command == "pick":
            out.append(line({"ok": True, **ident}))
            out.extend(line({"event": "pick", "step": step, **ident}) for step in PICK_STEPS)
        elif command == "status":
            out.append(line({"ok": True, **ident, "state": "idle", "angles": [0, 0, 0, 0],
                             "pulses": [1500] * 6, "grip": "open"}))
        elif command in ("home", "stop", "grip"):
            out.append(line({"ok": True, **ident, "angles": [0, 0, 0, 0]}))
            if command == "home":
                out.append(line({"event": "arrived", **ident, "angles": [0, 0, 0, 0]}))
        else:
            out.append(line({"ok": False, "error": "unknown_command", **ident}))
        return out


class _Transport:
    def __init__(self, arm: FakeArm):
        self.arm = arm
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None

    BOOT_DELAY = 0.1  # s; pyserial flushes its input when it opens a port, as a real Uno boots later

    def _serve(self, read, write) -> None:
        """Reads lines with ``read`` until it returns b'' or stop is set; answers with ``write``."""
        time.sleep(self.BOOT_DELAY)
        for text in self.arm.greeting():
            write((text + "\n").encode("latin-1"))
        buffer = b""
        while not self._stop.is_set():
            chunk = read()
            if chunk is None:
                continue
            if not chunk:
                return
            buffer += chunk
            while b"\n" in buffer:
                raw, buffer = buffer.split(b"\n", 1)
                for text in self.arm.handle(raw.decode("utf-8", "replace").strip()):
                    write((text + "\n").encode("utf-8"))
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
            ready, _, _ = select.select([self.master], [], [], 0.05)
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
            client.settimeout(0.05)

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
