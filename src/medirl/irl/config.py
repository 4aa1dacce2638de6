"""Configuration of the maximum-entropy IRL engine."""

from __future__ import annotations

from pydantic import Field

from medirl.config.base import StrictModel


class IRLConfig(StrictModel):
    """Soft value iteration over the patch grid."""

    horizon: int = Field(30, ge=1, le=1000, description="finite horizon H in steps")
    discount: float = Field(0.98, gt=0.0, le=1.0, description="discount of the soft Bellman backup")
