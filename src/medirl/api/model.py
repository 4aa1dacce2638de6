"""A loaded MEDIRL model and its feature source: what ``medirl predict`` runs, as a Python object.

:func:`load` resolves a checkpoint (the packaged model, a run folder or a ``.safetensors`` file),
its config (the run's ``config.yaml`` under ``config_files`` and ``overrides``) and the encoder
(or a feature cache) that matches it. :meth:`Model.predict_image` and :meth:`Model.predict_video`
stream frames through :func:`medirl.model.stream.stream_source`, the pipeline ``medirl predict``
writes from (:meth:`Model.predict_sources`), so both give the same maps.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

    from medirl.config.root import MedirlConfig
    from medirl.core.types import Frame
    from medirl.model.predict import FramePrediction, Predictor
    from medirl.model.stream import FrameSource, StreamStats
    from medirl.perception.cache import FeatureCache
    from medirl.perception.encoder import Encoder

log = logging.getLogger(__name__)

#: ``medirl.load(overrides=...)``: ``KEY=VALUE`` strings as ``--set`` takes them, or a mapping.
Overrides: TypeAlias = "Sequence[str] | Mapping[str, Any]"


@dataclass(frozen=True)
class Prediction:
    """What the model says about one frame.

    ``map`` is the attention map, float32 ``[h, w]``, non-negative, summing to 1; ``h, w`` is the
    frame's size, or for a video file the smoothing resolution (longest side 320) unless
    ``predict.map_size=frame``: ``scale`` = frame height / map height. ``fixations`` has one row
    per fixation ``k = 0 .. K-1`` with ``x, y`` in frame pixels (the fixated cells' centres).
    """

    video: str
    frame: int  # 0-based index in its video
    map: np.ndarray  # [h, w] float32, sum 1
    fixations: pd.DataFrame  # columns k, x, y (frame pixels)
    frame_size: tuple[int, int]  # (H, W) of the frame, pixels
    grid_map: np.ndarray  # [n, m] float32, sum 1: the map on the model's patch grid
    latency_s: float  # seconds from the frame's decoding to its fixations

    @property
    def scale(self) -> float:
        """Frame pixels per map pixel (1.0 for a frame-size map)."""
        return self.frame_size[0] / int(self.map.shape[0])


def _prediction(
    video: str, frame_size: tuple[int, int], pred: FramePrediction, latency: float
) -> Prediction:
    import pandas as pd

    fixations = pd.DataFrame(pred.fixations, columns=["k", "x", "y"]).astype(
        {"k": "int64", "x": "float64", "y": "float64"}
    )
    return Prediction(
        video, pred.frame, pred.attention, fixations, frame_size, pred.grid_map, latency
    )


class Model:
    """A MEDIRL (or readout) checkpoint with its config and the features it was trained on.

    Build it with :func:`load`. ``config`` is the resolved root config (``config.predict`` sets
    K, the map size, ...); ``card`` the checkpoint's model card; ``weights`` its file.
    """

    def __init__(
        self,
        weights: Path,
        config: MedirlConfig,
        network: Any,
        card: dict[str, Any],
        encoder: Encoder | None,
        cache: FeatureCache | None,
        encoder_hash: str,
    ) -> None:
        from medirl.model.predict import make_predictor

        self.weights = weights
        self.config = config
        self.network = network
        self.card = card
        self.encoder = encoder
        self.cache = cache
        self.encoder_hash = encoder_hash
        self.predictor: Predictor = make_predictor(network, config.predict)

    def __repr__(self) -> str:
        features = (
            f"cache {self.cache.path}" if self.cache is not None else f"encoder {self.encoder_hash}"
        )
        return f"medirl.Model({self.weights}, {self.card.get('kind', 'medirl')}, {features})"

    # -- the pipeline -----------------------------------------------------------------------
    def _featurise(self, chunk: list[Frame], prepared: list[Any]) -> Any:
        if self.cache is not None:
            return self.cache.read(chunk[0].video, [f.index for f in chunk])
        assert self.encoder is not None
        return self.encoder.encode_frames(
            chunk, small=[p[0] for p in prepared], detected=[p[1] for p in prepared]
        )

    def _prepare(self, frame: Frame, position: int | None) -> tuple[Any, Any]:
        # in the reader thread: the resize to the model's input and, but for live input (whose
        # frames may be dropped), the keyframes' detections, while the main thread encodes earlier
        # frames; the tracker counts frames in the order it sees them, which is their position,
        # not frame.index (a dataset's video may skip frames)
        assert self.encoder is not None and frame.image is not None
        detected = None if position is None else self.encoder.detect_ahead(position, frame.image)
        return self.encoder.resize(frame.image), detected

    def _stream_kwargs(self) -> dict[str, Any]:
        encoder = self.encoder
        return {
            "batch": self.config.perception.batch_size,
            "reset": encoder.reset if encoder is not None else None,
            "prepare": self._prepare if encoder is not None else None,
        }

    def predict_sources(
        self,
        sources: Iterable[FrameSource],
        writer: Any,
        start_px: tuple[float, float] | None = None,
        on_frame: Callable[[str, FramePrediction, float], None] | None = None,
        stats: StreamStats | None = None,
    ) -> StreamStats:
        """Every frame of ``sources`` into ``writer`` (a ``PredictionWriter``): ``medirl predict``'s
        run. ``start_px``: each scanpath's start ``(x, y)`` in frame pixels. ``stats`` (default:
        a new one) is filled as frames go, so an interrupted caller keeps what was measured."""
        from medirl.model.stream import predict_sources

        return predict_sources(
            iter(sources),
            self._featurise,
            self.predictor,
            writer,
            start_px=start_px,
            on_frame=on_frame,
            stats=stats,
            **self._stream_kwargs(),
        )

    def predict_source(
        self,
        source: FrameSource,
        start_px: tuple[float, float] | None = None,
        stats: StreamStats | None = None,
    ) -> Iterator[Prediction]:
        """One :class:`Prediction` per frame of ``source``, streaming (frames are decoded ahead in a
        thread, features computed in batches of ``perception.batch_size``)."""
        from medirl.model.stream import StreamStats, resolve_map_size, stream_source

        map_size = resolve_map_size(self.config.predict.map_size, source.kind)
        stats = stats if stats is not None else StreamStats()
        for frame, pred, latency in stream_source(
            source,
            self._featurise,
            self.predictor,
            stats,
            map_size=map_size,
            start_px=start_px,
            **self._stream_kwargs(),
        ):
            assert frame.image is not None
            size = (frame.image.shape[0], frame.image.shape[1])
            yield _prediction(source.name, size, pred, latency)

    # -- the door ---------------------------------------------------------------------------
    def predict_image(
        self,
        image: str | Path | np.ndarray,
        *,
        name: str = "image",
        start: tuple[float, float] | None = None,
    ) -> Prediction:
        """The prediction for one photograph: a file (``.jpg``, ``.png``, ``.bmp``, ...) or an
        ``[H, W, 3]`` uint8 RGB array. The map has the photograph's size."""
        from medirl.api.sources import IMAGE_SUFFIXES, array_source, file_source

        if isinstance(image, np.ndarray):
            source = array_source(name, [image], kind="image")
        else:
            path = Path(image)
            if path.suffix.lower() not in IMAGE_SUFFIXES:
                raise ValueError(
                    f"{path}: not an image file ({', '.join(IMAGE_SUFFIXES)}); "
                    "predict_video reads videos"
                )
            if not path.is_file():
                raise FileNotFoundError(f"no such image: {path}")
            source = file_source(path)
        (prediction,) = list(self.predict_source(source, start))
        return prediction

    def predict_video(
        self,
        video: str | Path | Iterable[np.ndarray],
        *,
        name: str | None = None,
        fps: float | None = None,
        start: tuple[float, float] | None = None,
    ) -> Iterator[Prediction]:
        """One :class:`Prediction` per frame, in order, as each is computed (a generator).

        ``video``: a video file, a folder of frame images, or an iterable of ``[H, W, 3]`` uint8
        RGB arrays (named ``name``, default ``"video"``). ``fps``: the frame rate of a folder or
        of arrays (a file keeps its own; giving one for a file is an error), which times the
        fixations (``predict.dwell="durations"``). The scanpath
        state carries from frame to frame as in ``medirl predict``. Breaking out of the loop
        stops the decoding thread.
        """
        from medirl.api.sources import array_source, path_source

        if isinstance(video, (str, Path)):
            source = path_source(Path(video), fps)
        else:
            source = array_source(name or "video", video, fps)
        if name is not None:
            source.name = name
        return self.predict_source(source, start)


