"""Configuration of the MEDIRL model."""

from __future__ import annotations

from pydantic import Field

from medirl.config.base import StrictModel


class ModelConfig(StrictModel):
    """Reward network and foveated state (paper Sec. 3.2 and implementation details)."""

    conv_channels: list[int] = Field(default_factory=lambda: [52, 34, 20, 20], description="units of the four conv layers")
    fovea_radius: float = Field(1.0, gt=0.0, description="radius of the fixation mask E in patches")
