"""Planar body pose (position and heading) and the frame changes behaviours need."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose:
    """Body pose in the world: origin (m) and yaw (rad); the body is kept level."""

    x: float
    y: float
    z: float
    yaw: float = 0.0

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y])

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    def rotation(self) -> np.ndarray:
        """3 x 3 rotation body -> world (about z)."""
        return self._frame[0].copy()

    @functools.cached_property
    def _frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rotation, its transpose, position), made once per pose (a pose is immutable and
        every tick changes frames with it several times)."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return rot, rot.T.copy(), np.array([self.x, self.y, self.z])

    def to_world(self, p_body: np.ndarray) -> np.ndarray:
        """Points (... x 3) from the body frame to the world."""
        _, rot_t, position = self._frame
        return np.asarray(p_body) @ rot_t + position

    def to_body(self, p_world: np.ndarray) -> np.ndarray:
        """Points (... x 3) from the world to the body frame."""
        rot, _, position = self._frame
        return (np.asarray(p_world) - position) @ rot

    def with_xy(self, xy: np.ndarray) -> Pose:
        return Pose(float(xy[0]), float(xy[1]), self.z, self.yaw)
