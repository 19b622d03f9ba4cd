"""A synthetic camera: renders realistic frames of the table with their ground truth.

    camera = SyntheticCamera(default_camera())
    frame, truth = camera.render([SceneObject("red", x=40, y=-30)], board=Board())
    frame, truth = camera.render_board_view(Board(), rotation, translation)

Rendering is exact ray casting through the camera model: every (super-sampled)
pixel is undistorted once into a viewing ray, the ray is intersected with the
table plane (or a free-floating board, or an object's top face), and the
surface is sampled there. Averaging the super-samples anti-aliases the edges,
so chessboard corners found in a rendered view carry no bias and calibration
recovers the camera's intrinsics. On top: a wood-like table texture, a
lighting gradient with vignetting, lens blur, sensor noise and coloured specks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator, List, Optional, Sequence, Tuple

import cv2
import numpy as np

from . import arm
from .camera import Board, CameraModel, look_at, undistort_normalized
from .colors import NAMED_COLORS, parse_color

# A 640x480 camera 470 mm above the table, ~540 mm from the middle of its view,
# looking down ~32 deg from the vertical: it sees about 400x300 mm of the table.
DEFAULT_SIZE = (640, 480)
DEFAULT_MATRIX = ((820.0, 0.0, 323.5), (0.0, 818.0, 238.2), (0.0, 0.0, 1.0))
DEFAULT_DISTORTION = (-0.12, 0.09, 0.0008, -0.0006, 0.0)
DEFAULT_EYE = (-265.0, 40.0, 470.0)
DEFAULT_TARGET = (30.0, 40.0, 0.0)

TABLE_TEXEL = 0.5            # mm per texel of the table texture
TABLE_TEXTURE_SIZE = 1024    # texels; wraps, so ~0.5 m repeats
BOARD_WHITE = 205.0
BOARD_BLACK = 28.0
BOARD_MARGIN = 0.5           # white border around the squares, in squares
SIDE_SHADE = 0.55            # an object's side walls are this much darker than its top


def default_camera() -> CameraModel:
    """The camera of the ``synthetic`` source: fixed intrinsics and table pose."""
    rotation, translation = look_at(DEFAULT_EYE, DEFAULT_TARGET)
    return CameraModel(np.array(DEFAULT_MATRIX), np.array(DEFAULT_DISTORTION), DEFAULT_SIZE,
                       rotation, translation)


@dataclass
class SceneObject:
    """A coloured token lying on the table: a disc or a square, ``height`` mm tall."""

    color: str = "red"
    x: float = 0.0
    y: float = 0.0
    radius: float = 15.0          # disc radius, or half the side of a square
    height: float = 0.0
    shape: str = "disc"
    angle: float = 0.0            # deg, turns a square about its vertical axis
    bgr: Optional[Tuple[int, int, int]] = None
    side_bgr: Optional[Tuple[int, int, int]] = None   # default: the top colour in shadow

    def color_bgr(self) -> Tuple[int, int, int]:
        return self.bgr if self.bgr is not None else parse_color(self.color).swatch_bgr()


@dataclass
class GroundTruth:
    """What was rendered: the true camera and, per object, its world and pixel centre."""

    camera: CameraModel
    objects: List[dict] = field(default_factory=list)   # color, world [x, y, z], pixel [u, v]
    board_corners: Optional[np.ndarray] = None          # (N, 2) px, canonical order
    board_rotation: Optional[np.ndarray] = None         # board -> camera
    board_translation: Optional[np.ndarray] = None


def board_reflectance(board: Board, x: np.ndarray, y: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Grey level and coverage of the board at board-local (x, y) mm.

    The squares are counted from the corner square next to the first inner
    corner, which is black; on a 9x6 board the opposite corner square is white,
    which is what tells a canonical view from one rotated by 180 degrees.
    """
    square = board.square
    margin = BOARD_MARGIN * square
    i = np.floor(x / square)
    j = np.floor(y / square)
    inside_squares = (i >= -1) & (i <= board.rows - 1) & (j >= -1) & (j <= board.columns - 1)
    black = inside_squares & ((i + j) % 2 == 0)
    on_paper = ((x >= -square - margin) & (x <= board.rows * square + margin)
                & (y >= -square - margin) & (y <= board.columns * square + margin))
    grey = np.where(black, BOARD_BLACK, BOARD_WHITE).astype(np.float32)
    return grey, on_paper


