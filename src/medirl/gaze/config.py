"""Configuration of eye-tracking preprocessing."""

from __future__ import annotations

from pydantic import Field

from medirl.config.base import StrictModel


class GazeConfig(StrictModel):
    """Gap filling, outlier rejection and fixation detection."""

    max_gap_fraction: float = Field(0.2, ge=0.0, le=1.0, description="interpolate when at most this fraction of samples is missing")
    outlier_std: float = Field(3.0, gt=0.0, description="values beyond mean +- this many std are abnormal")
    max_abnormal_fraction: float = Field(0.4, ge=0.0, le=1.0, description="exclude sequences with more abnormal values")
    velocity_threshold_deg_s: float = Field(30.0, gt=0.0, description="I-VT saccade threshold in deg/s")
