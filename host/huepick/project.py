"""Pixels -> table coordinates (paper, eq. 15-19).

    projector = TableProjector(load_model("camera.yaml", need_pose=True))
    x, y = projector.pixel_to_world(u, v)            # object on the table
    x, y = projector.pixel_to_world(u, v, height=30)  # top face 30 mm above it

A point on the plane z = h satisfies ``s m' = A [r1 r2 (h r3 + t)] (X, Y, 1)^T``
(eq. 16 with the plane lifted by h). The pixel is first undistorted into the
ideal pinhole pixel m'; then e = (A [r1 r2 h r3 + t])^-1 m' and, since the
scale s is the point's depth, X = e1 / e3, Y = e2 / e3 with e3 = 1 / s > 0 for
a point in front of the camera (eq. 18-19). Pixels outside the calibrated
image, and rays that meet the plane behind the camera, are refused.
"""

from __future__ import annotations

from typing import Dict, Tuple

import cv2
import numpy as np

from .camera import CameraModel, undistort_normalized
from .detect import CENTER_CENTROID


class ProjectionError(ValueError):
    """A pixel that has no trustworthy table position."""


class TableProjector:
    """Maps pixels of one calibrated camera onto horizontal planes of the world frame."""

    def __init__(self, model: CameraModel):
        if not model.has_pose:
            raise ProjectionError("the camera model has no table pose: run `huepick locate-table` first")
        self.model = model
        self._inverse_by_height: Dict[float, np.ndarray] = {}

    def plane_homography(self, height: float = 0.0) -> np.ndarray:
        """A [r1 r2 h*r3 + t]: world (X, Y, 1) on the plane z = h -> ideal pixel (eq. 16)."""
        r = self.model.rotation
        columns = np.column_stack([r[:, 0], r[:, 1], height * r[:, 2] + self.model.translation])
        return self.model.matrix @ columns

    def _inverse(self, height: float) -> np.ndarray:
        key = float(height)
        if key not in self._inverse_by_height:
            self._inverse_by_height[key] = np.linalg.inv(self.plane_homography(key))
        return self._inverse_by_height[key]

    def inside_image(self, pixels: np.ndarray) -> np.ndarray:
        width, height = self.model.image_size
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        return ((pixels[:, 0] >= -0.5) & (pixels[:, 0] <= width - 0.5)
                & (pixels[:, 1] >= -0.5) & (pixels[:, 1] <= height - 0.5))

    def pixels_to_world(self, pixels: np.ndarray, height: float = 0.0) -> Tuple[np.ndarray, np.ndarray]:
        """World (N, 2) mm on the plane z = ``height`` and a mask of the pixels that are valid.

        Refused pixels (outside the image, or rays meeting the plane behind the
        camera) get NaN and ``False`` in the mask.
        """
        pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        normalized = undistort_normalized(pixels, self.model.matrix, self.model.distortion)
        ideal = np.column_stack([normalized, np.ones(len(normalized))]) @ self.model.matrix.T
        e = ideal @ self._inverse(height).T
        valid = self.inside_image(pixels) & (e[:, 2] > 1e-12)
        with np.errstate(divide="ignore", invalid="ignore"):
            world = e[:, :2] / e[:, 2:3]
        world[~valid] = np.nan
        return world, valid

    def pixel_to_world(self, u: float, v: float, height: float = 0.0) -> Tuple[float, float]:
        """World (X, Y) mm of pixel (u, v) on the plane z = ``height``; raises ProjectionError."""
        if not self.inside_image(np.array([[u, v]]))[0]:
            width, image_height = self.model.image_size
            raise ProjectionError(f"pixel ({u:.1f}, {v:.1f}) is outside the calibrated "
                                  f"{width}x{image_height} image")
        world, valid = self.pixels_to_world(np.array([[u, v]]), height)
        if not valid[0]:
            raise ProjectionError(f"pixel ({u:.1f}, {v:.1f}) looks above the horizon: its ray meets "
                                  f"the plane z = {height:g} mm behind the camera")
        return float(world[0, 0]), float(world[0, 1])

    def contour_centroid(self, contour: np.ndarray, height: float = 0.0) -> Tuple[float, float]:
        """Centroid on the plane z = ``height`` of an object outline given in pixels.

        The outline is projected onto the plane point by point and its centroid
        taken there. Perspective and lens distortion move the centroid of the
        image of a shape away from the image of its centroid (by ~0.2 mm for a
        30 mm token here); the centroid of the projected outline has no such
        bias for flat objects.
        """
        points = np.asarray(contour, dtype=np.float64).reshape(-1, 2)
        world, valid = self.pixels_to_world(points, height)
        if not valid.all():
            raise ProjectionError("the object's outline reaches past the table's horizon or the image")
        moments = cv2.moments(world.astype(np.float32).reshape(-1, 1, 2))
        if len(points) < 3 or moments["m00"] <= 0:
            raise ProjectionError("the object's outline encloses no area")
        return moments["m10"] / moments["m00"], moments["m01"] / moments["m00"]

    def locate(self, detection, height: float = 0.0, top_only: bool = False) -> Tuple[float, float]:
        """World (X, Y) of a ``detect.Detection`` of an object ``height`` mm tall.

        * Flat objects (``height`` 0), and objects whose colour covers only
          their top face (``top_only``): the outline is projected onto the
          plane z = ``height`` and its centroid taken there (``contour_centroid``).
        * Solid objects coloured all over: the mask holds the top and the
          visible sides, whose image centroid lies close to the image of the
          object's middle, so that pixel is projected onto z = ``height`` / 2.
          (Projecting such an outline onto its top plane is off by ~6 mm for
          a 20 mm tall cylinder here; mid-height gives ~0.3 mm.)

        With the paper's bounding-box centre the box centre pixel is projected
        onto the same plane.
        """
        if not detection.found:
            raise ProjectionError(f"{detection.color} was not found: {detection.reason}")
        flat = height == 0 or top_only
        plane = height if flat else height / 2.0
        if flat and detection.center == CENTER_CENTROID and detection.contour is not None \
                and len(detection.contour) >= 3:
            try:
                return self.contour_centroid(detection.contour, plane)
            except ProjectionError:
                pass  # a degenerate outline: its centre pixel is still meaningful
        return self.pixel_to_world(*detection.pixel, plane)

    def world_to_pixel(self, x: float, y: float, z: float = 0.0) -> Tuple[float, float]:
        """The (distorted) pixel where world (x, y, z) appears."""
        u, v = self.model.project(np.array([[x, y, z]]))[0]
        return float(u), float(v)
