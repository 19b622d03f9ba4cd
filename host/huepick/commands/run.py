"""huepick run: detect, wait until the object is still, send the arm, repeat.

With ``--sort red=1,blue=2`` it picks every object of each colour to its plate,
one at a time, until none is left.
"""

from __future__ import annotations

import math
import re
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ..arm import plates_of
from ..calib import check_frame_size, load_model
from ..colors import ColorError, ColorRange, parse_color
from ..demo import PLATE_RADIUS_MM
from ..link import ArmLink, LinkClosed, LinkError, LinkTimeout
from ..project import TableProjector
from .detect import locate
from .options import (EXIT_OK, EXIT_REFUSED, add_detect_options, add_link_options, add_source_options,
                      arm_session, colors_from, detector_from, emit, frames_from, progress)
from .send import MOVE_TIMEOUT, PICK_TIMEOUT, completion_event

STILL_FRAMES = 5          # frames an object must stay put before the arm is sent
STILL_MM = 2.0            # how far it may wander meanwhile
PLATES = range(1, 5)      # the firmware's plate numbers
MAX_OBJECTS = 20          # objects per colour looked at in one frame when sorting
SORT_ITEM = re.compile(r"(?P<color>[^=]+)=(?P<plate>\d+)(?:,|$)")


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("run", help="detect, wait until still, send the arm, repeat")
    add_source_options(parser)
    add_detect_options(parser)
    add_link_options(parser)
    parser.add_argument("--calib", required=True, metavar="FILE")
    parser.add_argument("--pick", action="store_true", help="pick the object and put it on the plate")
    parser.add_argument("--sort", metavar="C=N,...",
                        help="pick every object of each colour to its plate (1-4), one at a time, "
                             "until none is left, e.g. red=1,blue=2 (instead of --color)")
    parser.add_argument("--z", type=float, help="tip height sent with each move or pick, mm "
                                                "(default: the firmware's grasp_z)")
    parser.add_argument("--still-frames", type=int, default=STILL_FRAMES)
    parser.add_argument("--still-mm", type=float, default=STILL_MM)
    parser.add_argument("--reconnect-timeout", type=float, default=30.0)
    parser.set_defaults(run=run)


class StillnessTracker:
    """Says when a target has stayed within ``tolerance`` mm for ``frames`` frames in a row."""

    def __init__(self, frames: int = STILL_FRAMES, tolerance: float = STILL_MM):
        self.frames = frames
        self.tolerance = tolerance
        self.history: List[np.ndarray] = []

    def update(self, world: Optional[Sequence[float]]) -> Optional[np.ndarray]:
        if world is None:
            self.history.clear()
            return None
        point = np.asarray(world, dtype=float)
        if self.history and np.linalg.norm(point - self.history[0]) > self.tolerance:
            self.history.clear()
        self.history.append(point)
        if len(self.history) >= self.frames:
            return np.mean(self.history[-self.frames:], axis=0)
        return None

    def reset(self) -> None:
        self.history.clear()


def run(args) -> int:
    if args.sort:
        return sort(args)
    colors = colors_from(args)
    projector = TableProjector(load_model(args.calib, need_pose=True))
    detector = detector_from(args, colors)
    tracker = StillnessTracker(args.still_frames, args.still_mm)
    last_target: Optional[np.ndarray] = None
    sent = 0
    with arm_session(args) as link:
        for frame in frames_from(args, "scene", colors=[c.name for c in colors], limit=args.frames):
            check_frame_size(frame.image, projector.model, frame.name)
            records = locate(detector.detect(frame.image), projector, args.height, args.top_only)
            # an object cut by the image edge has a wrong centre: wait until it is all in view
            located = [r for r in records if r["found"] and r.get("world") and not r["at_border"]]
            target = max(located, key=lambda r: r["area"]) if located else None
            still = tracker.update(target["world"] if target else None)
            if still is None:
                continue
            if last_target is not None and np.linalg.norm(still - last_target) <= args.still_mm \
                    and not args.pick:
                continue  # already there
            x, y = (round(float(c), 1) for c in still)
            message = {"cmd": "pick", "x": x, "y": y} if args.pick else {"x": x, "y": y}
            if args.z is not None:
                message["z"] = round(args.z, 1)
            try:
                reply = link.request(message, check=False)
                emit({"frame": frame.index, "sent": message, "reply": reply})
                if reply.get("ok") is True:
                    event, step = completion_event(message)
                    done = link.wait_event(event, PICK_TIMEOUT if args.pick else MOVE_TIMEOUT,
                                           request_id=reply.get("id"), step=step,
                                           fail_on=("stopped", "fault"))
                    emit({"frame": frame.index, "event": done})
                    last_target = still
                    sent += 1
            except LinkClosed as error:
                progress(f"{error}; waiting for the port to come back...")
                link.reconnect(timeout=args.reconnect_timeout)
                progress("reconnected")
            except LinkTimeout as error:
                progress(f"{error}; carrying on")
            tracker.reset()
    progress(f"sent {sent} target(s)")
    return EXIT_OK