class SyntheticCamera:
    """Renders frames for one camera model (intrinsics fixed, pose may change per call)."""

    def __init__(self, model: CameraModel, supersample: int = 2, seed: int = 0):
        self.model = model
        self.supersample = int(supersample)
        self.rng = np.random.default_rng(seed)
        self._rays = self._undistorted_rays()
        self._table_texture = self._make_table_texture()
        self._table_cache = None  # (pose key, x, y, valid, colours) of the last table pose

    # -- geometry ---------------------------------------------------------
    def _undistorted_rays(self) -> np.ndarray:
        """(H*s, W*s, 3) camera-frame rays (x, y, 1) through the sub-pixel centres."""
        width, height = self.model.image_size
        s = self.supersample
        # sub-pixel centres in OpenCV pixel coordinates (pixel (0, 0) is centred at 0.0)
        us = (np.arange(width * s) + 0.5) / s - 0.5
        vs = (np.arange(height * s) + 0.5) / s - 0.5
        grid = np.stack(np.meshgrid(us, vs), axis=-1).reshape(-1, 1, 2)
        normalized = undistort_normalized(grid, self.model.matrix,
                                          self.model.distortion).reshape(height * s, width * s, 2)
        ones = np.ones(normalized.shape[:2] + (1,), dtype=np.float64)
        return np.concatenate([normalized, ones], axis=-1).astype(np.float32)

    @staticmethod
    def _hit_plane(rays: np.ndarray, rotation: np.ndarray, translation: np.ndarray):
        """Plane-local (x, y) where ``rays`` meet the plane z = 0 of a frame with pose (R, t).

        (R, t) maps plane coordinates into the camera frame. Rays that miss the
        plane, or meet it behind the camera, get ``valid = False``.
        """
        normal = rotation[:, 2]
        denominator = rays @ normal.astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = np.float32(normal @ translation) / denominator
        valid = np.isfinite(depth) & (depth > 0)
        depth = np.where(valid, depth, 0).astype(np.float32)
        local = (rays * depth[..., None] - translation.astype(np.float32)) @ rotation.astype(np.float32)
        return local[..., 0], local[..., 1], valid

    def _table_pose(self, model: CameraModel, height: float = 0.0):
        """Pose of the world plane z = ``height`` as seen by ``model``."""
        offset = model.rotation @ np.array([0.0, 0.0, height]) + model.translation
        return model.rotation, offset

    def _pixel_box(self, model: CameraModel, corners: np.ndarray, pad: int = 4):
        """Super-sampled pixel window (x0, y0, x1, y1) covering projected world ``corners``."""
        pixels = model.project(corners)
        s = self.supersample
        width, height = model.image_size
        x0 = int(np.clip(np.floor(pixels[:, 0].min() * s) - pad * s, 0, width * s))
        x1 = int(np.clip(np.ceil(pixels[:, 0].max() * s) + pad * s, 0, width * s))
        y0 = int(np.clip(np.floor(pixels[:, 1].min() * s) - pad * s, 0, height * s))
        y1 = int(np.clip(np.ceil(pixels[:, 1].max() * s) + pad * s, 0, height * s))
        return x0, y0, x1, y1

    # -- surfaces ---------------------------------------------------------
    def _periodic_noise(self, size: int, sigma: float) -> np.ndarray:
        """Gaussian-blurred white noise that tiles seamlessly (blurred in the Fourier domain)."""
        noise = self.rng.normal(0.0, 1.0, (size, size))
        frequency = np.fft.fftfreq(size)
        f2 = frequency[:, None] ** 2 + frequency[None, :] ** 2
        blurred = np.real(np.fft.ifft2(np.fft.fft2(noise) * np.exp(-2 * (np.pi * sigma) ** 2 * f2)))
        return (blurred / (blurred.std() + 1e-12)).astype(np.float32)

    def _make_table_texture(self) -> np.ndarray:
        size = TABLE_TEXTURE_SIZE
        grain = self._periodic_noise(size, 1.2)
        blotches = self._periodic_noise(size, 24.0)
        rows = np.arange(size, dtype=np.float32)[:, None]
        rings = 28  # a whole number of wood rings per tile keeps the tile seamless
        stripes = np.sin(2 * np.pi * (rows * rings / size + 0.35 * blotches))
        shade = 1.0 + 0.05 * stripes + 0.04 * blotches + 0.035 * grain
        base = np.array([112.0, 140.0, 165.0], dtype=np.float32)  # BGR of a light, warm wood
        return (shade[..., None] * base).astype(np.float32)

    def _table_colors(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        # centred on the texture so that its wrap-around seams fall outside the usual view
        map_x = (x / TABLE_TEXEL + TABLE_TEXTURE_SIZE / 2).astype(np.float32)
        map_y = (y / TABLE_TEXEL + TABLE_TEXTURE_SIZE / 2).astype(np.float32)
        return cv2.remap(self._table_texture, map_x, map_y, cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_WRAP)

    @staticmethod
    def _inside(obj: SceneObject, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        dx, dy = x - obj.x, y - obj.y
        if obj.shape == "disc":
            return dx * dx + dy * dy <= obj.radius * obj.radius
        if obj.shape == "square":
            c, s = np.cos(np.radians(obj.angle)), np.sin(np.radians(obj.angle))
            return (np.abs(c * dx + s * dy) <= obj.radius) & (np.abs(-s * dx + c * dy) <= obj.radius)
        raise ValueError(f"unknown shape {obj.shape!r}; use 'disc' or 'square'")

    def _paint_object(self, canvas: np.ndarray, model: CameraModel, obj: SceneObject) -> None:
        r = obj.radius * 1.5  # covers a turned square's corners
        box = np.array([[obj.x + dx, obj.y + dy, z] for dx in (-r, r) for dy in (-r, r)
                        for z in (0.0, obj.height)])
        x0, y0, x1, y1 = self._pixel_box(model, box)
        if x1 <= x0 or y1 <= y0:
            return
        rays = self._rays[y0:y1, x0:x1]
        region = canvas[y0:y1, x0:x1]
        color = np.array(obj.color_bgr(), dtype=np.float32)
        if obj.height > 0:
            # the side wall is what the ray crosses below the top face
            side = np.zeros(rays.shape[:2], dtype=bool)
            for z in np.linspace(0.0, obj.height, max(4, int(obj.height)) + 1)[:-1]:
                x, y, valid = self._hit_plane(rays, *self._table_pose(model, z))
                side |= valid & self._inside(obj, x, y)
            side_color = (np.array(obj.side_bgr, dtype=np.float32) if obj.side_bgr is not None
                          else color * SIDE_SHADE)
            region[side] = side_color
        x, y, valid = self._hit_plane(rays, *self._table_pose(model, obj.height))
        top = valid & self._inside(obj, x, y)
        # a faint surface texture keeps the top from being a perfectly flat colour
        texture = 1.0 + 0.03 * np.sin(0.9 * x) * np.sin(1.1 * y)
        region[top] = texture[top][:, None] * color

    def _finish(self, canvas: np.ndarray, lighting: bool, noise: float, specks: int) -> np.ndarray:
        """Downsample the super-sampled canvas and add light, blur, noise and specks."""
        width, height = self.model.image_size
        image = cv2.resize(canvas, (width, height), interpolation=cv2.INTER_AREA)
        if lighting:
            angle = self.rng.uniform(0, 2 * np.pi)
            u = (np.arange(width, dtype=np.float32) - width / 2) / width
            v = (np.arange(height, dtype=np.float32) - height / 2) / width
            uu, vv = np.meshgrid(u, v)
            gain = (self.rng.uniform(0.85, 1.1) + 0.25 * (np.cos(angle) * uu + np.sin(angle) * vv)
                    - 0.35 * (uu * uu + vv * vv))
            image *= gain[..., None]
        image = cv2.GaussianBlur(image, (0, 0), 0.6)
        if noise > 0:
            image += self.rng.normal(0.0, noise, image.shape).astype(np.float32)
        frame = np.clip(image, 0, 255).astype(np.uint8)
        palette = [c.swatch_bgr() for c in NAMED_COLORS.values()]
        for _ in range(specks):
            centre = (int(self.rng.integers(0, width)), int(self.rng.integers(0, height)))
            color = palette[int(self.rng.integers(0, len(palette)))]
            cv2.circle(frame, centre, int(self.rng.integers(0, 2)), color, -1)
        return frame

    # -- public -----------------------------------------------------------
    def render(self, objects: Sequence[SceneObject] = (), board: Optional[Board] = None,
               board_yaw: float = 0.0, camera: Optional[CameraModel] = None,
               noise: float = 2.0, specks: int = 40, lighting: bool = True):
        """A frame of the table seen by ``camera`` (default: this camera's model).

        ``board`` lays a chessboard on the table whose first inner corner is at
        the world origin; ``board_yaw=180`` turns it about its centre, which
        moves the black corner square to the opposite end.
        """
        model = camera or self.model
        if not model.has_pose:
            raise ValueError("the camera model has no table pose")
        x, y, valid, canvas = self._table_view(model)
        truth = GroundTruth(camera=model)
        if board is not None:
            local_x, local_y, turn = self._board_on_table(board, board_yaw)
            lx, ly = local_x(x, y), local_y(x, y)
            grey, on_paper = board_reflectance(board, lx, ly)
            paper = on_paper & valid
            canvas[paper] = grey[paper][:, None]
            corners = board.world_corners().astype(np.float64) @ turn[:3, :3].T + turn[:3, 3]
            truth.board_corners = model.project(corners)
            truth.board_rotation = model.rotation @ turn[:3, :3]
            truth.board_translation = model.rotation @ turn[:3, 3] + model.translation
        centre = model.camera_center()
        ordered = sorted(objects, key=lambda o: -np.hypot(o.x - centre[0], o.y - centre[1]))
        for obj in ordered:
            self._paint_object(canvas, model, obj)
        for obj in objects:
            pixel = model.project(np.array([[obj.x, obj.y, obj.height]]))[0]
            truth.objects.append({"color": obj.color, "world": [obj.x, obj.y, obj.height],
                                  "pixel": [float(pixel[0]), float(pixel[1])]})
        return self._finish(canvas, lighting, noise, specks), truth

    def _table_view(self, model: CameraModel):
        """Table coordinates and colours of every sub-pixel; reused while the pose stays put."""
        key = (model.rotation.tobytes(), model.translation.tobytes())
        if self._table_cache is None or self._table_cache[0] != key:
            x, y, valid = self._hit_plane(self._rays, *self._table_pose(model))
            colours = self._table_colors(x, y)
            colours[~valid] = 0
            self._table_cache = (key, x, y, valid, colours)
        _, x, y, valid, colours = self._table_cache
        return x, y, valid, colours.copy()

    @staticmethod
    def _board_on_table(board: Board, yaw_deg: float):
        """Board-local coordinate functions of world (x, y) and the board -> world transform."""
        cx = (board.rows - 1) * board.square / 2.0
        cy = (board.columns - 1) * board.square / 2.0
        c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
        turn = np.eye(4)
        turn[:2, :2] = [[c, -s], [s, c]]
        turn[:2, 3] = [cx - c * cx + s * cy, cy - s * cx - c * cy]

        def local_x(x, y):
            return c * (x - turn[0, 3]) + s * (y - turn[1, 3])

        def local_y(x, y):
            return -s * (x - turn[0, 3]) + c * (y - turn[1, 3])
        return local_x, local_y, turn

    def render_board_view(self, board: Board, rotation: np.ndarray, translation: np.ndarray,
                          noise: float = 2.0):
        """A free-floating board with pose (R, t) (board -> camera) in front of a blurred background."""
        width, height = self.model.image_size
        s = self.supersample
        background = self.rng.uniform(60, 170, (height // 16 + 2, width // 16 + 2, 3)).astype(np.float32)
        canvas = cv2.resize(background, (width * s, height * s), interpolation=cv2.INTER_CUBIC)
        x, y, valid = self._hit_plane(self._rays, np.asarray(rotation, float), np.asarray(translation, float))
        grey, on_paper = board_reflectance(board, x, y)
        paper = on_paper & valid
        canvas[paper] = grey[paper][:, None]
        model = self.model.with_pose(rotation, translation)
        truth = GroundTruth(camera=self.model, board_corners=model.project(board.world_corners()),
                            board_rotation=np.asarray(rotation, float),
                            board_translation=np.asarray(translation, float))
        return self._finish(canvas, lighting=True, noise=noise, specks=0), truth

    def random_board_pose(self, board: Board, rng: Optional[np.random.Generator] = None):
        """A random, fully visible pose (board -> camera) of a board held in front of the camera."""
        return random_board_pose(self.model, board, rng or self.rng)

    def board_views(self, board: Board, count: int, seed: int = 0, noise: float = 2.0) -> Iterator:
        """``count`` rendered (frame, truth) views of a free-floating board at random poses."""
        rng = np.random.default_rng(seed)
        for _ in range(count):
            rotation, translation = self.random_board_pose(board, rng)
            yield self.render_board_view(board, rotation, translation, noise=noise)


def visible_pixel(model: CameraModel, x: float, y: float, z: float = 0.0, margin: float = 30.0) -> bool:
    """True when world (x, y, z) projects at least ``margin`` px inside the image."""
    width, height = model.image_size
    u, v = model.project(np.array([[x, y, z]]))[0]
    return margin <= u <= width - margin and margin <= v <= height - margin


def random_objects(model: CameraModel, colors: Sequence[str], rng: np.random.Generator,
                   reach: float = 180.0, radius: Tuple[float, float] = (10.0, 18.0),
                   keep_out: Optional[Tuple[float, float, float, float]] = None,
                   attempts: int = 500) -> List[SceneObject]:
    """One token per colour at random visible, non-overlapping spots within ``reach`` of the origin.

    ``keep_out`` = (x0, y0, x1, y1) is a world rectangle to avoid (e.g. a board).
    """
    placed: List[SceneObject] = []
    for color in colors:
        for _ in range(attempts):
            size = rng.uniform(*radius)
            distance = reach * np.sqrt(rng.uniform(0, 1))
            angle = rng.uniform(0, 2 * np.pi)
            x, y = distance * np.cos(angle), distance * np.sin(angle)
            if keep_out and keep_out[0] - size <= x <= keep_out[2] + size \
                    and keep_out[1] - size <= y <= keep_out[3] + size:
                continue
            if any(np.hypot(x - o.x, y - o.y) < size + o.radius + 8 for o in placed):
                continue
            if not visible_pixel(model, x, y, margin=40.0):
                continue
            placed.append(SceneObject(color, float(x), float(y), float(size),
                                      shape="disc" if rng.uniform() < 0.6 else "square",
                                      angle=float(rng.uniform(0, 90))))
            break
        else:
            raise RuntimeError(f"could not place a {color} object in view and within reach")
    return placed


def random_board_pose(model: CameraModel, board: Board, rng: np.random.Generator,
                      margin: float = 25.0, attempts: int = 200):
    """A random pose (board -> camera) of a hand-held board that ``model`` sees whole.

    Tilts up to 40 deg, any spin, 400-800 mm away, anywhere in the image: a
    set of views also covers the image's edges and corners, where the lens
    distortion is strongest.
    """
    width, height = model.image_size
    square = board.square
    outline = np.array([[x, y, 0.0] for x in (-square, board.rows * square)
                        for y in (-square, board.columns * square)])
    centre = np.array([(board.rows - 1) * square / 2, (board.columns - 1) * square / 2, 0.0])
    image_centre = np.array([width / 2.0, height / 2.0])
    for _ in range(attempts):
        tilt = np.radians(rng.uniform(-40, 40, 2))
        spin = np.radians(rng.uniform(-180, 180))
        rotation = (cv2.Rodrigues(np.array([tilt[0], tilt[1], 0.0]))[0]
                    @ cv2.Rodrigues(np.array([0.0, 0.0, spin]))[0])
        distance = rng.uniform(400, 800)
        aim = np.array([rng.uniform(0, 1) * width, rng.uniform(0, 1) * height])
        # slide the board from the aimed spot towards the middle until it is all in view,
        # so that the views reach the image's edges and corners like a careful user's do
        for _ in range(20):
            ray = undistort_normalized(aim.reshape(1, 2), model.matrix, model.distortion)[0]
            translation = np.array([ray[0], ray[1], 1.0]) * distance - rotation @ centre
            pixels = model.with_pose(rotation, translation).project(outline)
            if ((pixels[:, 0] > margin).all() and (pixels[:, 0] < width - margin).all()
                    and (pixels[:, 1] > margin).all() and (pixels[:, 1] < height - margin).all()):
                return rotation, translation
            aim = image_centre + 0.9 * (aim - image_centre)
    raise RuntimeError("no visible board pose found; is the board larger than the view?")


GRASP_REACH_MM = 8.0      # a closing gripper takes a token whose rim is at most this far from the tip
CARRY_REACH_MM = 15.0     # a carry told by a command takes the token whose centre is this near its start
GRASP_HEIGHT_MM = 40.0    # and only with the tip at most this high above the table


class ArmScene:
    """Tokens on the table that a simulated arm moves: the scene of ``huepick serve --demo``.

    ``follow`` is given the servo pulses the firmware reports; the gripper's angle and
    the tip's position come from them through the servo calibration and forward
    kinematics (``arm.py``). A token under the tip when the gripper closes goes with
    it (and is not on the table meanwhile); it lies where the gripper opens again.
    Where no arm is followed (``run --sort`` on the synthetic camera), the command that
    made the arm move a token says so with ``carry``: what a real camera would see happen.
    ``version`` counts the changes, so a camera renders again only when it grows.
    """

    def __init__(self, objects: Sequence[SceneObject]):
        self.objects: List[SceneObject] = list(objects)
        self.carried: Optional[SceneObject] = None
        self.version = 0
        self._closed = False

    def on_table(self) -> List[SceneObject]:
        return [obj for obj in self.objects if obj is not self.carried]

    def follow(self, settings: dict, pulses: Sequence[float]) -> bool:
        """Update the scene from one set of pulses (servo order); True when it changed."""
        angles = {servo: arm.pulse_to_angle(pulse, settings, servo)
                  for servo, pulse in zip(arm.SERVOS, pulses)}
        tip = arm.tip_position(settings, angles)
        closed = (abs(angles["grip"] - settings["grip_closed"])
                  < abs(angles["grip"] - settings["grip_open"]))
        changed = False
        if closed and not self._closed and self.carried is None and tip[2] <= GRASP_HEIGHT_MM:
            near = [obj for obj in self.objects
                    if np.hypot(obj.x - tip[0], obj.y - tip[1]) <= obj.radius + GRASP_REACH_MM]
            if near:
                self.carried = min(near, key=lambda obj: np.hypot(obj.x - tip[0], obj.y - tip[1]))
                changed = True
        elif not closed and self._closed and self.carried is not None:
            self.carried.x, self.carried.y = float(tip[0]), float(tip[1])
            self.carried = None
            changed = True
        self._closed = closed
        if changed:
            self.version += 1
        return changed

    def carry(self, start: Sequence[float], end: Sequence[float]) -> bool:
        """The token under ``start`` now lies at ``end``; True when there was one to carry."""
        near = [obj for obj in self.on_table() if np.hypot(obj.x - start[0], obj.y - start[1]) <= CARRY_REACH_MM]
        if not near:
            return False
        token = min(near, key=lambda obj: np.hypot(obj.x - start[0], obj.y - start[1]))
        token.x, token.y = float(end[0]), float(end[1])
        self.version += 1
        return True


class SceneFeed:
    """The synthetic camera looking at an ``ArmScene``: rendered again only when the scene changes.

    ``show`` stands in for the user of the calibration wizard: "views" holds a chessboard
    up in front of the camera (at a new random pose after every ``show("views")``),
    "table" lays it flat on the cleared table, "scene" puts the tokens back instead.
    """

    def __init__(self, camera: SyntheticCamera, scene: ArmScene, board: Optional[Board] = None, seed: int = 0):
        self.camera = camera
        self.scene = scene
        self.board = board or Board()
        self.showing = "scene"
        self._rng = np.random.default_rng(seed)
        self._pose = None
        self._rendered = None
        self._frame: Optional[np.ndarray] = None
        self.truth: Optional[GroundTruth] = None   # of the latest frame read

    def show(self, what: str) -> None:
        if what not in ("scene", "views", "table"):
            raise ValueError(f"the demo camera shows 'scene', 'views' or 'table', not {what!r}")
        if what == "views":
            self._pose = self.camera.random_board_pose(self.board, self._rng)
            self._rendered = None
        self.showing = what  # last: the camera thread may read the pose as soon as this changes

    def read(self) -> np.ndarray:
        key = (self.showing, self.scene.version)
        if self._rendered != key:
            self._rendered = key
            if self.showing == "views":
                self._frame, self.truth = self.camera.render_board_view(self.board, *self._pose)
            else:
                # the user clears the table to lay the board down, and puts the tokens back after
                table = self.showing == "table"
                self._frame, self.truth = self.camera.render([] if table else self.scene.on_table(),
                                                             board=self.board if table else None)
        return self._frame
