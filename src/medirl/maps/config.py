"""Configuration of fixation maps and important-frame sampling."""

from __future__ import annotations

from pydantic import Field

from medirl.config.base import StrictModel


class MapsConfig(StrictModel):
    """Fixation maps and the paper's important-frame rule (Sec. 5)."""

    important_kl: float = Field(0.89, ge=0.0, description="a frame is important when KL(frame || video mean) >= this")
    sequence_length: int = Field(6, ge=1, description="training samples are runs of this many consecutive important frames")
