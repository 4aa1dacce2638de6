"""The inputs ``medirl predict`` and :class:`medirl.api.Model` predict on, as frame sources.

Each function returns :class:`~medirl.model.stream.FrameSource` s whose frames are decoded lazily,
one at a time (a video of any length stays in bounded memory). Bad input is a ``ValueError``
naming the file or folder.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Iterator, Sized
from pathlib import Path

import numpy as np

from medirl.core.config import MAX_FPS
from medirl.core.types import IMAGE_EXTENSIONS, Frame
from medirl.data.datasets.base import VideoFileReader, numbered_files, read_image_rgb
from medirl.model.stream import FrameSource

log = logging.getLogger(__name__)

#: File endings read as images (anything else given as a file is opened as a video): the one list.
IMAGE_SUFFIXES = IMAGE_EXTENSIONS


def file_source(path: Path) -> FrameSource:
    """A video file, or one image as a one-frame video named after the file."""
    path = Path(path)
    if path.suffix.lower() in IMAGE_SUFFIXES:
        image = read_image_rgb(path)
        one = iter([Frame(path.stem, 0, 0.0, image, [])])
        return FrameSource(path.stem, None, one, 1, kind="image")
    reader = VideoFileReader(path)
    fps = reader.fps or None

    def frames() -> Iterator[Frame]:
        try:
            for i in range(len(reader)):
                yield Frame(path.stem, i, i / fps if fps else 0.0, reader.read_rgb(i), [])
        finally:
            reader.close()

    return FrameSource(path.stem, fps, frames(), len(reader), kind="video")


def folder_source(folder: Path, fps: float | None = None) -> FrameSource:
    """The images of ``folder`` as the frames of one video named after it, at ``fps`` frames/s
    (None: no frame rate, as a folder has none of its own).

    Numbered files (``0001.png``) in number order, else by name; other files are logged and skipped.
    """
    fps = checked_fps(fps, str(folder))
    folder = Path(folder)
    numbered = numbered_files(folder, IMAGE_SUFFIXES)
    files = (
        [numbered[k] for k in sorted(numbered)]
        if numbered
        else sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    )
    if not files:
        raise ValueError(f"{folder}: no image files ({', '.join(IMAGE_SUFFIXES)})")
    others = [p.name for p in folder.iterdir() if p.is_file() and p not in files]
    if others:
        log.warning("%s: ignoring %d non-frame file(s), e.g. %s", folder, len(others), others[0])
    frames = (
        Frame(folder.name, i, i / fps if fps else 0.0, read_image_rgb(p), [])
        for i, p in enumerate(files)
    )
    return FrameSource(folder.name, fps, frames, len(files), kind="frames")


def checked_fps(fps: float | None, where: str) -> float | None:
    """``fps`` if it is a frame rate in ``(0, MAX_FPS]`` (or None), else a ``ValueError`` naming
    ``where``."""
    if fps is None:
        return None
    if not (math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise ValueError(f"{where}: expected a frame rate in (0, {MAX_FPS:g}] frames/s, got {fps}")
    return float(fps)


def path_source(path: Path, fps: float | None = None) -> FrameSource:
    """:func:`folder_source` for a folder (at ``fps``), else :func:`file_source`; a missing path
    is an error, and so is ``fps`` for a file (a video has its own rate, an image none)."""
    path = Path(path)
    if path.is_dir():
        return folder_source(path, fps)
    if not path.is_file():
        raise FileNotFoundError(f"no such video, image or frame folder: {path}")
    if fps is not None:
        raise ValueError(f"{path}: a frame rate is for a folder of frames; a file keeps its own")
    return file_source(path)


def array_source(
    name: str, images: Iterable[np.ndarray], fps: float | None = None, kind: str = "frames"
) -> FrameSource:
    """Frames given as ``[H, W, 3]`` uint8 RGB arrays, in order; each is checked as it comes."""

    def frames() -> Iterator[Frame]:
        for i, image in enumerate(images):
            array = np.asarray(image)
            if array.ndim != 3 or array.shape[2] != 3 or array.dtype != np.uint8:
                raise ValueError(
                    f"{name} frame {i}: expected an [H, W, 3] uint8 RGB array, "
                    f"got {array.dtype} {array.shape}"
                )
            yield Frame(name, i, i / fps if fps else 0.0, array, [])

    fps = checked_fps(fps, name)
    total = len(images) if isinstance(images, Sized) else None
    return FrameSource(name, fps, frames(), total, kind=kind)


def live_source(spec: str, size: tuple[int, int] | None, fps: float | None) -> FrameSource:
    """Live input: ``-`` (raw RGB24 frames of ``size = (width, height)`` on stdin), a camera index,
    or a capture device path."""
    import sys

    from medirl.data.datasets.live import capture_frames, raw_rgb_frames

    if spec == "-":
        if size is None:
            raise ValueError("raw RGB24 frames on stdin need their size WIDTHxHEIGHT")
        frames = raw_rgb_frames(sys.stdin.buffer, size, fps)
        return FrameSource("stdin", fps, frames, None, kind="live")
    target: int | str = int(spec) if spec.isdigit() else spec
    name = f"camera{spec}" if isinstance(target, int) else Path(spec).name
    frames, device_fps = capture_frames(target)
    return FrameSource(name, fps or device_fps, frames, None, kind="live")


def dataset_sources(
    name: str, root: Path, split: str | None = None
) -> tuple[int, list[FrameSource]]:
    """``(total frames, one source per video)`` of dataset loader ``name`` at ``root`` (or its
    ``split``)."""
    from medirl.data.datasets import open_dataset

    dataset = open_dataset(name, root)
    names = dataset.video_names(split)
    if not names:
        raise ValueError(f"{name} at {root}: no videos{f' in split {split}' if split else ''}")
    # each video opened once (its annotations parsed once): its length counts towards the total
    videos = [dataset.video(video) for video in names]
    sources = [
        FrameSource(
            video_name,
            getattr(video, "fps", None) or None,
            video.frames(),
            len(video),
            kind="dataset",
        )
        for video_name, video in zip(names, videos, strict=True)
    ]
    return sum(len(video) for video in videos), sources
