"""The one owner of the arm's serial port while the panel runs.

    controller = ArmController(ArmLink.open(port))
    controller.start()
    reply = controller.request({"cmd": "jog", "dx": 10})   # queued behind other requests
    controller.stop()                                        # never queued: goes out at once

Requests from every tab and from the controller's own status poller go through one
queue with one line in flight at a time, which keeps to the protocol's streaming rule
by waiting for each reply. ``stop`` skips the queue: at most one queued request and the
stop are then unanswered together, well within the firmware's 120-byte allowance.
A reader thread takes every line off the port: a reply completes the request waiting
for it; events and status replies update the shared state, which every listener (the
panel's WebSockets) is told about. When the port goes away (the USB cable pulled, the
simulated Uno killed), the reader says so and opens it again every RECONNECT_S until it
is back; the firmware's boot event then says how it started ("home" or "resumed").
"""

from __future__ import annotations

import collections
import concurrent.futures
import threading
import time
from typing import Callable, Deque, Dict, List, Optional

from .. import arm
from ..arm import plate_keys, plates_of  # noqa: F401  (the panel's modules take them from here)
from ..link import MAX_ID, REPLY_TIMEOUT, ArmLink, LinkClosed, LinkError, LinkTimeout

POLL_BUSY_S = 0.1        # status poll while the arm moves: the scene and the page follow it
POLL_IDLE_S = 0.5        # status poll while it stands still: faults and resets still show
READ_SLICE_S = 0.05      # how long one read waits; bounds how fast the reader notices close()
EVENT_LOG = 200          # events kept for tabs that open later
PICK_TIMEOUT_S = 120.0   # a whole pick-and-place at the slowest speed setting
RECONNECT_S = 1.0        # how often a dropped port is tried again

Listener = Callable[[str, dict], None]


class PendingRequest(concurrent.futures.Future):
    """A request line that is out, waiting for its reply (the future's result)."""

    def __init__(self, message: dict):
        super().__init__()
        self.message = message


def joint_angles(status: dict) -> Dict[str, float]:
    return dict(zip(arm.ARM_JOINTS, status["angles"]))


def tip_of(status: dict, settings: dict) -> List[float]:
    """The tip's world [x, y, z] mm: the firmware's own when it reports one, else from its angles."""
    if "tip" in status:
        return [float(c) for c in status["tip"]]
    return [round(c, 1) for c in arm.tip_position(settings, joint_angles(status))]


