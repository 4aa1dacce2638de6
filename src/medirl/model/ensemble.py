"""An ensemble of trained heads over one encoder: the mean of their attention maps.

Several trainings of one config with different seeds (the same encoder, feature layout and
grid) predict each frame independently, each with its own foveated state, eye and scanpath;
the ensemble's map is the mean of their maps (each sums to 1, so the mean does), its scanpath
the first member's. The encoder runs once per frame; each head costs what one model's does.
On the Deng photographs' cross-validation the mean of three seeds' maps raised CC by 0.011 and
NSS by 0.031 over the single seeds (docs/results.md, "The photographs' levers").
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import numpy as np
from torch import nn

from medirl.model.config import PredictConfig
from medirl.model.predict import FramePrediction, Predictor, single_predictor
from medirl.perception.features import FeatureStack


class EnsembleModel(nn.Module):
    """Members that share the feature layout, grid and model config (checked)."""

    kind = "ensemble"

    def __init__(self, members: Sequence[Any]) -> None:
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least two members, got {len(members)}")
        first = members[0]
        for i, m in enumerate(members[1:], start=1):
            if getattr(m, "kind", "medirl") != "medirl":
                raise ValueError(f"ensemble member {i} is a {m.kind!r} model, not medirl")
            if (m.feature_channels, m.groups, m.grid) != (
                first.feature_channels,
                first.groups,
                first.grid,
            ):
                raise ValueError(
                    f"ensemble member {i} has another feature layout or grid than member 0"
                )
        self.members = nn.ModuleList(members)
        self.config = first.config
        self.feature_channels = first.feature_channels
        self.groups = first.groups
        self.grid = first.grid
        self.fixation_durations_s = first.fixation_durations_s


class EnsemblePredictor(Predictor):
    """:class:`~medirl.model.predict.Predictor` of several heads in lockstep on the same feature
    stacks; each frame's map is the mean of theirs, the scanpath the first head's.

    The heads are the members of an :class:`EnsembleModel` (or the one model), and with
    ``predict.mirror_average`` each member once more on the mirrored stacks (left to right, as
    ``train.augment_flip`` mirrors a frame), whose maps are mirrored back before the mean.
    """

    def __init__(self, model: Any, config: PredictConfig | None = None) -> None:
        super().__init__(model, config)
        members = list(model.members) if getattr(model, "kind", "") == "ensemble" else [model]
        mirrors = (False, True) if self.config.mirror_average else (False,)
        self.heads = [
            (single_predictor(m, self.config), mirrored) for mirrored in mirrors for m in members
        ]

    def predict_video(
        self,
        stacks: Iterable[FeatureStack],
        frame_size: tuple[int, int],
        start_px: tuple[float, float] | None = None,
        map_size: tuple[int, int] | None = None,
        fps: float | None = None,
    ) -> Iterator[FramePrediction]:
        copies = itertools.tee(stacks, len(self.heads))  # lockstep: tee holds one frame
        mirror_px = (frame_size[1] - start_px[0], start_px[1]) if start_px is not None else None
        streams = [
            head.predict_video(
                (s.mirrored() for s in copy) if mirrored else copy,
                frame_size,
                mirror_px if mirrored else start_px,
                map_size,
                fps,
            )
            for (head, mirrored), copy in zip(self.heads, copies, strict=True)
        ]
        flags = [mirrored for _, mirrored in self.heads]
        for preds in zip(*streams, strict=True):
            first = preds[0]
            grid_map = _mean([p.grid_map for p in preds], flags)
            attention = _mean([p.attention for p in preds], flags)
            self.dwell = self.heads[0][0].dwell
            self.frames += 1
            # the heads persist across videos, so their sums are the ensemble's compute time
            self.seconds = sum(h.seconds for h, _ in self.heads)
            yield FramePrediction(
                first.frame,
                first.fixations,
                first.cells,
                first.start,
                grid_map.astype(np.float32),
                attention.astype(np.float32),
            )


def _mean(maps: Sequence[np.ndarray], mirrored: Sequence[bool]) -> np.ndarray:
    """The mean of ``[h, w]`` maps in float64, each mirrored back (columns reversed) where it
    came from mirrored features."""
    return np.asarray(
        np.mean(
            [m[:, ::-1] if f else m for m, f in zip(maps, mirrored, strict=True)],
            axis=0,
            dtype=np.float64,
        )
    )


def ensemble_of(models: Sequence[Any]) -> Any:
    """One model, or an :class:`EnsembleModel` of several (in eval mode)."""
    return models[0] if len(models) == 1 else EnsembleModel(models).eval()
