"""huepick shell: an interactive session with the arm on one opening of the port.

A request is a JSON object ('{"cmd":"status"}', or the protocol's <...> framing) or words:
a command and KEY=VALUE pairs (``pick x=100 y=20 plate=2``, ``jog dz=-5``,
``joint joint=elbow deg=30``), or only pairs for a move (``x=120 y=80``). Replies and
events are printed as they come, also while a line is being typed.
"""

from __future__ import annotations

import json
import os
import sys
import threading

from ..link import ArmLink, LinkError, Terminated
from .options import EXIT_ERROR, EXIT_OK, add_link_options, arm_session
from .send import parse_message

try:
    import readline
except ImportError:  # no GNU readline (Windows): plain input() without editing or history
    readline = None

DEFAULT_HISTORY = "~/.huepick_history"
HISTORY_LENGTH = 1000
LISTEN_S = 0.05           # how long the listener holds the port per look for a line
PROMPT = "huepick> "
QUIT = ("quit", "exit")
GREEN, RED, CYAN, PLAIN = "\x1b[32m", "\x1b[31m", "\x1b[36m", "\x1b[0m"
INTRO = ("type a request as JSON or as words (status, x=120 y=80, pick x=100 y=20 plate=2, "
         "jog dz=-5); help lists the firmware's commands; Ctrl-C stops the arm; "
         "Ctrl-D or quit leaves")


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("shell", help="an interactive session with the arm on one opening "
                                                 "of the port (one reset), with line editing and history")
    add_link_options(parser)
    parser.add_argument("--history", default=DEFAULT_HISTORY, metavar="FILE",
                        help=f"where the typed lines are kept (default {DEFAULT_HISTORY})")
    parser.set_defaults(run=run)


def parse_words(line: str) -> dict:
    """``pick x=100 y=20`` -> {"cmd": "pick", "x": 100, "y": 20}; values are JSON, else text."""
    words = line.split()
    message = {} if "=" in words[0] else {"cmd": words.pop(0)}
    for word in words:
        key, equals, value = word.partition("=")
        if not equals or not key:
            raise ValueError(f"{word!r} is not KEY=VALUE: write e.g. pick x=100 y=20, or a JSON object")
        try:
            message[key] = json.loads(value)
        except ValueError:
            message[key] = value
    return message


def parse_line(line: str) -> dict:
    line = line.strip()
    if line in ("help", "?"):
        return {"cmd": "help"}
    if line[:1] in "{<":
        return parse_message(line)
    return parse_words(line)


def describe(message: dict) -> str:
    """One line for a reply or an event: its fields as KEY=VALUE, the protocol's bookkeeping left out."""
    fields = " ".join(f"{key}={json.dumps(value, separators=(',', ':'))}"
                      for key, value in message.items() if key not in ("ok", "event", "error", "commands"))
    if "event" in message:
        return f"event {message['event']} {fields}".rstrip()
    if message.get("ok") is True:
        lines = [f"ok {fields}".rstrip()] + [f"  {entry}" for entry in message.get("commands", [])]
        return "\n".join(lines)
    return f"refused: {message.get('error', 'no error given')} {fields}".rstrip()


class Console:
    """Prints replies and events; one typed at the prompt is not torn by an event coming in."""

    def __init__(self, interactive: bool, color: bool):
        self.interactive = interactive
        self.color = color
        self.at_prompt = False
        self.prompt = PROMPT if interactive else ""
        self._lock = threading.Lock()

    def _paint(self, text: str, color: str) -> str:
        return f"{color}{text}{PLAIN}" if self.color else text

    def say(self, text: str, color: str = "") -> None:
        with self._lock:
            if self.at_prompt and self.interactive:
                # wipe the prompt line, print, then give back the prompt with what was typed so far
                typed = readline.get_line_buffer() if readline else ""
                sys.stdout.write(f"\r\x1b[K{self._paint(text, color)}\n{self.prompt}{typed}")
            else:
                sys.stdout.write(self._paint(text, color) + "\n")
            sys.stdout.flush()

    def message(self, message: dict) -> None:
        if "event" in message:
            color = CYAN
        else:
            color = GREEN if message.get("ok") is True else RED
        self.say(describe(message), color)


class Session:
    """The link shared by the prompt (requests) and a listener thread (events while idle)."""

    def __init__(self, link: ArmLink, console: Console):
        self.link = link
        self.console = console
        self._port = threading.Lock()
        self._done = threading.Event()
        self._listener = threading.Thread(target=self._listen, daemon=True)
        link.on_event = console.message

    def __enter__(self) -> "Session":
        self._listener.start()
        return self

    def __exit__(self, *exc) -> None:
        # the listener lets go of the port first: a stop sent on the way out must have it alone
        self._done.set()
        self._listener.join()

    def _listen(self) -> None:
        while not self._done.is_set():
            try:
                with self._port:
                    message = self.link.read_message(LISTEN_S)  # an event is printed by on_event
            except LinkError as error:
                self.console.say(f"{error}; leave with Ctrl-D and start the shell again", RED)
                return
            if message is not None and "ok" in message:
                self.console.say(f"late {describe(message)}", RED)  # its request had timed out
            self._done.wait(0.001)  # a gap in which the prompt's request can take the port

    def request(self, message: dict) -> dict:
        with self._port:
            return self.link.request(message, check=False)


def load_history(path: str) -> None:
    if readline is None:
        return
    readline.set_history_length(HISTORY_LENGTH)
    if os.path.exists(path):
        readline.read_history_file(path)


def save_history(path: str) -> None:
    if readline is None:
        return
    try:
        readline.write_history_file(path)
    except OSError as error:
        print(f"huepick shell: history not saved to {path} ({error.strerror}): choose another "
              "file with --history", file=sys.stderr)


def run(args) -> int:
    interactive = sys.stdin.isatty()
    console = Console(interactive, color=sys.stdout.isatty() and "NO_COLOR" not in os.environ)
    history = os.path.expanduser(args.history)
    with arm_session(args) as link, Session(link, console) as session:
        if interactive:
            load_history(history)
            console.say(INTRO)
        try:
            while _one_line(session, console):
                pass
        finally:
            if interactive:
                save_history(history)
        return EXIT_OK if link.is_open else EXIT_ERROR  # a session whose port went away failed


def _one_line(session: Session, console: Console) -> bool:
    """Reads, sends and prints one request; False when the session ends."""
    try:
        console.at_prompt = True
        try:
            line = input(console.prompt)
        finally:
            console.at_prompt = False
        if line.strip() in QUIT:
            return False
        if not line.strip():
            return True
        try:
            message = parse_line(line)
        except ValueError as error:
            console.say(f"error: {error}", RED)
            return True
        try:
            console.message(session.request(message))
        except ValueError as error:  # a request the firmware could not take, refused before sending
            console.say(f"error: {error}", RED)
    except EOFError:
        if console.interactive:
            console.say("")
        return False
    except Terminated:
        raise
    except KeyboardInterrupt:
        console.say("^C: stop", RED)
        console.message(session.request({"cmd": "stop"}))
    return True
