"""``medirl predict``: scanpaths and attention maps for videos, frame folders, images or datasets."""

from __future__ import annotations

import collections
import itertools
import json
import logging
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import click

from medirl.cli.common import config_options, load_cli_config, user_errors

log = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


def _parse_point(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise click.BadParameter(f"expected X,Y in pixels, got {text!r}", param_hint="--start") from None
    return x, y


def _file_frames(path: Path) -> tuple[str, float | None, int, Iterator[Any]]:
    """A video file or a single image as ``(video name, fps, n frames, Frame iterator)``."""
    from medirl.data.datasets.base import VideoFileReader, read_image_rgb
    from medirl.data.types import Frame

    if path.suffix.lower() in IMAGE_SUFFIXES:
        image = read_image_rgb(path)
        return path.stem, None, 1, iter([Frame(path.stem, 0, 0.0, image, [])])
    reader = VideoFileReader(path)
    fps = reader.fps or None

    def frames() -> Iterator[Any]:
        try:
            for i in range(len(reader)):
                yield Frame(path.stem, i, i / fps if fps else 0.0, reader.read_rgb(i), [])
        finally:
            reader.close()

    return path.stem, fps, len(reader), frames()


def _folder_frames(folder: Path) -> tuple[str, float | None, int, Iterator[Any]]:
    """The images of ``folder`` as the frames of one video named after it (numbered files in number order)."""
    from medirl.data.datasets.base import numbered_files, read_image_rgb
    from medirl.data.types import Frame

    numbered = numbered_files(folder, IMAGE_SUFFIXES)
    files = [numbered[k] for k in sorted(numbered)] if numbered else sorted(
        p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise click.UsageError(f"--frames {folder}: no image files ({', '.join(IMAGE_SUFFIXES)})")
    others = [p.name for p in folder.iterdir() if p.is_file() and p not in files]
    if others:
        log.warning("--frames %s: ignoring %d non-frame file(s), e.g. %s", folder, len(others), others[0])
    return folder.name, None, len(files), (Frame(folder.name, i, 0.0, read_image_rgb(p), []) for i, p in enumerate(files))


def _encoded(frames: Iterator[Any], video: str, encoder: Any, cache: Any, batch: int) -> Iterator[tuple[Any, Any]]:
    """``(Frame, unbatched FeatureStack)`` pairs, encoding (or reading from the cache) ``batch`` frames at a time."""

    if encoder is not None:
        encoder.reset()
    while True:
        chunk = list(itertools.islice(frames, batch))
        if not chunk:
            return
        for f in chunk:
            if f.image is None:
                raise ValueError(f"video {video!r} frame {f.index}: no pixels to predict on")
        if cache is not None:
            stack = cache.read(video, [f.index for f in chunk])
        else:
            stack = encoder.encode_frames(chunk)
        for i, f in enumerate(chunk):
            yield f, stack.select(i)


@click.command("predict")
@click.option("--checkpoint", default=None, type=click.Path(exists=True, path_type=Path),
              help="A .safetensors checkpoint (with its .json card) or a training run directory (best.safetensors). "
                   "Default: the model in the box (src/medirl/resources/models, see its MODEL_CARD.md).")
@click.option("--video", "video_file", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="A video file, or one image (a one-frame video named after the image).")
@click.option("--frames", "frames_dir", type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="A folder of frame images of one video (numbered files in number order, else by name).")
@click.option("--dataset", "dataset_name", help="Dataset loader name (with --root), e.g. deng2016, dreyeve, synthetic.")
@click.option("--root", type=click.Path(exists=True, file_okay=False, path_type=Path), help="The dataset's root folder.")
@click.option("--split", default=None, type=click.Choice(["train", "val", "test"]),
              help="Predict only this split of the dataset (default: every frame).")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Output folder.")
@click.option("--cache", "cache_dir", type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Feature cache (from medirl encode) to read features from instead of encoding.")
@click.option("--start", "start_text", default=None, metavar="X,Y",
              help="Start point of each scanpath in frame pixels (default: the frame centre).")
@config_options
@user_errors
def predict(checkpoint: Path | None, video_file: Path | None, frames_dir: Path | None, dataset_name: str | None,
            root: Path | None, split: str | None, out: Path, cache_dir: Path | None, start_text: str | None,
            config_files: tuple[Path, ...], overrides: tuple[str, ...]) -> None:
    """Predict fixation sequences and per-frame attention maps with a trained MEDIRL model.

    Writes OUT/maps/<video>/<frame>.npy (float32, sum 1) and .png, OUT/fixations.csv
    (video,frame,k,x,y in pixels), OUT/<video>_overlay.mp4 and OUT/predict.json. When the
    checkpoint sits in a run directory with config.yaml, that config is the base (so the
    encoder matches training); --config and --set apply on top.
    """
    from tqdm import tqdm

    from medirl.model.checkpoint import load_checkpoint, read_card, resolve_checkpoint
    from medirl.model.predict import PredictionWriter, make_predictor

    sources = [video_file is not None, frames_dir is not None, dataset_name is not None]
    if sum(sources) != 1:
        raise click.UsageError("give exactly one of --video FILE, --frames DIR or --dataset NAME --root PATH")
    if (dataset_name is None) != (root is None):
        raise click.UsageError("--dataset and --root go together")
    if split is not None and dataset_name is None:
        raise click.UsageError("--split needs --dataset")
    start_px = _parse_point(start_text)
    if checkpoint is None:
        from medirl.model.packaged import packaged_model

        checkpoint = packaged_model()
        trained = read_card(checkpoint).get("training_data", {})
        click.echo(f"model: the packaged {checkpoint.parent.name} ({checkpoint}), trained on "
                   f"{trained.get('dataset', '?')} ({trained.get('train_sequences', '?')} training and "
                   f"{trained.get('val_sequences', '?')} validation images); --checkpoint for another")
    weights = resolve_checkpoint(checkpoint)
    run_config = weights.parent / "config.yaml"
    files = ((run_config,) if run_config.is_file() else ()) + tuple(config_files)
    cfg = load_cli_config(files, overrides)
    model, card = load_checkpoint(weights)
    log.info("model %s (config %s)", weights, run_config if run_config.is_file() else "defaults")

    encoder: Any = None
    cache: Any = None
    if cache_dir is not None:
        from medirl.perception.cache import FeatureCache

        cache = FeatureCache(cache_dir, config_hash=card.get("encoder_hash"))
        channels, groups, enc_hash = cache.channels, cache.groups, cache.hash
    else:
        from medirl.perception.encoder import Encoder

        encoder = Encoder(cfg.perception)
        channels, groups, enc_hash = encoder.channels, encoder.groups, encoder.hash
    if card.get("encoder_hash") not in (None, enc_hash):
        raise click.UsageError(f"{weights}: trained on encoder config {card['encoder_hash']}, but the features here "
                               f"come from {enc_hash}; use the training run's perception config")
    if channels != model.feature_channels or {k: [v.start, v.stop] for k, v in groups.items()} != card["groups"]:
        raise click.UsageError(f"{weights}: model expects {model.feature_channels} channels {card['groups']}, "
                               f"the features have {channels}")

    if dataset_name is not None:
        from medirl.data.datasets import open_dataset

        assert root is not None
        dataset = open_dataset(dataset_name, root)
        names = dataset.video_names(split)
        if not names:
            raise click.UsageError(f"{dataset_name} at {root}: no videos{f' in split {split}' if split else ''}")

        def open_sources() -> Iterator[tuple[str, float | None, int, Iterator[Any]]]:
            for name in names:
                video = dataset.video(name)
                yield name, getattr(video, "fps", None) or None, len(video), video.frames()

        total = sum(len(dataset.video(n)) for n in names)
        sources_iter = open_sources()
    else:
        one = _file_frames(video_file) if video_file is not None else _folder_frames(frames_dir)  # type: ignore[arg-type]
        total = one[2]
        sources_iter = iter([one])

    predictor = make_predictor(model, cfg.predict)
    batch = cfg.perception.batch_size
    videos = 0
    tic = time.perf_counter()
    with PredictionWriter(out, cfg.predict) as writer, tqdm(total=total, desc="predict", unit="frame") as bar:
        for name, fps, _, frames in sources_iter:
            pairs = _encoded(frames, name, encoder, cache, batch)
            first = next(pairs, None)
            if first is None:
                log.warning("%s: no frames", name)
                continue
            size = first[0].image.shape[:2]
            pending: collections.deque[Any] = collections.deque()

            def stacks(first: Any = first, pairs: Iterator[Any] = pairs,
                       pending: collections.deque[Any] = pending, size: tuple[int, int] = size) -> Iterator[Any]:
                for frame, stack in itertools.chain([first], pairs):
                    if frame.image.shape[:2] != size:
                        raise ValueError(f"video {frame.video!r} frame {frame.index}: size {frame.image.shape[:2]} "
                                         f"differs from the first frame's {size}")
                    pending.append(frame)
                    yield stack

            for pred in predictor.predict_video(stacks(), size, start_px):
                frame = pending.popleft()
                pred.frame = frame.index
                writer.write(name, pred, frame.image, fps)
                bar.update(1)
            writer.close_video()
            videos += 1
    wall = time.perf_counter() - tic
    summary = {"checkpoint": str(weights), "videos": videos, "frames": predictor.frames,
               "seconds": round(wall, 3), "fps": round(predictor.frames / wall, 3) if wall > 0 else None,
               "model_fps": round(predictor.fps, 3), "encoder_hash": enc_hash, "cache": str(cache_dir) if cache_dir else None,
               "predict": cfg.predict.model_dump(mode="json")}
    (out / "predict.json").write_text(json.dumps(summary, indent=2) + "\n")
    click.echo(f"predicted {predictor.frames} frames of {videos} video(s) in {wall:.1f} s "
               f"({summary['fps']} frames/s end to end, model head {predictor.fps:.1f} frames/s) into {out}")
