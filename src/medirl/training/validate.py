"""Validation: the predictor's attention maps on the validation sequences against the frames' maps.

Each validation sequence is streamed through :class:`medirl.model.predict.Predictor` from a
fresh state (as in training), with the ``predict`` config, at ``train.val_map_size``. Per
frame with a prepared map: CC and KLD against that map (area-resized to the validation
size); per frame with fixations: NSS, and s-AUC with the fixations of the other
validation videos as negatives (with a single validation video: its other frames'
fixations) (:mod:`medirl.eval.metrics`). Reported values are means over frames.
"""

from __future__ import annotations

import copy
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from medirl.eval import metrics as M
from medirl.model.config import PredictConfig
from medirl.model.medirl import GridModel
from medirl.model.predict import make_predictor
from medirl.perception.cache import FeatureCache
from medirl.perception.features import FeatureStack
from medirl.preparation.prepare import resize_map
from medirl.training.data import Sample, TrainingData

METRICS: tuple[str, ...] = ("CC", "KLD", "sAUC", "NSS")
#: Whether a larger value is better, per monitored metric.
HIGHER_IS_BETTER: dict[str, bool] = {"CC": True, "KLD": False, "sAUC": True, "NSS": True, "loss": False}


@dataclass
class Validation:
    means: dict[str, float]
    frames: int
    skipped: dict[str, int]


def _frames(stack: FeatureStack) -> Iterator[FeatureStack]:
    for i in range(int(stack.H.shape[0])):
        yield stack.select(i)


def validation_samples(data: TrainingData, limit: int | None, split: str = "val") -> list[Sample]:
    """One sequence per (video, window) of ``split`` (observers share frames), at most ``limit``."""
    seen: set[tuple[str, tuple[int, ...]]] = set()
    out: list[Sample] = []
    for s in data.samples.get(split, []):
        if (s.video, s.frames) not in seen:
            seen.add((s.video, s.frames))
            out.append(Sample(s.video, s.frames, None))
    return out if limit is None else out[:limit]


def validate(model: GridModel, data: TrainingData, cache: FeatureCache, samples: Sequence[Sample],
             predict: PredictConfig, size: tuple[int, int]) -> Validation:
    """Mean CC, KLD, s-AUC and NSS of the model's maps on ``samples`` at ``size = (h, w)``."""
    h, w = size
    unit: dict[str, np.ndarray] = {}
    for name in {s.video for s in samples}:
        vt = data.videos[name]
        seen = [vt.frames[f].points for f in vt.frames if len(vt.frames[f].points)]
        unit[name] = (np.concatenate(seen) / np.array([vt.frame_size[1], vt.frame_size[0]])
                      if seen else np.zeros((0, 2)))
    maps_cache: dict[str, np.ndarray] = {}
    values: dict[str, list[float]] = {k: [] for k in METRICS}
    skipped: Counter[str] = Counter()
    frames = 0
    was_training = model.training
    if next(model.parameters()).device.type != "cpu":
        # the predictor streams CPU feature stacks; a CPU copy of the (small) model avoids transfers per frame
        model = copy.deepcopy(model).cpu()
    for sample in samples:
        vt = data.videos[sample.video]
        scale = w / vt.frame_size[1]
        cfg = predict if predict.sigma_px is None else predict.model_copy(update={"sigma_px": predict.sigma_px * scale})
        if sample.video not in maps_cache:
            maps_cache[sample.video] = np.load(data.prepared / "maps" / f"{sample.video}.npy", mmap_mode="r")
        stack = cache.read(sample.video, list(sample.frames))
        others = [u for v, u in unit.items() if v != sample.video]
        negatives = np.concatenate(others) if others else np.zeros((0, 2))
        neg_idx = M.fixation_indices(np.clip(negatives, 0.0, 1.0) * np.array([w, h]), (h, w))
        own: dict[int, np.ndarray] = {}
        if not others:
            # one validation video: the negatives are its other frames' fixations
            for f, t in vt.frames.items():
                if len(t.points):
                    own[f] = M.fixation_indices(np.clip(t.points / np.array([vt.frame_size[1], vt.frame_size[0]]),
                                                        0.0, 1.0) * np.array([w, h]), (h, w))
        for frame, pred in zip(sample.frames, make_predictor(model, cfg).predict_video(_frames(stack), (h, w)), strict=True):
            frames += 1
            p = pred.attention.astype(np.float64)
            gt_full = np.asarray(maps_cache[sample.video][frame], dtype=np.float64)
            if gt_full.sum() > 0:
                gt = resize_map(gt_full, (h, w))
                values["CC"].append(M.cc(p, gt))
                values["KLD"].append(M.kld(p, gt))
            else:
                skipped["no_map"] += 1
            pts = vt.frames[frame].points
            if len(pts) == 0:
                skipped["no_fixations"] += 1
                continue
            fx = np.clip(M.rescale_points(pts, vt.frame_size, (h, w)), 0.0, np.array([w, h], dtype=np.float64))
            values["NSS"].append(M.nss(p, fx, (h, w)))
            negs, source = neg_idx, "other videos"
            if not others:
                parts = [v for f, v in own.items() if f != frame]
                negs, source = (np.concatenate(parts) if parts else np.zeros(0, np.int64)), "other frames"
            if negs.size == 0:
                skipped["sAUC_no_negatives"] += 1
                continue
            pos_idx = np.unique(M.fixation_indices(fx, (h, w)))
            flat = p.ravel()
            values["sAUC"].append(M.shuffled_auc_from_values(flat[pos_idx], flat[negs], source).value)
    model.train(was_training)
    means = {k: float(np.mean(v)) for k, v in values.items() if v}
    return Validation(means, frames, dict(skipped))