# -- sorting -------------------------------------------------------------------

def parse_sort(text: str) -> List[Tuple[ColorRange, int]]:
    """``red=1,blue=2`` -> [(red, 1), (blue, 2)]; an HSV range may stand for a name."""
    plan: List[Tuple[ColorRange, int]] = []
    position = 0
    while position < len(text):
        match = SORT_ITEM.match(text, position)
        if not match:
            raise ColorError(f"--sort {text!r} should be COLOUR=PLATE pairs, e.g. red=1,blue=2")
        plate = int(match["plate"])
        if plate not in PLATES:
            raise ColorError(f"--sort: plate {plate} of {match['color']} is not one of "
                             f"{PLATES.start}-{PLATES.stop - 1}")
        plan.append((parse_color(match["color"]), plate))
        position = match.end()
    names = [color.name for color, _ in plan]
    if not plan or len(set(names)) != len(names):
        raise ColorError(f"--sort {text!r} should name each colour once, e.g. red=1,blue=2")
    return plan


def plate_positions(link: ArmLink, plates) -> Dict[int, Tuple[float, float]]:
    """World (x, y) of each plate, from the firmware's settings."""
    known = plates_of(link.request({"cmd": "get"}))
    positions = {}
    for plate in plates:
        if plate not in known:
            raise LinkError(f"the firmware has no plate {plate} (no setting plate{plate}_x): "
                            "update the firmware, or sort to plate 1")
        positions[plate] = (float(known[plate][0]), float(known[plate][1]))
    return positions


def _near(point, others, distance: float) -> bool:
    return any(math.hypot(point[0] - other[0], point[1] - other[1]) <= distance for other in others)


def sort(args) -> int:
    if args.color:
        raise ValueError("--sort names the colours itself: leave --color out")
    plan = parse_sort(args.sort)
    plate_of = {color.name: plate for color, plate in plan}
    projector = TableProjector(load_model(args.calib, need_pose=True))
    detector = detector_from(args, [color for color, _ in plan])
    tracker = StillnessTracker(args.still_frames, args.still_mm)
    refused: List[Tuple[float, float]] = []
    placed = empty = 0
    cleared = False
    with arm_session(args) as link:
        plates = plate_positions(link, set(plate_of.values()))
        frames = frames_from(args, "sort", colors=list(plate_of), limit=args.frames)
        # only the synthetic camera's scene needs telling what the arm moved: a camera sees it happen
        scene = getattr(frames, "scene", None)
        for frame in frames:
            check_frame_size(frame.image, projector.model, frame.name)
            records = locate(detector.detect(frame.image, max_objects=MAX_OBJECTS), projector,
                             args.height, args.top_only)
            # what lies on a plate is sorted already; what the arm refused stays where it is
            left = [r for r in records if r["found"] and r.get("world") and not r["at_border"]
                    and not _near(r["world"], plates.values(), PLATE_RADIUS_MM)
                    and not _near(r["world"], refused, args.still_mm * 2)]
            if not left:
                tracker.reset()
                empty += 1
                if empty >= args.still_frames:
                    cleared = True
                    break
                continue
            empty = 0
            # keep watching the object the tracker follows, else take the largest
            followed = tracker.history[0] if tracker.history else None
            target = (min(left, key=lambda r: math.dist(r["world"], followed)) if followed is not None
                      else max(left, key=lambda r: r["area"]))
            still = tracker.update(target["world"])
            if still is None:
                continue
            tracker.reset()
            plate = plate_of[target["color"]]
            x, y = (round(float(c), 1) for c in still)
            message = {"cmd": "pick", "x": x, "y": y, "plate": plate}
            if args.z is not None:
                message["z"] = round(args.z, 1)
            reply = link.request(message, check=False)
            emit({"frame": frame.index, "sent": message, "reply": reply})
            if reply.get("ok") is not True:
                refused.append((x, y))
                progress(f"the arm refused the {target['color']} object at ({x}, {y}) mm "
                         f"({reply.get('error')}); it stays where it is")
                continue
            done = link.wait_event("pick", PICK_TIMEOUT, request_id=reply.get("id"), step="done",
                                   fail_on=("stopped", "fault"))
            emit({"frame": frame.index, "event": done})
            placed += 1
            if scene is not None:
                scene.carry((x, y), plates[plate])
    if not cleared:
        progress(f"sorted {placed} object(s) to their plates; the source ended before the table "
                 "was clear: run again, or give more --frames")
        return EXIT_REFUSED
    left_over = f"the {len(refused)} the arm refused are left" if refused else "none is left"
    progress(f"sorted {placed} object(s) to their plates; {left_over}")
    return EXIT_REFUSED if refused else EXIT_OK