class ArmController:
    """Serializes every request to one ArmLink and keeps the arm's latest state."""

    def __init__(self, link: ArmLink, poll_busy: float = POLL_BUSY_S, poll_idle: float = POLL_IDLE_S,
                 reconnect_every: float = RECONNECT_S):
        self.link = link
        self.poll_busy = poll_busy
        self.poll_idle = poll_idle
        self.reconnect_every = reconnect_every
        self.reconnections = 0                  # times the port came back after it went away
        self.status: Optional[dict] = None      # the latest status reply
        self.settings: dict = {}
        self.pick_step: Optional[str] = None
        self.faults: List[dict] = []
        self.events: Deque[dict] = collections.deque(maxlen=EVENT_LOG)
        self.error: Optional[str] = None        # why the link is down, when it is
        self._listeners: List[Listener] = []
        self._write_lock = threading.Lock()     # one line written at a time
        self._queue_lock = threading.Lock()     # one queued request in flight
        self._pending: Dict[int, PendingRequest] = {}
        self._pending_lock = threading.Lock()
        self._next_id = 1
        self._event_count = 0                   # events received so far; numbers each one
        self._closing = threading.Event()
        self._wake_poller = threading.Event()   # a poll now: closing, or the link is back
        self._resync = False                    # the settings are to be read again (a new firmware run)
        self._event_seen = threading.Condition()
        self._threads: List[threading.Thread] = []

    # -- life -------------------------------------------------------------
    def start(self) -> None:
        if self.link.boot:
            self._on_message(self.link.boot)  # read while the link opened: the log starts with it
        reader = threading.Thread(target=self._read_loop, name="arm-reader", daemon=True)
        reader.start()
        self._threads.append(reader)
        self.refresh_settings()
        self.request({"cmd": "status"})
        poller = threading.Thread(target=self._poll_loop, name="arm-poller", daemon=True)
        poller.start()
        self._threads.append(poller)

    def close(self) -> None:
        self._closing.set()
        self._wake_poller.set()
        for thread in self._threads:
            thread.join(timeout=2)
        self.link.close()

    def add_listener(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def remove_listener(self, listener: Listener) -> None:
        if listener in self._listeners:
            self._listeners.remove(listener)

    def _tell(self, kind: str, message: dict) -> None:
        for listener in list(self._listeners):
            listener(kind, message)

    # -- requests ---------------------------------------------------------
    def _send(self, message: dict) -> PendingRequest:
        if self.error:
            raise LinkClosed(self.error)  # also while the port reopens: its boot is the reader's
        with self._pending_lock:
            ident = self._next_id
            self._next_id = self._next_id % MAX_ID + 1
            future = PendingRequest({**message, "id": ident})
            self._pending[ident] = future
        message = future.message
        try:
            with self._write_lock:
                self.link.send_line(message)
        except (LinkError, ValueError):
            with self._pending_lock:
                self._pending.pop(ident, None)
            raise
        return future

    def _wait(self, future: PendingRequest, timeout: float) -> dict:
        try:
            return future.result(timeout)
        except concurrent.futures.TimeoutError:
            with self._pending_lock:
                self._pending.pop(future.message["id"], None)
            raise LinkTimeout(f"no reply to {future.message} within {timeout:.1f} s") from None

    def request(self, message: dict, timeout: float = REPLY_TIMEOUT) -> dict:
        """Send one request after the ones before it and return its reply (ok or not).

        Raises ValueError for a line the firmware could not take (too long, NaN) and
        LinkError when the port is gone or the reply does not come.
        """
        with self._queue_lock:
            reply = self._wait(self._send(message), timeout)
        if reply.get("ok") is True and message.get("cmd") in ("set", "defaults"):
            self.refresh_settings()
        return reply

    def send_stop(self) -> PendingRequest:
        """Writes ``stop`` at once, ahead of anything queued; the future is its reply."""
        return self._send({"cmd": "stop"})

    def wait_reply(self, future: PendingRequest, timeout: float = REPLY_TIMEOUT) -> dict:
        return self._wait(future, timeout)

    def stop(self, timeout: float = REPLY_TIMEOUT) -> dict:
        return self._wait(self.send_stop(), timeout)

    def refresh_settings(self) -> dict:
        reply = self.request({"cmd": "get"})
        if reply.get("ok") is True:
            self.settings = {k: v for k, v in reply.items() if k not in ("ok", "id")}
            self._tell("settings", self.settings)
        return self.settings

    def pick(self, message: dict, timeout: float = PICK_TIMEOUT_S):
        """Send a pick and wait until it ends: (its reply, the event that ended it or None).

        A pick ends with its ``done`` step, a ``stopped`` for it, or any ``fault``
        (which names no request). A refused pick ends at once with its reply.
        """
        since = self._event_count
        reply = self.request(message)
        if reply.get("ok") is not True:
            return reply, None

        def ending(event: dict) -> bool:
            return event["seq"] > since and (
                event.get("event") == "fault"
                or (event.get("id") == reply.get("id")
                    and (event.get("event") == "stopped" or event.get("step") == "done")))

        deadline = time.monotonic() + timeout
        with self._event_seen:
            while True:
                for event in self.events:
                    if ending(event):
                        return reply, event
                left = deadline - time.monotonic()
                if left <= 0 or self.error:
                    raise LinkTimeout(f"the pick did not finish within {timeout:.0f} s"
                                      + (f" ({self.error})" if self.error else ""))
                self._event_seen.wait(min(left, 0.5))

    # -- state ------------------------------------------------------------
    def snapshot(self) -> dict:
        """Everything a newly opened tab needs to show the arm."""
        return {"status": self.status_shown(), "pick_step": self.pick_step, "faults": self.faults[-10:],
                "events": list(self.events)[-50:], "error": self.error, "settings": self.settings,
                "plates": plates_of(self.settings), "reconnections": self.reconnections}

    def status_shown(self) -> dict:
        """The latest status with the tip and pitch, from the angles where the firmware sends none."""
        shown = dict(self.status or {})
        if shown.get("angles") and self.settings:
            shown.setdefault("tip", tip_of(shown, self.settings))
            shown.setdefault("pitch", round(arm.tip_pitch(joint_angles(shown)), 1))
        return shown

    def _on_message(self, message: dict) -> None:
        if "ok" in message:
            with self._pending_lock:
                future = self._pending.pop(message.get("id"), None)
            if future is not None and future.message.get("cmd") == "status" and message["ok"] is True:
                self.status = {k: v for k, v in message.items() if k != "id"}
                self._tell("status", self.status_shown())
            if future is not None:
                future.set_result(message)
            return
        if "event" not in message:
            return
        name = message.get("event")
        if name == "pick":
            self.pick_step = message.get("step")
        elif name == "stopped":
            self.pick_step = None
        elif name == "fault":
            self.faults.append(message)
        elif name == "boot":
            self.pick_step = None
        with self._event_seen:
            self._event_count += 1
            stamped = {**message, "t": round(time.time(), 3), "seq": self._event_count}
            self.events.append(stamped)
            self._event_seen.notify_all()
        self._tell("event", stamped)

    def _read_loop(self) -> None:
        while not self._closing.is_set():
            try:
                message = self.link.read_message(READ_SLICE_S)
            except LinkClosed as error:
                self._fail(f"{error}; trying the port again every {self.reconnect_every:g} s")
                self._reconnect()
                continue
            if message is not None:
                self._on_message(message)

    def _reconnect(self) -> None:
        """Opens the port again until it answers (or the controller closes)."""
        try:
            boot = self.link.reconnect(timeout=None, interval=self.reconnect_every, cancel=self._closing)
        except LinkClosed:
            return  # closing
        self.reconnections += 1
        self.pick_step = None
        self.error = None
        if boot.get("event") == "boot":
            self._on_message(boot)   # the log shows how the firmware started: home or resumed
        self._tell("link", {"up": True, "boot": boot if boot.get("event") == "boot" else None,
                            "reconnections": self.reconnections})
        # the reader must not wait for replies itself: the poller reads the settings and status
        self._resync = True
        self._wake_poller.set()

    def _fail(self, why: str) -> None:
        self.error = why
        with self._pending_lock:
            pending, self._pending = list(self._pending.values()), {}
        for future in pending:
            future.set_exception(LinkClosed(why))
        with self._event_seen:
            self._event_seen.notify_all()
        self._tell("error", {"error": why})

    def _poll_loop(self) -> None:
        while not self._closing.is_set():
            busy = (self.status or {}).get("state", "idle") != "idle"
            self._wake_poller.wait(self.poll_busy if busy else self.poll_idle)
            self._wake_poller.clear()
            if self._closing.is_set():
                return
            if self.error:
                continue  # the reader reopens the port and wakes this poller when it is back
            try:
                if self._resync:
                    self.refresh_settings()
                    self._resync = False
                self.request({"cmd": "status"})
            except LinkError:
                continue  # a dead link is reported by the reader; a lost reply by the next poll
