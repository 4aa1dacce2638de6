"""Road frames drawn with OpenCV whose geometry is known exactly (helpers for the scene-geometry tests).

A straight flat road in perspective: every marking is a line through the vanishing point
``(vp_x, horizon)``; at the bottom row a lane is ``lane_px`` pixels wide. The ego camera is
at lateral position ``p`` (lane widths, 0 = centre of lane 0, positive = right), so the
boundary between lanes ``j - 1`` and ``j`` meets the bottom at ``W/2 + (j - 0.5 - p) lane_px``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

H, W = 144, 256


@dataclass
class Car:
    lane: int  # lane index (0 = the lane whose centre is p = 0)
    nearness: float  # (y1 - horizon) / (H - horizon) of its box bottom
    lit: bool = False
    colour: tuple[int, int, int] = (40, 60, 150)


@dataclass
class Scene:
    p: float = 0.0
    horizon: float = 60.0
    vp_x: float = W / 2
    lane_px: float = 150.0
    cars: tuple[Car, ...] = ()

    def boundary_x(self, j: int, y: float | np.ndarray) -> np.ndarray:
        """Column of the boundary between lanes ``j - 1`` and ``j`` at row ``y``."""
        xb = W / 2 + (j - 0.5 - self.p) * self.lane_px
        t = (np.asarray(y, dtype=np.float64) - self.horizon) / (H - self.horizon)
        return self.vp_x + t * (xb - self.vp_x)

    def ego_boundaries(self) -> tuple[int, int]:
        """Indices ``j`` of the ego lane's left and right boundaries."""
        lane = int(np.floor(self.p + 0.5))
        return lane, lane + 1

    def car_box(self, car: Car) -> np.ndarray:
        y1 = self.horizon + car.nearness * (H - self.horizon)
        scale = car.nearness * self.lane_px
        cx = (self.boundary_x(car.lane, y1) + self.boundary_x(car.lane + 1, y1)) / 2
        half, height = 0.3 * scale, 0.45 * scale
        return np.array([cx - half, y1 - height, cx + half, y1], dtype=np.float32)


def draw(scene: Scene, rng: np.random.Generator | None = None, noise: float = 0.0) -> np.ndarray:
    """``[H, W, 3]`` uint8 RGB frame of ``scene``."""
    img = np.zeros((H, W, 3), np.uint8)
    img[: int(scene.horizon)] = (150, 180, 220)  # sky
    img[int(scene.horizon):] = (70, 110, 60)  # grass
    far_l, far_r = scene.boundary_x(-2, H), scene.boundary_x(4, H)
    road = np.array([[scene.vp_x, scene.horizon], [far_l, H], [far_r, H]], np.float64)
    cv2.fillPoly(img, [np.round(road * 16).astype(np.int32)], (90, 90, 95), cv2.LINE_AA, shift=4)
    for j in range(-2, 5):
        outer = j in (-2, 4)
        top = scene.horizon + 4
        ys = np.linspace(top, H + 10, 2 if outer else 16)
        for k in range(len(ys) - 1):
            if not outer and k % 2:
                continue  # dashed inner markings
            p0 = (scene.boundary_x(j, ys[k]), ys[k])
            p1 = (scene.boundary_x(j, ys[k + 1]), ys[k + 1])
            thick = max(1, round(1 + 2 * (ys[k] - scene.horizon) / (H - scene.horizon)))
            cv2.line(img, (round(p0[0] * 16), round(p0[1] * 16)), (round(p1[0] * 16), round(p1[1] * 16)),
                     (235, 235, 235), thick, cv2.LINE_AA, shift=4)
    for car in sorted(scene.cars, key=lambda c: c.nearness):
        x0, y0, x1, y1 = scene.car_box(car)
        cv2.rectangle(img, (round(x0), round(y0)), (round(x1) - 1, round(y1) - 1), car.colour, -1)
        bw, bh = x1 - x0, y1 - y0
        light = (255, 40, 40) if car.lit else (120, 25, 25)
        for lx in (x0 + 0.08 * bw, x1 - 0.28 * bw):
            cv2.rectangle(img, (round(lx), round(y0 + 0.45 * bh)), (round(lx + 0.2 * bw), round(y0 + 0.6 * bh)), light, -1)
    if noise > 0:
        assert rng is not None
        img = np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)
    return img
