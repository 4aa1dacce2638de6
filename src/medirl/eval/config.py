"""Configuration of evaluation metrics and baselines."""

from __future__ import annotations

from pydantic import Field

from medirl.config.base import StrictModel


class EvalConfig(StrictModel):
    """Metric conventions (defaults follow the MIT saliency benchmark)."""

    seed: int = Field(0, description="seed for sampled metrics (AUC-Borji, sampled s-AUC, bootstrap)")
    f_beta_squared: float = Field(1.0, gt=0.0, description="beta^2 of the F-beta score")
