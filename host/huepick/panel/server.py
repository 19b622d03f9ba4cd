"""The panel's web server: one page, a JSON API, MJPEG streams and a WebSocket (Starlette).

Who may move the arm: every request carries the start's random token, as
``Authorization: Bearer TOKEN`` or as the cookie set when the printed URL
(``/?token=TOKEN``) is opened; without it the answer is 401. A request whose
``Origin`` is not this server's own is refused with 403, so another site open in
the same browser cannot drive the arm through the cookie.
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import math
import secrets
import threading
from dataclasses import dataclass, field
from http.cookies import SimpleCookie
from importlib import resources
from typing import Dict, List, Optional
from urllib.parse import parse_qs

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, RedirectResponse, StreamingResponse
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from .. import arm
from ..calib import CalibrationError
from ..colors import ColorError, parse_color
from ..link import LinkError
from .controller import ArmController, plates_of
from .vision import Vision
from .wizard import CalibrationWizard

COOKIE = "huepick_token"
OBJECTS_PERIOD_S = 0.1        # how often a WebSocket is told the detected objects
SOCKET_QUEUE = 256            # messages a slow tab may fall behind before it misses some
MAX_BODY = 65536              # bytes; every request body the API takes is far smaller
SAME_SPOT_MM = 10.0           # an object found this near a spot already picked is the same object
MISSES = 2                    # picks of one spot that left the object there before sort skips it
MAX_SET_KEYS = 10             # settings one set line takes
JOG_KEYS = ("dx", "dy", "dz", "dpitch")
STATIC = resources.files(__package__) / "static"


class BadRequest(ValueError):
    """A request the panel refuses before anything reaches the arm."""


@dataclass
class Sorter:
    """``sort all``: picks every object of each sorted colour to its plate until none is off it."""

    running: bool = False
    picked: int = 0
    message: str = ""
    cancel: threading.Event = field(default_factory=threading.Event)

    def describe(self) -> dict:
        return {"running": self.running, "picked": self.picked, "message": self.message}


@dataclass
class Panel:
    controller: ArmController
    vision: Vision
    sort_plates: Dict[str, int]                 # colour name -> plate number
    wizard: Optional[CalibrationWizard] = None
    token: str = field(default_factory=lambda: secrets.token_urlsafe(24))
    sorter: Sorter = field(default_factory=Sorter)

    # -- what the page shows ----------------------------------------------
    def status(self) -> dict:
        view = self.vision.view
        plates = plates_of(self.controller.settings)
        first = plates.get(1)
        width, height = (view.frame.shape[1], view.frame.shape[0]) if view else (0, 0)
        return {"arm": self.controller.status, "pick_step": self.controller.pick_step,
                "link": {"error": self.controller.error, "reconnections": self.controller.reconnections},
                "objects": view.objects if view else [],
                "camera": {"width": width, "height": height, "frame": view.index if view else 0,
                           "fps": len(self.vision.frame_times), "error": self.vision.error},
                "plate": {"world": first} if first else None,
                "plates": {str(n): xy for n, xy in plates.items()},
                "sort": {**self.sorter.describe(),
                         "plates": {color: self.plate_for(color) for color in self.sort_plates}},
                "colors": {name: color.spec() for name, color in self.vision.colors.items()},
                "calibrated": self.vision.projector is not None}

    # -- picking -----------------------------------------------------------
    def plate_for(self, color: str) -> Optional[int]:
        """The plate ``color`` goes to: its --sort plate, or the only plate a one-plate arm has."""
        plates = plates_of(self.controller.settings)
        plate = self.sort_plates.get(color)
        if plate in plates:
            return plate
        return min(plates) if len(plates) == 1 else None

    def pick_message(self, x: float, y: float, plate: Optional[int]) -> dict:
        message = {"cmd": "pick", "x": round(x, 1), "y": round(y, 1)}
        if plate is None:
            return message
        plates = plates_of(self.controller.settings)
        if plate not in plates:
            raise BadRequest(f"there is no plate {plate}: the arm has plate(s) "
                             f"{', '.join(map(str, plates)) or 'none'}")
        if len(plates) > 1:
            message["plate"] = plate   # a firmware with one plate takes no plate number
        return message

    def sort_all(self) -> None:
        sorter = self.sorter
        skipped: List[List[float]] = []     # where the arm refused, or missed twice
        tries: List[List[float]] = []       # where a pick ended with its done step

        def near(world, places, count=1):
            return sum(math.dist(world, place) < SAME_SPOT_MM for place in places) >= count

        try:
            while not sorter.cancel.is_set():
                view = self.vision.view
                candidates = [o for o in (view.objects if view else [])
                              if o["color"] in self.sort_plates and o["world"]
                              and o["on_plate"] != self.plate_for(o["color"]) and not near(o["world"], skipped)]
                if not candidates:
                    sorter.message = (f"sorted: {sorter.picked} picked; {len(skipped)} left, refused or missed"
                                      if skipped else f"sorted: {sorter.picked} picked, none left")
                    return
                target = min(candidates, key=lambda o: list(self.sort_plates).index(o["color"]))
                if near(target["world"], tries, count=MISSES):
                    skipped.append(target["world"])
                    continue
                plate = self.plate_for(target["color"])
                sorter.message = f"picking {target['color']} at {target['world']} to plate {plate}"
                reply, end = self.controller.pick(self.pick_message(*target["world"], plate))
                if reply.get("ok") is not True:
                    skipped.append(target["world"])
                    continue
                if end is None or end.get("step") != "done":
                    sorter.message = f"sort ended: {json.dumps(end)}"
                    return
                tries.append(target["world"])
                sorter.picked += 1
                # the next choice must come from a frame taken after the object was put down
                self.vision.wait_newer(self.vision.view.index + 1, 2.0)
        except (LinkError, BadRequest) as error:
            sorter.message = f"sort ended: {error}"
        finally:
            sorter.running = False


# -- requests -------------------------------------------------------------

def _error(status: int, error: str, why: str = "") -> JSONResponse:
    body = {"ok": False, "error": error}
    if why:
        body["why"] = why
    return JSONResponse(body, status_code=status)


async def _body(request: Request) -> dict:
    try:
        body = json.loads(await request.body() or b"{}")
    except ValueError:
        raise BadRequest("the body is not JSON") from None
    if not isinstance(body, dict):
        raise BadRequest("the body must be a JSON object")
    return body


def _number(body: dict, key: str, required: bool = True) -> Optional[float]:
    if key not in body:
        if required:
            raise BadRequest(f"{key!r} is missing")
        return None
    value = body[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise BadRequest(f"{key!r} must be a finite number, got {json.dumps(value)}")
    return value


def _only(body: dict, allowed) -> None:
    unknown = sorted(set(body) - set(allowed))
    if unknown:
        raise BadRequest(f"unknown key(s) {', '.join(unknown)}; this request takes {', '.join(allowed)}")


def _arm_reply(reply: dict) -> JSONResponse:
    return JSONResponse(reply, status_code=200 if reply.get("ok") is True else 422)


def build_app(panel: Panel) -> Starlette:
    controller = panel.controller

    async def send(message: dict) -> JSONResponse:
        return _arm_reply(await run_in_threadpool(controller.request, message))

    async def index(request: Request):
        return FileResponse(STATIC / "index.html")

    async def status(request: Request):
        return JSONResponse(panel.status())

    async def settings(request: Request):
        await run_in_threadpool(controller.refresh_settings)
        return JSONResponse(controller.settings)

    async def pick(request: Request):
        body = await _body(request)
        _only(body, ("x", "y", "plate"))
        x, y = _number(body, "x"), _number(body, "y")
        plate = _number(body, "plate", required=False)
        if plate is not None and plate != int(plate):
            raise BadRequest("'plate' must be a whole number")
        return await send(panel.pick_message(x, y, None if plate is None else int(plate)))

    async def stop(request: Request):
        panel.sorter.cancel.set()
        sent = controller.send_stop()  # written here, before any hop to a worker thread
        return _arm_reply(await run_in_threadpool(controller.wait_reply, sent))

    async def jog(request: Request):
        body = await _body(request)
        _only(body, JOG_KEYS)
        steps = {k: _number(body, k) for k in JOG_KEYS if k in body}
        if not steps:
            raise BadRequest(f"a jog needs at least one of {', '.join(JOG_KEYS)}")
        # the firmware moves the tip along the straight line itself, and refuses with busy
        # while the arm still moves: a jog never queues behind another
        return await send({"cmd": "jog", **steps})

    async def joint(request: Request):
        body = await _body(request)
        _only(body, ("joint", "deg"))
        if body.get("joint") not in arm.SERVOS:
            raise BadRequest(f"'joint' must be one of {', '.join(arm.SERVOS)}")
        return await send({"cmd": "joint", "joint": body["joint"], "deg": _number(body, "deg")})

    async def set_settings(request: Request):
        body = await _body(request)
        if not 1 <= len(body) <= MAX_SET_KEYS:
            raise BadRequest(f"a set takes 1 to {MAX_SET_KEYS} settings, got {len(body)}")
        for key in body:
            _number(body, key)
        return await send({"cmd": "set", **body})

    def plain(command: str):
        async def endpoint(request: Request):
            return await send({"cmd": command})
        return endpoint

    async def sort(request: Request):
        sorter = panel.sorter
        if sorter.running:
            return _error(409, "busy", "already sorting")
        panel.sorter = sorter = Sorter(running=True)
        threading.Thread(target=panel.sort_all, name="sort", daemon=True).start()
        return JSONResponse({"ok": True, "sort": sorter.describe()})

    async def color(request: Request):
        body = await _body(request)
        _only(body, ("name", "range"))
        name = str(body.get("name", "")).strip().lower()
        if not name or not isinstance(body.get("range"), str):
            raise BadRequest('a colour needs "name" and "range" (H1-H2,S1-S2,V1-V2)')
        try:
            spec = parse_color(body["range"])
        except ColorError as error:
            raise BadRequest(str(error)) from None
        panel.vision.set_color(dataclasses.replace(spec, name=name))
        return JSONResponse({"ok": True, "colors": panel.status()["colors"]})

    async def tune(request: Request):
        body = await _body(request)
        _only(body, ("u", "v", "name"))
        suggestion = panel.vision.suggest(_number(body, "u"), _number(body, "v"),
                                          str(body.get("name", "tuned")))
        return JSONResponse({"ok": True, "range": suggestion.color.spec(),
                             "inside": round(suggestion.inside, 3), "outside": round(suggestion.outside, 4)})

    wizard_steps = {"start_capture", "capture", "calibrate", "locate", "start_register", "fit", "apply", "reset"}

    async def wizard_state(request: Request):
        if panel.wizard is None:
            return _error(404, "no_wizard", "this panel has no calibration wizard")
        return JSONResponse(panel.wizard.describe())

    async def wizard_step(request: Request):
        step = request.path_params["step"]
        if panel.wizard is None:
            return _error(404, "no_wizard", "this panel has no calibration wizard")
        if step == "touch":
            body = await _body(request)
            _only(body, ("mark",))
            mark = _number(body, "mark")
            return JSONResponse(await run_in_threadpool(panel.wizard.touch, int(mark)))
        if step not in wizard_steps:
            return _error(404, "unknown_step", f"the wizard's steps are {', '.join(sorted(wizard_steps | {'touch'}))}")
        return JSONResponse(await run_in_threadpool(getattr(panel.wizard, step)))

    async def stream(request: Request):
        mask = request.query_params.get("view") == "mask"

        async def frames():
            index = -1
            while not panel.vision.closed:
                view = await run_in_threadpool(panel.vision.wait_newer, index, 1.0)
                if view is None:
                    continue
                index = view.index
                data = view.mask_jpeg if mask else view.jpeg
                yield (b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: "
                       + str(len(data)).encode() + b"\r\n\r\n" + data + b"\r\n")

        return StreamingResponse(frames(), media_type="multipart/x-mixed-replace; boundary=frame",
                                 headers={"Cache-Control": "no-store"})

    async def socket(websocket: WebSocket):
        await websocket.accept()
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue = asyncio.Queue(SOCKET_QUEUE)

        def listener(kind: str, message: dict) -> None:
            def put():
                if not queue.full():
                    queue.put_nowait({"type": kind, "data": message})
            loop.call_soon_threadsafe(put)

        async def pump_objects():
            index = -1
            while True:
                await asyncio.sleep(OBJECTS_PERIOD_S)
                view = panel.vision.view
                if view is not None and view.index != index:
                    index = view.index
                    state = panel.status()
                    await queue.put({"type": "view", "data": {k: state[k] for k in (
                        "objects", "camera", "sort", "colors", "plates")}})

        controller.add_listener(listener)
        pumping = asyncio.ensure_future(pump_objects())
        try:
            await websocket.send_json({"type": "snapshot", "data": controller.snapshot()})
            while True:
                await websocket.send_json(await queue.get())
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            pumping.cancel()
            controller.remove_listener(listener)

    async def refused(request: Request, error: Exception):
        return _error(400, "bad_request", str(error))

    async def not_now(request: Request, error: Exception):
        return _error(422, "calibration", str(error))

    async def link_down(request: Request, error: Exception):
        return _error(503, "link", str(error))

    routes = [
        Route("/", index),
        Route("/api/status", status),
        Route("/api/settings", settings),
        Route("/api/pick", pick, methods=["POST"]),
        Route("/api/stop", stop, methods=["POST"]),
        Route("/api/jog", jog, methods=["POST"]),
        Route("/api/joint", joint, methods=["POST"]),
        Route("/api/set", set_settings, methods=["POST"]),
        Route("/api/sort", sort, methods=["POST"]),
        Route("/api/color", color, methods=["POST"]),
        Route("/api/tune", tune, methods=["POST"]),
        Route("/api/stream", stream),
        Route("/api/wizard", wizard_state),
        Route("/api/wizard/{step:str}", wizard_step, methods=["POST"]),
        WebSocketRoute("/api/ws", socket),
        Mount("/static", StaticFiles(directory=str(STATIC)), name="static"),
    ]
    for command in ("home", "save", "status"):
        routes.append(Route(f"/api/{command}", plain(command), methods=["POST"]))
    app = Starlette(routes=routes,
                    exception_handlers={BadRequest: refused, ValueError: refused, LinkError: link_down,
                                        CalibrationError: not_now},
                    max_body_size=MAX_BODY)
    return TokenGuard(app, panel.token)


class TokenGuard:
    """ASGI middleware: the token and the same-origin rule for every HTTP and WebSocket request."""

    def __init__(self, app, token: str):
        self.app = app
        self.token = token

    def _headers(self, scope) -> Dict[str, str]:
        return {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}

    def _has_token(self, headers: Dict[str, str]) -> bool:
        given = ""
        authorization = headers.get("authorization", "")
        if authorization.lower().startswith("bearer "):
            given = authorization[7:].strip()
        elif "cookie" in headers:
            cookie = SimpleCookie()
            cookie.load(headers["cookie"])
            if COOKIE in cookie:
                given = cookie[COOKIE].value
        return bool(given) and secrets.compare_digest(given, self.token)

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = self._headers(scope)
        origin = headers.get("origin")
        if origin is not None and origin != f"http://{headers.get('host', '')}":
            return await self._deny(scope, receive, send, 403, "requests from another origin are refused")
        if self._has_token(headers):
            return await self.app(scope, receive, send)
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        given = (query.get("token") or [""])[0]
        if scope["type"] == "http" and scope["path"] == "/" and given \
                and secrets.compare_digest(given, self.token):
            response = RedirectResponse("/", status_code=303)
            response.set_cookie(COOKIE, self.token, httponly=True, samesite="strict")
            return await response(scope, receive, send)
        return await self._deny(scope, receive, send, 401,
                                "this panel needs its token: open the URL `huepick serve` printed, "
                                "or send Authorization: Bearer TOKEN")

    async def _deny(self, scope, receive, send, status: int, why: str):
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008})
            return
        await _error(status, "unauthorized" if status == 401 else "forbidden", why)(scope, receive, send)