def _override_list(overrides: Overrides) -> list[str]:
    if isinstance(overrides, Mapping):
        return [f"{key}={json.dumps(value)}" for key, value in overrides.items()]
    return list(overrides)


def load(
    checkpoint: str | Path | None = None,
    *,
    config_files: Sequence[str | Path] = (),
    overrides: Overrides = (),
    cache: str | Path | None = None,
    say: Callable[[str], None] | None = None,
    input_kind: str | None = None,
) -> Model:
    """A model ready to predict.

    ``checkpoint``: None for the model in the box (``MODEL_CARD.md`` beside it), the name of a
    packaged model, a training run folder (its ``best.safetensors``) or a ``.safetensors`` file.
    The config is the run's ``config.yaml`` beside the weights (so frames are encoded as in
    training), then ``config_files``, then ``overrides`` (``["predict.fixations_per_frame=3"]``
    or ``{"predict.map_size": "frame"}``). ``cache``: a feature cache from ``medirl encode`` to
    read features from instead of encoding (its videos by name). ``say`` gets one line naming the
    packaged model and its variant when that is used (default: the log). ``input_kind``
    (``video``, ``live``, ``frames``, ``image``, ``dataset``; None: a photograph) picks a packaged
    model's variant: its ``video`` one, where it has one, for video files, frame folders and live
    input (``medirl.model.packaged.variant_for``). Features that do not fit the model are
    a ``ValueError``.
    """
    from medirl.config.root import load_config
    from medirl.model.checkpoint import load_checkpoint, read_card, resolve_checkpoint
    from medirl.model.ensemble import ensemble_of
    from medirl.model.packaged import (
        DEFAULT_MODEL,
        packaged_members,
        packaged_model,
        packaged_models,
        variant_for,
    )
    from medirl.model.predict import check_features

    tell = say or log.info
    packaged = str(checkpoint) in packaged_models() and not Path(str(checkpoint)).exists()
    shipped: tuple[str, str] | None = None  # (name, variant) of a packaged model
    if checkpoint is None or packaged:
        name = DEFAULT_MODEL if checkpoint is None else str(checkpoint)
        shipped = (name, variant_for(name, input_kind))
        checkpoint = packaged_model(*shipped)
    weights = resolve_checkpoint(checkpoint)
    run_config = weights.parent / "config.yaml"
    files = ([run_config] if run_config.is_file() else []) + [Path(f) for f in config_files]
    config = load_config(files, _override_list(overrides))
    members = packaged_members(*shipped) if shipped is not None else [weights]
    network, card = load_checkpoint(weights)
    loaded = [network]
    for path in members[1:]:
        member, member_card = load_checkpoint(path)
        if member_card.get("encoder_hash") != card.get("encoder_hash"):
            raise ValueError(
                f"{path}: ensemble member trained on encoder {member_card.get('encoder_hash')}"
                f", {weights} on {card.get('encoder_hash')}"
            )
        loaded.append(member)
    network = ensemble_of(loaded)
    if shipped is not None:
        trained = read_card(weights).get("training_data", {})
        pc = config.perception
        free = sum(not getattr(m.config, "prior_map", True) for m in loaded)
        heads = (
            f", an ensemble of {len(loaded)} heads"
            + (f", {free} of them without the centre prior" if free else "")
            if len(loaded) > 1
            else ""
        )
        tell(
            f"model: the packaged {shipped[0]}, {shipped[1]} variant{heads} "
            f"({pc.input_height}x{pc.input_width} input; {weights}), trained on "
            f"{trained.get('dataset', '?')} ({trained.get('train_sequences', '?')} training and "
            f"{trained.get('val_sequences', '?')} validation images)"
        )
    log.info("model %s (config %s)", weights, run_config if run_config.is_file() else "defaults")
    encoder: Encoder | None = None
    feature_cache: FeatureCache | None = None
    if cache is not None:
        from medirl.perception.cache import FeatureCache

        feature_cache = FeatureCache(Path(cache), config_hash=card.get("encoder_hash"))
        channels, groups = feature_cache.channels, feature_cache.groups
        enc_hash = feature_cache.hash
    else:
        from medirl.perception.encoder import Encoder

        encoder = Encoder(config.perception)
        channels, groups, enc_hash = encoder.channels, encoder.groups, encoder.hash
    try:
        check_features(weights, card, network, enc_hash, channels, groups)
    except ValueError as exc:
        raise ValueError(f"{exc}; use the training run's perception config") from None
    return Model(weights, config, network, card, encoder, feature_cache, enc_hash)
