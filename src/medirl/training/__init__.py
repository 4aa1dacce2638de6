"""MEDIRL training: sampling, losses, schedule, checkpoints, distributed.

``train(config, dataset, out_dir, cache=None, progress=True, resume=False) -> TrainResult``
runs ``medirl train``; ``prepare_training_cache`` encodes a dataset's train and val videos
into a feature cache. Both import torch, so they load on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "train": "medirl.training.trainer",
    "TrainResult": "medirl.training.trainer",
    "prepare_training_cache": "medirl.training.trainer",
    "load_training_data": "medirl.training.data",
    "TrainingData": "medirl.training.data",
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
