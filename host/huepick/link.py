"""The serial link to the arm's firmware (protocol: docs/protocol.md).

    with ArmLink.open("/dev/ttyACM0") as arm:        # any pyserial URL: COM3, socket://..., loop://
        reply = arm.request({"x": 120, "y": 80})     # {"ok": true, "id": 1, "angles": [...]}
        arm.wait_event("arrived", request_id=reply["id"])

One JSON object per line (the firmware ends its lines in CRLF; LF alone is read
the same). Every request line gets exactly one reply line with
``"ok"``; lines with ``"event"`` (and never ``"ok"``) are asynchronous and are
kept in ``events`` until someone waits for them. Requests get an integer
``"id"`` so that a late reply to an earlier, timed-out request is never taken
for the answer to the current one.
"""

from __future__ import annotations

import collections
import contextlib
import json
import os
import signal
import threading
import time
from dataclasses import dataclass
from typing import Callable, Deque, Iterator, List, Optional

import serial
from serial.tools import list_ports

BAUDRATE = 115200
BOOT_TIMEOUT = 4.0        # s; an Uno resets when the port opens and needs ~2 s to boot
REPLY_TIMEOUT = 2.0       # s; every reply comes within a few ms unless the link is down
POLL_INTERVAL = 0.02      # s; read timeout of the port, bounds the latency of a timeout check
MAX_LINE = 4096           # bytes; a longer incoming "line" is garbage on the wire
MAX_REQUEST = 96          # bytes per request line the firmware accepts, newline excluded
MAX_ID = 2147483647       # request ids are 0 .. 2^31 - 1
INTERRUPTS = (signal.SIGINT, signal.SIGTERM)
# Windows takes DTR and RTS before it opens a port. The POSIX kernels raise DTR at every
# opening whatever was asked (see resets_on_open); lowering it afterwards would only make
# the next opening raise it again, and reset the Uno even where `stty -hupcl` keeps DTR up
# between openings.
DTR_BEFORE_OPEN = os.name == "nt"
AUTO_PORT = "auto"
# USB vendor:product ids of Unos and of the USB-serial chips that common clones carry
UNO_USB_IDS = {
    (0x2341, 0x0043): "Arduino Uno R3 (ATmega16U2)",
    (0x2341, 0x0243): "Arduino Uno R3 (ATmega16U2)",
    (0x2341, 0x0001): "Arduino Uno (ATmega8U2)",
    (0x2A03, 0x0043): "Arduino Uno (ATmega16U2, arduino.org)",
    (0x1A86, 0x7523): "Uno clone (CH340)",
    (0x1A86, 0x5523): "Uno clone (CH341)",
    (0x0403, 0x6001): "Uno clone (FTDI FT232R)",
    (0x0403, 0x6015): "Uno clone (FTDI FT231X)",
    (0x10C4, 0xEA60): "Uno clone (CP2102)",
}


class LinkError(RuntimeError):
    """The link failed; the message says what to check."""


class LinkTimeout(LinkError):
    """No answer within the timeout."""


class LinkClosed(LinkError):
    """The port went away (cable pulled, simulator stopped)."""


class ArmError(LinkError):
    """The firmware answered ``"ok": false``."""

    def __init__(self, reply: dict, request: dict):
        self.reply = reply
        self.request = request
        self.error = reply.get("error", "unknown")
        why = f" ({reply['why']})" if "why" in reply else ""
        super().__init__(f"the arm refused {json.dumps(request, separators=(',', ':'))}: "
                         f"{self.error}{why}")


