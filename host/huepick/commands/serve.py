"""huepick serve: the web control panel (live camera, colour tuning, click to pick, jog, Stop).

    huepick serve --source 0 --port /dev/ttyACM0 --calib camera.yaml [--listen 127.0.0.1:8000]
    huepick serve --demo        # the synthetic camera and the simulated Uno, nothing else needed

It prints ``panel: http://127.0.0.1:PORT/?token=TOKEN``; open that URL. Ctrl-C or
SIGTERM sends ``stop`` to the arm before the command exits (status 130).
"""

from __future__ import annotations

import argparse
import contextlib
import ipaddress
import os
import pathlib
import signal
import socket
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Tuple

import uvicorn

from .. import arm, demo
from ..calib import load_model
from ..camera import Board, CameraModel
from ..colors import parse_color
from ..link import ArmLink, LinkError
from ..panel.controller import ArmController, plate_keys
from ..panel.server import Panel, build_app
from ..panel.vision import CameraFeed, Vision
from ..panel.wizard import CalibrationWizard
from ..sources import SYNTHETIC, open_source
from ..synthetic import ArmScene, SceneFeed, SceneObject, SyntheticCamera, default_camera

EXIT_OK, EXIT_ERROR, EXIT_INTERRUPTED = 0, 2, 130
DEFAULT_LISTEN = "127.0.0.1:8000"
DEFAULT_SORT = "red=1,blue=2"

# The demo's table: the arm and its plates where demo.py puts them, and tokens within reach.
DEMO_OBJECTS = (("red", 80.0, 30.0), ("blue", 10.0, 50.0), ("red", 130.0, 90.0))
DEMO_PLATES = {1: (-80.0, -50.0), 2: (150.0, -30.0), 3: (-60.0, 60.0), 4: (-20.0, 130.0)}
DEMO_TOKEN_RADIUS_MM = 14.0


@dataclass
class Setup:
    """What serve runs on: the arm, the camera, its calibration and where the wizard saves it."""

    controller: ArmController
    feed: object                      # CameraFeed or SceneFeed: read() -> the latest frame
    model: Optional[CameraModel]
    calib_path: str
    stage: Optional[Callable[[str], None]] = None   # the demo camera's stand-in for the user


def parse_listen(text: str) -> Tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"--listen {text!r} should be HOST:PORT, e.g. 127.0.0.1:8000 (port 0: any free one)")
    return host.strip("[]"), int(port)


def parse_sort(text: str) -> Dict[str, int]:
    """``red=1,blue=2`` -> {"red": 1, "blue": 2}: which plate each colour goes to."""
    plates: Dict[str, int] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, _, plate = part.partition("=")
        if not plate.isdigit() or int(plate) < 1:
            raise ValueError(f"--sort {text!r}: each entry is COLOUR=PLATE, e.g. red=1,blue=2")
        parse_color(name)
        plates[name.strip().lower()] = int(plate)
    if not plates:
        raise ValueError("--sort needs at least one COLOUR=PLATE")
    return plates


def add_parser(subparsers):
    p = subparsers.add_parser("serve", help="the web control panel: live camera, click to pick, jog, Stop",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--demo", action="store_true",
                   help="run on the synthetic camera and the simulated Uno (tools/uno-sim)")
    p.add_argument("--source", help="camera index, video, image, folder, 'glob', or 'synthetic' "
                                    "(the demo's tokens, moved as the arm's servos say)")
    p.add_argument("--port", help="the arm's serial port: /dev/ttyACM0, COM3, socket://h:p, ...")
    p.add_argument("--calib", metavar="FILE", help="calibration YAML (with the table pose for world positions)")
    p.add_argument("--listen", default=DEFAULT_LISTEN, metavar="HOST:PORT",
                   help=f"address to serve on (default {DEFAULT_LISTEN}; port 0 picks a free one)")
    p.add_argument("--sort", default=DEFAULT_SORT, metavar="C=N,...",
                   help=f"colours to detect and the plate each goes to (default {DEFAULT_SORT})")
    p.add_argument("--sim-log", metavar="DIR",
                   help="--demo: keep the simulated Uno's pulse trace and UART log (trace.csv, uart.jsonl) in DIR")
    p.add_argument("--baud", type=int, default=115200)
    p.add_argument("--boot-timeout", type=float, default=4.0,
                   help="how long to wait for the firmware's boot banner, s")
    p.set_defaults(run=run)
    return p


def _bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        raise ValueError(f"cannot listen on {host}:{port} ({error.strerror}): choose another "
                         "--listen, e.g. 127.0.0.1:0 for any free port") from None
    sock.listen(16)
    return sock


def demo_settings(settings: dict) -> dict:
    """The demo's arm pose and plates, in the keys this firmware has (one plate or several)."""
    wanted = {k: v for k, v in demo.ARM_SETTINGS.items() if k.startswith("arm_")}
    for number, (x, y) in DEMO_PLATES.items():
        x_key, y_key = plate_keys(number)
        if x_key in settings:
            wanted.update({x_key: x, y_key: y})
    return wanted


