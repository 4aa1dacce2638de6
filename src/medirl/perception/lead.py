"""The lead vehicle: the nearest vehicle standing in the ego lane (paper Sec. 3.1, ``M``)."""

from __future__ import annotations

import numpy as np

from medirl.perception.depth import box_nearness
from medirl.perception.detections import VEHICLE_CLASSES, Detections
from medirl.perception.lanes import LaneEstimate


def select_lead_vehicle(
    detections: Detections,
    estimate: LaneEstimate,
    shape: tuple[int, int],
    min_score: float = 0.0,
    margin: float = 0.0,
) -> int | None:
    """Index into ``detections`` of the lead vehicle, or None.

    A vehicle (``VEHICLE_CLASSES``, score >= ``min_score``) is in the ego lane when its box's
    bottom centre ``((x0 + x1)/2, y1)``, where it touches the road, lies between the lane's
    boundaries below the horizon (widened by ``margin`` lane widths per side). Among those the
    nearest wins: the largest flat-road nearness, i.e. the lowest box bottom. ``shape``
    ``(H, W)`` is the frame the boxes are in; it is rescaled to the estimate's frame.
    """
    if len(detections) == 0:
        return None
    h, w = int(shape[0]), int(shape[1])
    sx, sy = estimate.width / w, estimate.height / h
    b = detections.boxes.astype(np.float64)
    cx = (b[:, 0] + b[:, 2]) / 2.0 * sx
    by = b[:, 3] * sy
    is_vehicle = np.array([lab in VEHICLE_CLASSES for lab in detections.labels])
    ok = is_vehicle & (detections.scores >= min_score) & estimate.contains(cx, by, margin=margin)
    if not ok.any():
        return None
    near = box_nearness(np.column_stack([cx, by, cx, by]), estimate.horizon_y, estimate.height)
    near = np.where(ok, near, -np.inf)
    return int(np.argmax(near))
