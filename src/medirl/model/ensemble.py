"""An ensemble of trained heads over one encoder: one map out of several heads' maps.

Several trainings on one feature layout and grid (other seeds of one config, or heads trained
without the centre prior, ``model.prior_map=false``) predict each frame independently, each with
its own foveated state, eye and scanpath; the ensemble's map is :func:`combine_maps` of theirs
(the mean, or the prior-free heads weighed by ``predict.prior_free_weight``, then raised to
``predict.map_power``), its scanpath the first head's. ``predict.mirror_average`` adds each
member once more on the mirrored frame. The encoder runs once per frame; each head costs what
one model's does. On the Deng photographs' cross-validation the mean of three seeds' maps raised
CC by 0.011 and NSS by 0.031 over the single seeds (docs/results.md, "The photographs' levers").
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import numpy as np
from torch import nn

from medirl.model.config import PredictConfig
from medirl.model.predict import FramePrediction, Predictor, single_predictor
from medirl.perception.features import FeatureStack


class EnsembleModel(nn.Module):
    """Members that share the feature layout and grid (checked); their model configs may differ
    (e.g. ``prior_map``, the planner's horizon)."""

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
    stacks; each frame's map is :func:`combine_maps` of theirs, the scanpath the first head's.

    The heads are the members of an :class:`EnsembleModel` (or the one model), and with
    ``predict.mirror_average`` each member once more on the mirrored stacks (left to right, as
    ``train.augment_flip`` mirrors a frame), whose maps are mirrored back before the mean.
    ``predict.map_power`` and ``predict.prior_free_weight`` act here, once, on the combination.
    """

    def __init__(self, model: Any, config: PredictConfig | None = None) -> None:
        super().__init__(model, config)
        members = list(model.members) if getattr(model, "kind", "") == "ensemble" else [model]
        mirrors = (False, True) if self.config.mirror_average else (False,)
        # each head alone: its own map as it is (the combination below sharpens once)
        head_config = self.config.model_copy(update={"map_power": 1.0, "mirror_average": False})
        self.heads = [
            (single_predictor(m, head_config), mirrored) for mirrored in mirrors for m in members
        ]
        self.prior_free = [_prior_free(head.model) for head, _ in self.heads]
        self.combine_seconds = 0.0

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
        cfg = self.config
        for preds in zip(*streams, strict=True):
            first = preds[0]
            tic = time.perf_counter()
            maps = [
                _unmirrored(p, mirrored) for p, (_, mirrored) in zip(preds, self.heads, strict=True)
            ]
            grid_map = combine_maps(
                [g for g, _ in maps], self.prior_free, cfg.prior_free_weight, cfg.map_power
            )
            attention = combine_maps(
                [a for _, a in maps], self.prior_free, cfg.prior_free_weight, cfg.map_power
            )
            self.combine_seconds += time.perf_counter() - tic
            self.dwell = self.heads[0][0].dwell
            self.frames += 1
            # the heads persist across videos, so their sums are the ensemble's compute time
            self.seconds = sum(h.seconds for h, _ in self.heads) + self.combine_seconds
            yield FramePrediction(
                first.frame,
                first.fixations,
                first.cells,
                first.start,
                grid_map.astype(np.float32),
                attention.astype(np.float32),
            )


def _prior_free(model: Any) -> bool:
    """Whether a head was trained without the centre prior side map (``model.prior_map``)."""
    config = getattr(model, "config", None)
    return config is not None and not getattr(config, "prior_map", True)


def _unmirrored(pred: FramePrediction, mirrored: bool) -> tuple[np.ndarray, np.ndarray]:
    """A head's grid map and pixel map, mirrored back (columns reversed) where the head saw the
    mirrored frame."""
    if not mirrored:
        return pred.grid_map, pred.attention
    return pred.grid_map[:, ::-1], pred.attention[:, ::-1]


def combine_maps(
    maps: Sequence[np.ndarray],
    prior_free: Sequence[bool],
    prior_free_weight: float | None = None,
    power: float = 1.0,
) -> np.ndarray:
    """One map out of several heads' maps of a frame, each ``[h, w]`` summing to 1.

    ``M = sum_i w_i maps_i``: with ``prior_free_weight = None`` (or heads of one kind only)
    ``w_i = 1 / N``; otherwise the prior-free heads share ``prior_free_weight`` and the others
    ``1 - prior_free_weight``, equally within each group. Returned: ``M ** power / sum(M **
    power)`` in float64.
    """
    if len(maps) == 0 or len(maps) != len(prior_free):
        raise ValueError(f"{len(maps)} maps for {len(prior_free)} heads")
    free = np.asarray(prior_free, dtype=bool)
    if prior_free_weight is None or free.all() or not free.any():
        weights = np.full(len(maps), 1.0 / len(maps))
    else:
        weights = np.where(
            free, prior_free_weight / free.sum(), (1.0 - prior_free_weight) / (~free).sum()
        )
    mean = np.zeros(maps[0].shape, dtype=np.float64)
    for weight, m in zip(weights, maps, strict=True):
        mean += weight * np.asarray(m, dtype=np.float64)
    if power != 1.0:
        mean = mean**power
    total = float(mean.sum())
    if not (np.isfinite(total) and total > 0):
        raise ValueError("the heads' maps sum to zero or are not finite")
    return mean / total


def ensemble_of(models: Sequence[Any]) -> Any:
    """One model, or an :class:`EnsembleModel` of several (in eval mode)."""
    return models[0] if len(models) == 1 else EnsembleModel(models).eval()