def _start_demo(stack: contextlib.ExitStack, args):
    firmware = demo.REPO / "build" / "firmware" / "firmware.elf"
    if not firmware.exists():
        print("serve: building the firmware (tools/build-firmware)...", file=sys.stderr, flush=True)
        # a build over the flash budget still leaves an ELF the simulator runs
        subprocess.run([str(demo.REPO / "tools" / "build-firmware")], check=False, stdout=sys.stderr)
    if args.sim_log:
        logs = pathlib.Path(args.sim_log)
        logs.mkdir(parents=True, exist_ok=True)
    else:
        logs = pathlib.Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="huepick-serve-")))
    uno = demo.SimulatedUno(logs, realtime=True)
    stack.callback(uno.close)
    controller = ArmController(ArmLink.open(uno.port, boot_timeout=args.boot_timeout))
    stack.callback(controller.close)
    controller.start()
    for key, value in demo_settings(controller.settings).items():
        controller.request({"cmd": "set", key: value})
    feed = _scene_feed(controller)
    return Setup(controller, feed, feed.camera.model, str(logs / "camera.yaml"), stage=feed.show)


def _scene_feed(controller: ArmController) -> SceneFeed:
    """The synthetic camera on the demo's tokens, which the arm moves as its servos say."""
    camera = SyntheticCamera(default_camera(), seed=7)
    scene = ArmScene([SceneObject(color, x=x, y=y, radius=DEMO_TOKEN_RADIUS_MM)
                      for color, x, y in DEMO_OBJECTS])

    calibration = [f"{servo}_{part}" for servo in arm.SERVOS for part in ("zero", "us_deg")]

    def follow(kind: str, message: dict) -> None:
        # the pulses say where the arm is only through the servos' calibration settings
        if kind == "status" and message.get("pulses") and all(k in controller.settings for k in calibration):
            scene.follow(controller.settings, message["pulses"])

    controller.add_listener(follow)
    return SceneFeed(camera, scene)


def _start_hardware(stack: contextlib.ExitStack, args, colors: List[str]):
    missing = [name for name in ("source", "port", "calib") if not getattr(args, name)]
    if missing:
        raise ValueError(f"serve needs --{', --'.join(missing)} (or --demo for the simulated arm and camera)")
    if os.path.exists(args.calib):
        model = load_model(args.calib)
    else:
        print(f"serve: {args.calib} does not exist yet: the panel's calibration wizard writes it",
              file=sys.stderr, flush=True)
        model = None
    # a source that does not open is refused before the port opens (and resets the Uno)
    frames = None if args.source == SYNTHETIC else iter(open_source(args.source, colors=colors))
    controller = ArmController(ArmLink.open(args.port, baudrate=args.baud, boot_timeout=args.boot_timeout))
    stack.callback(controller.close)
    controller.start()
    if frames is None:
        feed = _scene_feed(controller)
        return Setup(controller, feed, model, args.calib, stage=feed.show)
    return Setup(controller, CameraFeed(frames), model, args.calib)


def run(args) -> int:
    host, port = parse_listen(args.listen)
    sort_plates = parse_sort(args.sort)
    sock = _bind(host, port)
    if not ipaddress.ip_address(sock.getsockname()[0]).is_loopback:
        print(f"serve: listening on {host}, beyond this machine: whoever has the token can move the arm",
              file=sys.stderr, flush=True)
    interrupted: List[int] = []
    with contextlib.ExitStack() as stack:
        stack.callback(sock.close)
        setup = _start_demo(stack, args) if args.demo else _start_hardware(stack, args, list(sort_plates))
        controller, model = setup.controller, setup.model
        vision = Vision(setup.feed, model, {name: parse_color(name) for name in sort_plates},
                        lambda: (controller.settings, controller.status)).start()
        stack.callback(vision.close)
        wizard = CalibrationWizard(vision, controller, setup.calib_path, model.board if model else Board(),
                                   stage=setup.stage)
        panel = Panel(controller, vision, sort_plates, wizard)
        server = uvicorn.Server(uvicorn.Config(build_app(panel), log_level="warning", lifespan="off",
                                               timeout_graceful_shutdown=1))
        bound_host, bound_port = sock.getsockname()[:2]
        shown = f"[{bound_host}]" if ":" in bound_host else bound_host
        print(f"panel: http://{shown}:{bound_port}/?token={panel.token}", flush=True)

        def remember(signum, frame):
            interrupted.append(signum)
            server.should_exit = True

        previous = {sig: signal.signal(sig, remember) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            server.run(sockets=[sock])
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            panel.sorter.cancel.set()
            try:
                controller.stop()
            except LinkError as error:
                print(f"serve: could not send stop: {error}", file=sys.stderr)
    return EXIT_INTERRUPTED if interrupted else EXIT_OK