class ArmLink:
    """A line-oriented JSON connection to the firmware over one pyserial port.

    ``on_event`` is called with every event as it is read from the port.
    """

    def __init__(self, url: str, baudrate: int = BAUDRATE, reply_timeout: float = REPLY_TIMEOUT,
                 on_event: Optional[Callable[[dict], None]] = None, port=None):
        self.url = url
        self.baudrate = baudrate
        self.reply_timeout = reply_timeout
        self.on_event = on_event
        self.events: Deque[dict] = collections.deque(maxlen=1000)
        self.noise: Deque[bytes] = collections.deque(maxlen=20)  # lines that were not JSON
        self.boot: Optional[dict] = None
        self._port = port
        self._buffer = b""
        self._next_id = 1

    # -- connection -------------------------------------------------------
    @classmethod
    def open(cls, url: str, boot_timeout: float = BOOT_TIMEOUT, **kwargs) -> "ArmLink":
        link = cls(url, **kwargs)
        try:
            link.connect(boot_timeout)
        except LinkError:
            link.close()  # do not leave the port held when the firmware did not answer
            raise
        return link

    def __enter__(self) -> "ArmLink":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def connect(self, boot_timeout: float = BOOT_TIMEOUT) -> dict:
        """Open the port and wait for the boot banner; returns it.

        A firmware that is already running (a simulator, a port that does not
        reset the board) sends no banner; then a ``status`` request proves that
        it is there, and its reply is returned instead.
        """
        if self._port is None:
            try:
                port = serial.serial_for_url(self.url, baudrate=self.baudrate, timeout=POLL_INTERVAL,
                                             write_timeout=1.0, do_not_open=True)
                if DTR_BEFORE_OPEN:
                    # DTR and RTS never rise, so the Uno is not reset
                    port.dtr = False
                    port.rts = False
                port.open()
                self._port = port
            except (serial.SerialException, OSError, ValueError) as error:
                raise LinkClosed(f"cannot open {self.url}: {error}; check the port name "
                                 "(e.g. /dev/ttyACM0, COM3, socket://host:port) and that "
                                 "no serial monitor holds it") from None
        self._buffer = b""
        self.events.clear()  # events from before a reconnection describe a firmware that is gone
        try:
            return self.wait_event("boot", timeout=boot_timeout)
        except LinkTimeout:
            pass
        try:
            return self.request({"cmd": "status"}, check=False)  # any reply proves it is there
        except LinkTimeout:
            raise LinkTimeout(f"no boot banner and no answer from {self.url} within "
                              f"{boot_timeout + self.reply_timeout:.1f} s: is the HuePick firmware "
                              f"flashed and the baud rate {self.baudrate}?") from None

    def close(self) -> None:
        if self._port is not None:
            try:
                self._port.close()
            except (serial.SerialException, OSError):
                pass
            self._port = None

    def reconnect(self, timeout: Optional[float] = 30.0, interval: float = 0.5,
                  boot_timeout: float = BOOT_TIMEOUT, cancel: Optional[threading.Event] = None) -> dict:
        """Close, then reopen every ``interval`` s until the port comes back (the cable is plugged
        in again, the simulator restarted); returns what ``connect`` does. ``timeout`` None tries
        until ``cancel`` is set."""
        self.close()
        deadline = None if timeout is None else time.monotonic() + timeout
        cancel = cancel or threading.Event()
        last_error: Optional[LinkError] = None
        while deadline is None or time.monotonic() < deadline:
            try:
                return self.connect(boot_timeout)
            except LinkError as error:
                last_error = error
                self.close()
                if cancel.wait(interval):
                    break
        waited = "was given up" if cancel.is_set() else f"did not come back within {timeout:.0f} s"
        raise LinkClosed(f"{self.url} {waited}" + (f" (last error: {last_error})" if last_error else ""))

    # -- lines ------------------------------------------------------------
    def _fail(self, error: Exception) -> None:
        self.close()
        raise LinkClosed(f"{self.url} disconnected ({error}); check the cable, then reconnect") from None

    def send_line(self, message: dict) -> None:
        if self._port is None:
            raise LinkClosed(f"{self.url} is not open")
        try:
            # allow_nan=False: NaN and Infinity are not JSON and the firmware refuses them
            text = json.dumps(message, separators=(",", ":"), allow_nan=False)
        except ValueError:
            raise ValueError(f"cannot send {message!r}: NaN or infinity is not a number the arm takes") from None
        if len(text) > MAX_REQUEST:
            raise ValueError(f"the request {text} is {len(text)} bytes; the firmware takes at most "
                             f"{MAX_REQUEST} per line: send fewer keys (e.g. split a set)")
        data = (text + "\n").encode("ascii")
        # a signal between two bytes of a line would leave half a request on the wire, in front
        # of the stop sent on that very signal: the line goes out whole first
        with _signals_held():
            try:
                self._port.write(data)
                self._port.flush()
            except (serial.SerialException, OSError) as error:
                self._fail(error)

    def _next_line(self, deadline: float) -> Optional[dict]:
        """The next JSON object from the port, or None when the deadline passes."""
        while True:
            newline = self._buffer.find(b"\n")
            if newline >= 0:
                line, self._buffer = self._buffer[:newline].strip(), self._buffer[newline + 1:]
                if not line:
                    continue
                try:
                    message = json.loads(line.decode("utf-8", "replace"))
                except ValueError:
                    message = None
                if isinstance(message, dict):
                    return message
                self.noise.append(line)
                continue
            if len(self._buffer) > MAX_LINE:
                self.noise.append(self._buffer[:80])
                self._buffer = b""
            if time.monotonic() >= deadline:
                return None
            if self._port is None:
                raise LinkClosed(f"{self.url} is not open")
            try:
                chunk = self._port.read(max(1, self._port.in_waiting))
            except (serial.SerialException, OSError) as error:
                self._fail(error)
            self._buffer += chunk

    def _next_message(self, deadline: float) -> Optional[dict]:
        """The next reply or event, or None when the deadline passes; events are kept on the way."""
        while True:
            message = self._next_line(deadline)
            if message is None or "ok" in message:
                return message
            if "event" not in message:
                self.noise.append(json.dumps(message).encode())  # neither reply nor event
                continue
            if message["event"] == "boot":
                self.boot = message
            self.events.append(message)
            if self.on_event:
                self.on_event(message)
            return message

    def read_message(self, timeout: float) -> Optional[dict]:
        """The next reply or event as it comes, or None after ``timeout`` s: the one reader of
        the port, under ``request`` and ``wait_event`` and for a client that matches replies
        itself. Every event is also kept in ``events`` until someone waits for it, and passed
        to ``on_event``; the latest ``boot`` event is kept as ``boot``."""
        return self._next_message(time.monotonic() + timeout)

    # -- requests and events ----------------------------------------------
    def request(self, message: dict, timeout: Optional[float] = None, check: bool = True) -> dict:
        """Send one request and return its reply; ``check`` raises ArmError on ``"ok": false``."""
        message = dict(message)
        if "id" not in message:
            message["id"] = self._next_id
            self._next_id = self._next_id % MAX_ID + 1
        self.send_line(message)
        wait = self.reply_timeout if timeout is None else timeout
        deadline = time.monotonic() + wait
        while True:
            reply = self._next_message(deadline)
            if reply is None:
                raise LinkTimeout(f"no reply to {json.dumps(message, separators=(',', ':'))} from "
                                  f"{self.url} within {wait:.1f} s")
            if "ok" not in reply:
                if reply["event"] == "boot":
                    raise LinkError("the arm restarted while a request was pending; send it again")
                continue
            if reply.get("id", message["id"]) != message["id"]:
                continue  # a late reply to an earlier request that timed out
            if check and reply.get("ok") is not True:
                raise ArmError(reply, message)
            return reply

    def wait_event(self, name: str, timeout: float, request_id: Optional[int] = None,
                   fail_on: tuple = ("fault",), step: Optional[str] = None) -> dict:
        """The next event ``name`` (optionally for ``request_id`` / pick ``step``).

        Events already received are searched first. Events named in ``fail_on``
        (e.g. ``stopped``, ``fault``) end the wait with a LinkError.
        """
        def matches(event: dict) -> bool:
            return (event.get("event") == name
                    and (request_id is None or event.get("id") == request_id)
                    and (step is None or event.get("step") == step))

        for event in list(self.events):
            if matches(event):
                self.events.remove(event)
                return event
        deadline = time.monotonic() + timeout
        while True:
            message = self._next_message(deadline)
            if message is None:
                what = name + (f" step {step}" if step else "")
                raise LinkTimeout(f"no {what} event from {self.url} within {timeout:.1f} s")
            if "ok" in message:
                continue  # a stray reply to a request that already timed out
            if matches(message):
                self.events.pop()  # it was kept as the newest: whoever waited for it has it
                return message
            if message["event"] in fail_on:
                raise LinkError(f"the arm reported {json.dumps(message, separators=(',', ':'))}")

    def drain_events(self) -> List[dict]:
        """All events received so far, oldest first (they are removed)."""
        events = list(self.events)
        self.events.clear()
        return events

    def halt(self) -> dict:
        """Sends ``stop`` and returns its reply (``ok`` false when the firmware refused it)."""
        return self.request({"cmd": "stop"}, check=False)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block is done (POSIX; elsewhere nothing is held)."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    held = signal.pthread_sigmask(signal.SIG_BLOCK, INTERRUPTS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


