"""The root config: every part's section under one strict model."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pydantic import Field

from medirl.config.train import TrainConfig
from medirl.core.config import StrictModel, build_config
from medirl.data.config import DataConfig
from medirl.data.synthetic.config import SyntheticConfig
from medirl.eval.config import EvalConfig
from medirl.gaze.config import GazeConfig
from medirl.irl.config import IRLConfig
from medirl.maps.config import MapsConfig
from medirl.model.config import ModelConfig, PredictConfig
from medirl.perception.config import PerceptionConfig


class MedirlConfig(StrictModel):
    """Everything a medirl run can be configured with; `configs/medirl.yaml` holds the defaults."""

    seed: int = Field(0, description="global seed")
    data: DataConfig = Field(default_factory=DataConfig)
    synthetic: SyntheticConfig = Field(default_factory=SyntheticConfig)
    gaze: GazeConfig = Field(default_factory=GazeConfig)
    maps: MapsConfig = Field(default_factory=MapsConfig)
    perception: PerceptionConfig = Field(default_factory=PerceptionConfig)
    irl: IRLConfig = Field(default_factory=IRLConfig)
    model: ModelConfig = Field(default_factory=ModelConfig)
    predict: PredictConfig = Field(default_factory=PredictConfig)
    train: TrainConfig = Field(default_factory=TrainConfig)
    eval: EvalConfig = Field(default_factory=EvalConfig)


def load_config(files: Sequence[Path] = (), overrides: Sequence[str] = ()) -> MedirlConfig:
    """Defaults, then YAML ``files`` in order, then ``KEY=VALUE`` overrides (``--set``)."""
    return build_config(MedirlConfig, files, overrides)
