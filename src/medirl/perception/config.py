"""Configuration of the visual encoder."""

from __future__ import annotations

from pydantic import Field

from medirl.config.base import StrictModel


class PerceptionConfig(StrictModel):
    """Input size, patch grid and backend choice per role."""

    input_height: int = Field(144, ge=16, description="model input height in pixels")
    input_width: int = Field(256, ge=16, description="model input width in pixels")
    grid_rows: int = Field(12, ge=1, description="patch grid rows n")
    grid_cols: int = Field(15, ge=1, description="patch grid cols m")
