"""``medirl predict``: scanpaths and attention maps for videos, frame folders, images or
datasets."""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import click

from medirl.cli.common import config_options, user_errors
from medirl.core.config import MAX_FPS

log = logging.getLogger(__name__)

#: the longest side of a raw stdin frame (8K is 7680): a frame buffer is allocated from it
MAX_STREAM_SIDE = 16384


def _parse_point(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise click.BadParameter(
            f"expected X,Y in pixels, got {text!r}", param_hint="--start"
        ) from None
    return x, y


def _parse_size(text: str | None) -> tuple[int, int] | None:
    if text is None:
        return None
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise click.BadParameter(
            f"expected WIDTHxHEIGHT, e.g. 1280x720, got {text!r}", param_hint="--stream-size"
        ) from None
    if not (0 < w <= MAX_STREAM_SIDE and 0 < h <= MAX_STREAM_SIDE):
        raise click.BadParameter(
            f"expected WIDTHxHEIGHT, each side 1..{MAX_STREAM_SIDE}, got {text!r}",
            param_hint="--stream-size",
        )
    return w, h


@click.command("predict")
@click.option(
    "--checkpoint",
    default=None,
    type=click.Path(exists=True, path_type=Path),
    help="A .safetensors checkpoint (with its .json card) or a training run directory "
    "(best.safetensors). Default: the model in the box (src/medirl/resources/models, see its "
    "MODEL_CARD.md).",
)
@click.option(
    "--video",
    "video_spec",
    metavar="FILE|INDEX|DEVICE|-",
    help="A video file, or one image (a one-frame video named after the image). Live input: a "
    "camera index (0), a capture device (/dev/video0) or - for raw RGB24 frames on stdin (with "
    "--stream-size); "
    "live fixations are printed to stdout as they are computed.",
)
@click.option(
    "--stream-size",
    "stream_size",
    default=None,
    metavar="WxH",
    help="Frame size of raw frames on stdin (--video -).",
)
@click.option(
    "--stream-fps",
    "stream_fps",
    default=None,
    type=click.FloatRange(min=0.0, min_open=True, max=MAX_FPS),
    help="Frame rate of live input, for the overlay video (default: the device's, else "
    "predict.overlay_fps).",
)
@click.option(
    "--frames",
    "frames_dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    help="A folder of frame images of one video (numbered files in number order, else by name).",
)
@click.option(
    "--fps",
    "frames_fps",
    default=None,
    type=click.FloatRange(min=0.0, min_open=True, max=MAX_FPS),
    help="Frame rate of the --frames folder (it has none of its own): times the fixations "
    "(predict.dwell=durations) and their durations in fixations.csv.",
)
@click.option(
    "--dataset",
    "dataset_name",
    help="Dataset loader name (with --root), e.g. deng2016, dreyeve, synthetic.",
)
@click.option(
    "--root",
    type=click.Path(exists=True, file_okay=False, resolve_path=True, path_type=Path),
    help="The dataset's root folder.",
)
@click.option(
    "--split",
    default=None,
    type=click.Choice(["train", "val", "test"]),
    help="Predict only this split of the dataset (default: every frame).",
)
@click.option(
    "--out", required=True, type=click.Path(file_okay=False, path_type=Path), help="Output folder."
)
@click.option(
    "--cache",
    "cache_dir",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    help="Feature cache (from medirl encode) to read features from instead of encoding.",
)
@click.option(
    "--start",
    "start_text",
    default=None,
    metavar="X,Y",
    help="Start point of each scanpath in frame pixels (default: the frame centre).",
)
@config_options
@user_errors
def predict(
    checkpoint: Path | None,
    video_spec: str | None,
    stream_size: str | None,
    stream_fps: float | None,
    frames_dir: Path | None,
    frames_fps: float | None,
    dataset_name: str | None,
    root: Path | None,
    split: str | None,
    out: Path,
    cache_dir: Path | None,
    start_text: str | None,
    config_files: tuple[Path, ...],
    overrides: tuple[str, ...],
) -> None:
    """Predict fixation sequences and per-frame attention maps with a trained MEDIRL model.

    Writes OUT/maps/<video>/<frame>.npy (float32, sum 1) and .png, OUT/scanpath.csv
    (video,frame,k,x,y,fixation in frame pixels), OUT/fixations.csv (one row per fixation:
    onset and offset frame, duration in seconds), OUT/<video>_overlay.mp4 and OUT/predict.json. Maps
    of videos and live input are written at the smoothing resolution (longest side 320; predict.json
    gives each video's map size and scale), others at the frame's size (predict.map_size). When
    the checkpoint sits in a run directory with config.yaml, that config is the base (so the
    encoder matches training); --config and --set apply on top.
    """
    tic = time.perf_counter()
    live = _check_inputs(video_spec, frames_dir, dataset_name, root, split, stream_size, stream_fps)
    if frames_fps is not None and frames_dir is None:
        raise click.UsageError("--fps is for a folder of frames (--frames DIR)")
    size = _parse_size(stream_size)
    start_px = _parse_point(start_text)
    say: Callable[[str], None] = (lambda text: click.echo(text, err=True)) if live else click.echo
    from medirl.api.model import load
    from medirl.core.config import ConfigError

    total, sources = _frame_sources(
        video_spec, frames_dir, dataset_name, root, split, live, size, stream_fps, frames_fps
    )
    first = next(sources, None)
    if first is not None:  # put it back; its kind picks a packaged model's variant
        sources = itertools.chain([first], sources)
    try:
        model = load(
            checkpoint,
            config_files=config_files,
            overrides=overrides,
            cache=cache_dir,
            say=lambda text: say(f"{text}; --checkpoint for another"),
            input_kind=None if first is None else first.kind,
        )
    except ConfigError as exc:
        raise click.UsageError(str(exc)) from None
    startup = time.perf_counter() - tic
    from medirl.model.stream import StreamStats

    stats = StreamStats()
    with _terminate_as_interrupt() as signals:
        stopped = _predict_frames(sources, total, live, out, model, start_px, stats)
    wall = time.perf_counter() - tic
    loop = wall - startup
    signal_name = (signals[0] if signals else "SIGINT") if stopped else None
    summary = _summary(model, stats, cache_dir, startup, wall)
    summary.update({"interrupted": signal_name, "total_frames": total})
    from medirl.core.files import atomic_write_text

    text = json.dumps(_finite(summary), indent=2, allow_nan=False)
    atomic_write_text(out / "predict.json", text + "\n")
    dropped = f", {stats.dropped} live frames skipped" if stats.dropped else ""
    predictor = model.predictor
    if signal_name is not None:
        of = f" of {total}" if total is not None else ""
        say(
            f"stopped ({signal_name}) after {predictor.frames}{of} frames; what was predicted is "
            f"in {out} (predict.json says interrupted)"
        )
        if not (live and signal_name == "SIGINT"):  # Ctrl-C is how live input ends
            raise SystemExit(128 + int(getattr(signal, signal_name)))
        return
    say(
        f"predicted {predictor.frames} frames of {summary['videos']} video(s) in {loop:.1f} s "
        f"({summary['fps']} frames/s end to end, model head {predictor.fps:.1f} frames/s"
        f"{dropped}) into {out}"
    )


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[list[str]]:
    """SIGTERM raises KeyboardInterrupt in the main thread as Ctrl-C does, so predict stops the
    same way (writers closed, predict.json written); yields the names of the signals caught."""
    caught: list[str] = []

    def on_term(signum: int, _frame: Any) -> None:
        caught.append(signal.Signals(signum).name)
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    before = signal.signal(signal.SIGTERM, on_term)
    try:
        yield caught
    finally:
        signal.signal(signal.SIGTERM, before)


def _finite(value: Any) -> Any:
    """``value`` with NaN and inf floats (e.g. the rate of zero frames) as None: strict JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def _check_inputs(
    video_spec: str | None,
    frames_dir: Path | None,
    dataset_name: str | None,
    root: Path | None,
    split: str | None,
    stream_size: str | None,
    stream_fps: float | None,
) -> bool:
    """Refuse contradictory input options; returns whether the input is live (``--video`` not naming
    a file)."""
    sources = [video_spec is not None, frames_dir is not None, dataset_name is not None]
    if sum(sources) != 1:
        raise click.UsageError(
            "give exactly one of --video FILE, --frames DIR or --dataset NAME --root PATH"
        )
    if (dataset_name is None) != (root is None):
        raise click.UsageError("--dataset and --root go together")
    if split is not None and dataset_name is None:
        raise click.UsageError("--split needs --dataset")
    live = video_spec is not None and not Path(video_spec).is_file()
    spec = video_spec or ""
    if stream_fps is not None and not stream_fps == stream_fps:  # NaN passes click's FloatRange
        raise click.BadParameter(
            f"expected a frame rate in (0, {MAX_FPS:g}], got nan", param_hint="--stream-fps"
        )
    if (stream_size is not None or stream_fps is not None) and not live:
        raise click.UsageError(
            "--stream-size and --stream-fps are for live input (--video INDEX|DEVICE|-)"
        )
    if live and spec != "-" and not spec.isdigit() and not Path(spec).exists():
        raise click.UsageError(f"--video {spec}: no such file, camera index or device")
    if spec == "-" and stream_size is None:
        raise click.UsageError(
            "--video - reads raw RGB24 frames from stdin and needs --stream-size WIDTHxHEIGHT"
        )
    return live


def _frame_sources(
    video_spec: str | None,
    frames_dir: Path | None,
    dataset_name: str | None,
    root: Path | None,
    split: str | None,
    live: bool,
    size: tuple[int, int] | None,
    stream_fps: float | None,
    frames_fps: float | None = None,
) -> tuple[int | None, Iterator[Any]]:
    """``(total frames or None when live, the FrameSources)`` of the one input given."""
    from medirl.api import sources

    if dataset_name is not None:
        assert root is not None
        total, found = sources.dataset_sources(dataset_name, root, split)
        return total, iter(found)
    if live:
        assert video_spec is not None
        return None, iter([sources.live_source(video_spec, size, stream_fps)])
    one = (
        sources.file_source(Path(video_spec))
        if video_spec is not None
        else sources.folder_source(frames_dir, frames_fps)  # type: ignore[arg-type]
    )
    return one.total, iter([one])


def _predict_frames(
    sources: Iterator[Any],
    total: int | None,
    live: bool,
    out: Path,
    model: Any,
    start_px: tuple[float, float] | None,
    stats: Any,
) -> bool:
    """Predict every frame into ``out`` (measured in ``stats``), live fixations also to stdout as
    CSV rows.

    Returns whether an interrupt (Ctrl-C, or SIGTERM under :func:`_terminate_as_interrupt`)
    stopped it; the writers are closed either way.
    """
    from tqdm import tqdm

    from medirl.model.predict import PredictionWriter

    with (
        PredictionWriter(out, model.config.predict) as writer,
        tqdm(total=total, desc="predict", unit="frame", disable=live or None) as bar,
    ):
        if live:
            click.echo("video,frame,k,x,y,latency_ms")

        def on_frame(video: str, pred: Any, latency: float) -> None:
            bar.update(1)
            if live:
                for k, x, y in pred.fixations:
                    click.echo(f"{video},{pred.frame},{k},{x:.2f},{y:.2f},{latency * 1e3:.1f}")

        try:
            model.predict_sources(
                sources, writer, start_px=start_px, on_frame=on_frame, stats=stats
            )
        except KeyboardInterrupt:
            return True
    return False


def _summary(
    model: Any, stats: Any, cache_dir: Path | None, startup: float, wall: float
) -> dict[str, Any]:
    """The contents of OUT/predict.json; ``startup`` and ``wall`` in seconds from the command's
    start."""
    loop = wall - startup
    predictor, encoder = model.predictor, model.encoder
    frames = predictor.frames
    stages = dict(stats.stage_s)
    if encoder is not None:
        stages.update({f"encoder: {k}": v for k, v in encoder.timings.items()})
    return {
        "checkpoint": str(model.weights),
        # an ensemble's trained heads (the packaged photo variant: 6), whose maps are combined
        "heads": len(getattr(model.network, "members", [model.network])),
        "videos": len(stats.frame_sizes),
        "frames": frames,
        "dropped_frames": stats.dropped,
        "seconds": round(loop, 3),
        "startup_seconds": round(startup, 3),
        "command_seconds": round(wall, 3),
        "fps": round(frames / loop, 3) if loop > 0 else None,
        "command_fps": round(frames / wall, 3) if wall > 0 else None,
        "model_fps": round(predictor.fps, 3),
        "latency_ms": stats.latency_ms(),
        "maps": {
            v: {
                "frame_size": stats.frame_sizes[v],
                "map_size": stats.map_shapes[v],
                "scale": round(stats.frame_sizes[v][1] / stats.map_shapes[v][1], 6),
            }
            for v in stats.map_shapes
        },
        "stage_seconds": {k: round(v, 3) for k, v in stages.items()},
        # per video: durations (the card's training durations) or policy (no frame rate, or a
        # card without durations), medirl.model.dwell
        "dwell": dict(stats.dwell),
        "encoder_hash": model.encoder_hash,
        "cache": str(cache_dir) if cache_dir else None,
        "predict": model.config.predict.model_dump(mode="json"),
    }