@contextlib.contextmanager
def stop_on_interrupt(link: ArmLink, say: Callable[[str], None]) -> Iterator[ArmLink]:
    """Ctrl-C (KeyboardInterrupt) inside the block sends ``stop`` to the arm before it goes on up.

    A second Ctrl-C or SIGTERM while the stop is on its way is ignored: the stop must get out.
    """
    try:
        yield link
    except KeyboardInterrupt:
        ignored = _ignore_interrupts()
        try:
            say("interrupted: sending stop to the arm")
            try:
                reply = link.halt()
            except (LinkError, ValueError) as error:
                say(f"could not send stop ({error}): switch the servo power off")
            else:
                say("the arm stopped" if reply.get("ok") is True else
                    f"the arm refused stop ({reply.get('error')}): switch the servo power off")
        finally:
            _restore_handlers(ignored)
        raise


class Terminated(KeyboardInterrupt):
    """SIGTERM (a service manager, `kill`), handled as Ctrl-C is: the arm gets its stop."""


def _terminate(signum, frame):
    raise Terminated()


@contextlib.contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """Inside the block SIGTERM raises Terminated, so that stop_on_interrupt sees it."""
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _ignore_interrupts() -> dict:
    try:
        return {number: signal.signal(number, signal.SIG_IGN) for number in INTERRUPTS}
    except ValueError:  # not the main thread: signals are not ours to change
        return {}


