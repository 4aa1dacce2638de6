"""Lit brake lights of the lead vehicle (paper Sec. 3.1, ``U``) and their onset times.

Inside the lead vehicle's box (model-input pixels):

1. 3x3 median blur, then HSV with OpenCV's ranges (hue 0-179, S and V 0-255).
2. Red pixels: hue <= 10 or hue >= 160, with S >= 100 and V >= 100.
3. Anomalous brightness against the vehicle's running brightness: each vehicle (by track
   id; untracked boxes share one slot) keeps an exponential running mean ``mu`` and
   variance ``sigma^2`` of the V values in its box (rate ``running_rate``), updated every
   frame with the pixels not found lit (so a long braking does not become the norm).
   A red pixel is lit when ``V > mu + k sigma`` (``k = anomaly_k``), with ``mu, sigma``
   from the frames before this one (this frame's own box on a vehicle's first frame).
4. The vehicle's lights are on when the lit pixels cover at least
   ``max(min_pixels, min_area * box area)`` pixels.
5. Onset: on in this frame and off in the last frame this vehicle was seen. A vehicle whose
   first frame is already lit has no onset (nothing says when it started braking).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from medirl.perception.config import BrakeLightConfig
from medirl.perception.detections import Detections


@dataclass
class BrakeLightResult:
    """``mask [H, W]`` bool lit pixels; ``lit`` the lead's lights are on; ``onset`` they just
    switched on; ``lit_boxes [K, 4]`` the boxes whose lights are on; ``frame`` the frame index
    in the video (0-based count of :meth:`BrakeLightDetector.update` calls)."""

    mask: np.ndarray
    lit: bool
    onset: bool
    lit_boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.float32))
    frame: int = 0


@dataclass
class _Track:
    mean: float
    var: float
    lit: bool


def red_mask(hsv: np.ndarray, config: BrakeLightConfig) -> np.ndarray:
    """``[h, w]`` bool: red, saturated and bright pixels of an OpenCV HSV image."""
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    red_hue = (hue <= config.red_hue_low) | (hue >= config.red_hue_high)
    return red_hue & (sat >= config.min_saturation) & (val >= config.min_value)


class BrakeLightDetector:
    """Stateful per video: :meth:`update` once per frame in order, :meth:`reset` between videos."""

    def __init__(self, config: BrakeLightConfig | None = None) -> None:
        self.config = config or BrakeLightConfig()
        self.reset()

    def reset(self) -> None:
        self._tracks: dict[int, _Track] = {}
        self._frame = 0
        #: frame indices at which a lead vehicle's brake lights switched on
        self.onsets: list[int] = []

    def update(self, frame_rgb: np.ndarray, detections: Detections, lead_index: int | None) -> BrakeLightResult:
        """Brake lights of ``detections[lead_index]`` in ``frame_rgb [H, W, 3]`` uint8 RGB."""
        frame = np.asarray(frame_rgb)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"BrakeLightDetector.update: expected [H, W, 3] uint8 RGB, got {frame.shape} {frame.dtype}")
        h, w = frame.shape[:2]
        index = self._frame
        self._frame += 1
        mask = np.zeros((h, w), dtype=bool)
        if lead_index is None:
            return BrakeLightResult(mask, False, False, frame=index)
        if not 0 <= lead_index < len(detections):
            raise IndexError(f"BrakeLightDetector.update: lead_index {lead_index} out of range for {len(detections)} detections")
        box = detections.boxes[lead_index]
        key = int(detections.track_ids[lead_index])
        x0, y0 = int(np.clip(np.floor(box[0]), 0, w)), int(np.clip(np.floor(box[1]), 0, h))
        x1, y1 = int(np.clip(np.ceil(box[2]), 0, w)), int(np.clip(np.ceil(box[3]), 0, h))
        if x1 - x0 < 3 or y1 - y0 < 3:
            return BrakeLightResult(mask, False, False, frame=index)

        cfg = self.config
        crop = cv2.medianBlur(np.ascontiguousarray(frame[y0:y1, x0:x1]), 3)
        hsv = cv2.cvtColor(crop, cv2.COLOR_RGB2HSV)
        val = hsv[..., 2].astype(np.float32)
        track = self._tracks.get(key)
        if track is None:
            mean, var = float(val.mean()), float(val.var())
        else:
            mean, var = track.mean, track.var
        lit_px = red_mask(hsv, cfg) & (val > mean + cfg.anomaly_k * np.sqrt(var))
        area = (x1 - x0) * (y1 - y0)
        lit = bool(lit_px.sum() >= max(cfg.min_pixels, cfg.min_area * area))
        onset = lit and track is not None and not track.lit

        rest = val[~lit_px] if (~lit_px).any() else val.reshape(-1)
        f_mean, f_var = float(rest.mean()), float(rest.var())
        if track is None:
            track = _Track(f_mean, f_var, lit)
        else:
            r = cfg.running_rate
            # running variance about the running mean (law of total variance per update)
            new_mean = (1 - r) * track.mean + r * f_mean
            track.var = (1 - r) * (track.var + (track.mean - new_mean) ** 2) + r * (f_var + (f_mean - new_mean) ** 2)
            track.mean = new_mean
        track.lit = lit
        self._tracks[key] = track
        if onset:
            self.onsets.append(index)
        if lit:
            mask[y0:y1, x0:x1] = lit_px
        lit_boxes = box[None].astype(np.float32) if lit else np.zeros((0, 4), np.float32)
        return BrakeLightResult(mask, lit, onset, lit_boxes, frame=index)
