"""The viewer: position, orientation and projection (OpenGL conventions).

Eye space looks down -z with +y up. Clip space is ``P @ V @ [x, y, z, 1]``; NDC is clip / w with
x, y, z in [-1, 1]. Pixel (col, row) has its centre at (col + 0.5, row + 0.5) and row 0 is the
top of the image, so x_pixel = (x_ndc + 1) W / 2 and y_pixel = (1 - y_ndc) H / 2.
"""

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .fields import LENGTH, SceneError, choice, length, number, vector3
from ..vec import unit

MIN_FOV = 1e-3   # degrees: 1 / tan(fov / 2) times a coordinate stays finite
POLE = 1.0       # degrees: an orbit's pitch stops this far from up and -up, where the frame turns over


@dataclass(kw_only=True)
class Camera:
    """A pinhole (perspective) or parallel (orthographic) camera.

    ``fov`` is the vertical field of view in degrees (at least MIN_FOV); ``ortho_height`` the
    visible height in scene units for ``projection = "orthographic"``. ``near`` and ``far`` bound
    eye-space depth. Positions and lengths are at most ``fields.LENGTH`` in size, and
    ``look_at`` differs from ``position`` by at least 1 / LENGTH in some coordinate, so that
    the view direction can be computed.

    Scene file::

        [camera]
        position = [0, 0, 6]
        look_at = [0, 0, 0]
        up = [0, 1, 0]
        fov = 30
    """

    position: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 6.0]))
    look_at: np.ndarray = field(default_factory=lambda: np.zeros(3))
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    fov: float = 30.0
    projection: str = "perspective"
    ortho_height: float = 2.0
    near: float = 0.01
    far: float = 1000.0

    def __post_init__(self):
        self.position = vector3(self.position, "position")
        self.look_at = vector3(self.look_at, "look_at")
        self.up = vector3(self.up, "up", nonzero=True)
        self.fov = number(self.fov, "fov", MIN_FOV, 179.0)
        self.projection = choice(self.projection, "projection", ("perspective", "orthographic"))
        self.ortho_height = length(self.ortho_height, "ortho_height")
        self.near = length(self.near, "near")
        self.far = number(self.far, "far", self.near, LENGTH, low_open=True)
        forward = self.look_at - self.position
        if not np.any(forward):
            raise SceneError("must differ from camera.position (the camera has no direction)", "look_at")
        if np.max(np.abs(forward)) < 1 / LENGTH:
            raise SceneError(f"must differ from camera.position by at least {1 / LENGTH:g} in some coordinate "
                             "(the view direction cannot be computed)", "look_at")
        if np.linalg.norm(np.cross(unit(forward), unit(self.up))) <= 1e-12:
            raise SceneError("must not be parallel to the viewing direction", "up")

    @property
    def orthographic(self):
        return self.projection == "orthographic"

    def basis(self):
        """(right, up, forward): the orthonormal camera frame in world space, forward = -z_eye."""
        forward = unit(self.look_at - self.position)
        right = unit(np.cross(forward, self.up))
        return right, np.cross(right, forward), forward

    def orbit(self, yaw, pitch=0.0):
        """The camera turned about ``look_at``: ``yaw`` degrees around ``up`` (counter-clockwise
        seen from above), then ``pitch`` degrees around its right axis (positive: up), stopping
        POLE degrees short of ``up`` and ``-up``. The distance to ``look_at`` is kept.

        p' = a + Ry(yaw) Rx(pitch) (p - a), with a = look_at (Rodrigues' rotation)."""
        axis = unit(self.up)
        offset = _rotated(self.position - self.look_at, axis, math.radians(yaw))
        elevation = math.degrees(math.acos(np.clip(np.dot(unit(offset), axis), -1.0, 1.0)))   # from up
        pitch = float(np.clip(pitch, elevation - (180.0 - POLE), elevation - POLE))
        right = unit(np.cross(axis, offset))
        offset = _rotated(offset, right, -math.radians(pitch))
        return dataclasses.replace(self, position=self.look_at + offset)

    def pan(self, dx, dy):
        """The camera and ``look_at`` moved together by dx along its right axis and dy along its
        up axis, in scene units (``view_height`` converts from a fraction of the picture)."""
        right, up, _ = self.basis()
        shift = dx * right + dy * up
        return dataclasses.replace(self, position=self.position + shift, look_at=self.look_at + shift)

    def zoom(self, factor):
        """The view magnified ``factor`` times (> 0): a perspective camera moves to 1 / factor of
        its distance to ``look_at``, an orthographic one shows 1 / factor of its height."""
        if self.orthographic:
            return dataclasses.replace(self, ortho_height=self.ortho_height / factor)
        return dataclasses.replace(self, position=self.look_at + (self.position - self.look_at) / factor)

    def view_height(self):
        """The height in scene units that the picture spans at ``look_at``:
        2 |look_at - position| tan(fov / 2), or ``ortho_height``."""
        if self.orthographic:
            return self.ortho_height
        return 2 * float(np.linalg.norm(self.look_at - self.position)) * math.tan(math.radians(self.fov) / 2)

    def view_matrix(self):
        """(4, 4): world space -> eye space."""
        right, up, forward = self.basis()
        view = np.eye(4)
        view[0, :3], view[1, :3], view[2, :3] = right, up, -forward
        view[:3, 3] = -view[:3, :3] @ self.position
        return view

    def projection_matrix(self, aspect):
        """(4, 4): eye space -> clip space for an image of width / height = ``aspect``."""
        n, f = self.near, self.far
        proj = np.zeros((4, 4))
        if self.orthographic:
            top = self.ortho_height / 2
            proj[0, 0], proj[1, 1] = 1 / top / aspect, 1 / top
            proj[2, 2], proj[2, 3], proj[3, 3] = -2 / (f - n), -(f + n) / (f - n), 1.0
        else:
            cot = 1 / math.tan(math.radians(self.fov) / 2)
            proj[0, 0], proj[1, 1] = cot / aspect, cot
            proj[2, 2], proj[2, 3], proj[3, 2] = -(f + n) / (f - n), -2 * f * n / (f - n), -1.0
        return proj

    def world_to_clip(self, width, height):
        """(4, 4): world space -> clip space for a width x height image."""
        return self.projection_matrix(width / height) @ self.view_matrix()

    def project(self, points, width, height):
        """(P, 3) world points -> (P, 2) pixel coordinates (row 0 at the top) and (P,) eye depth."""
        clip = np.c_[np.asarray(points, float), np.ones(len(points))] @ self.world_to_clip(width, height).T
        ndc = clip[:, :3] / clip[:, 3:]
        pixels = np.c_[(ndc[:, 0] + 1) * width / 2, (1 - ndc[:, 1]) * height / 2]
        return pixels, (np.asarray(points, float) - self.position) @ self.basis()[2]

    def rays(self, width, height, offsets=None):
        """Primary rays through pixel centres: origins and unit directions, (H, W, 3) each.

        ``offsets`` (H, W, 2) in [0, 1) replaces the pixel centre (0.5, 0.5) for jittered samples.
        """
        right, up, forward = self.basis()
        cols, rows = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
        if offsets is None:
            cols, rows = cols + 0.5, rows + 0.5
        else:
            cols, rows = cols + offsets[..., 0], rows + offsets[..., 1]
        x_ndc = 2 * cols / width - 1
        y_ndc = 1 - 2 * rows / height
        aspect = width / height
        if self.orthographic:
            half = self.ortho_height / 2
            origins = (self.position + (x_ndc * half * aspect)[..., None] * right
                       + (y_ndc * half)[..., None] * up)
            return origins, np.broadcast_to(forward, origins.shape).copy()
        tan_half = math.tan(math.radians(self.fov) / 2)
        directions = (forward + (x_ndc * tan_half * aspect)[..., None] * right
                      + (y_ndc * tan_half)[..., None] * up)
        return np.broadcast_to(self.position, directions.shape).copy(), unit(directions)


def _rotated(v, axis, angle):
    """(3,): v turned ``angle`` radians about the unit ``axis`` (right-handed), by Rodrigues'
    formula v cos a + (k x v) sin a + k (k.v)(1 - cos a)."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * np.dot(axis, v) * (1 - c)