def _restore_handlers(handlers: dict) -> None:
    for number, handler in handlers.items():
        signal.signal(number, handler)


def resets_on_open(url: str) -> bool:
    """True where opening ``url`` raises DTR whatever the program asks: the POSIX kernels do
    so for a serial device (a URL such as socket:// and a pseudo-terminal have no DTR line)."""
    return os.name == "posix" and "://" not in url and not url.startswith("/dev/pts/")


# -- finding the port ------------------------------------------------------------

@dataclass
class SerialPort:
    device: str
    usb_id: Optional[str]        # "2341:0043", None for a port that is not on USB
    description: str
    board: Optional[str]         # what a known Uno or clone id says it is, else None


def serial_ports() -> List[SerialPort]:
    """The serial ports of this machine: Unos and clones first, then by device name."""
    ports = []
    for info in list_ports.comports():
        usb = (info.vid, info.pid) if info.vid is not None and info.pid is not None else None
        ports.append(SerialPort(info.device, f"{usb[0]:04x}:{usb[1]:04x}" if usb else None,
                                info.description or "", UNO_USB_IDS.get(usb) if usb else None))
    return sorted(ports, key=lambda port: (port.board is None, port.device))


def auto_port(ports: List[SerialPort]) -> SerialPort:
    """The only Uno (or clone) among ``ports``; else a LinkError that says what to do."""
    unos = [port for port in ports if port.board]
    if len(unos) == 1:
        return unos[0]
    if unos:
        names = ", ".join(port.device for port in unos)
        raise LinkError(f"--port auto found {len(unos)} Unos ({names}): name one with --port")
    others = f" (there are {', '.join(port.device for port in ports)})" if ports else ""
    raise LinkError(f"--port auto found no Uno or clone among the serial ports{others}: plug the "
                    "arm's USB cable in and run `huepick ports`, or name the port with --port")
