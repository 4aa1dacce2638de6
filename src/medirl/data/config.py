"""Configuration of datasets, splits and ``medirl data prepare``."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from medirl.config.base import StrictModel


class DataConfig(StrictModel):
    """Which dataset, where it lives, how it is split and prepared."""

    dataset: str = Field("synthetic", description="registered dataset name (see medirl.data.datasets.DATASETS)")
    root: str | None = Field(None, description="dataset root folder")
    split_seed: int = Field(0, description="seed of the reproducible split")
    split_rule: Literal["paper", "random"] = Field(
        "paper", description="for videos without a dataset-defined split: 'paper' = 70/10/20 within each driving task, 'random' = 70/10/20 overall"
    )
    split_fractions: tuple[float, float, float] = Field(
        (0.7, 0.1, 0.2), description="train/val/test fractions of the computed split (loaders that take it: deng2016); "
        "e.g. (0.9, 0.1, 0.0) to train for use on every video but a validation part"
    )
    options: dict[str, Any] = Field(
        default_factory=dict, description="loader options, e.g. {observers: non_drivers} for deng2016, {frames: DIR} for eyecar"
    )
    map_size: tuple[int, int] = Field((144, 256), description="(height, width) of the fixation maps written by prepare")
    map_source: Literal["auto", "fixations", "gt"] = Field(
        "auto", description="frame maps from fixations, from the dataset's ground-truth maps, or auto (fixations where a frame has any, else its map)"
    )
    gaze_source: Literal["auto", "dataset", "detect"] = Field(
        "auto", description="fixations as the dataset gives them ('dataset'), re-detected from its raw gaze with the paper's "
        "rules in medirl.gaze ('detect'), or 'auto' = detect where the dataset has raw gaze (EyeCar), else dataset"
    )
