"""Configuration of datasets and splits."""

from __future__ import annotations

from pydantic import Field

from medirl.config.base import StrictModel


class DataConfig(StrictModel):
    """Which dataset, where it lives, how it is split."""

    dataset: str = Field("synthetic", description="registered dataset name")
    root: str | None = Field(None, description="dataset root folder")
    split_seed: int = Field(0, description="seed of the reproducible split")
