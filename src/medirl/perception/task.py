"""The driving task from the scene (paper Sec. 3.1): ``f_task(c, I_signal)`` and ``I_signal``."""

from __future__ import annotations

from medirl.data.types import TASKS
from medirl.perception.detections import SIGNAL_CLASSES, Detections

LANE_KEEPING = TASKS.index("lane_keeping")
MERGING_IN = TASKS.index("merging_in")
BRAKING = TASKS.index("braking")


def signal_present(detections: Detections, min_score: float = 0.0) -> bool:
    """``I_signal``: a traffic light or stop sign detected with score >= ``min_score``."""
    return any(
        label in SIGNAL_CLASSES and float(score) >= min_score
        for label, score in zip(detections.labels, detections.scores, strict=True)
    )


def f_task(c: int, signal: bool) -> int:
    """Index into :data:`TASKS` of the paper's table.

    | c | I_signal | task |
    | --- | --- | --- |
    | 0 | 0 | lane_keeping |
    | 1 | any | merging_in |
    | 0 | 1 | braking |
    """
    if int(c) not in (0, 1) or int(c) != c:
        raise ValueError(f"f_task: lane-change flag c must be 0 or 1, got {c!r}")
    if c == 1:
        return MERGING_IN
    return BRAKING if signal else LANE_KEEPING
