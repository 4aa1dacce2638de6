"""The feature cache: a zarr v3 store of encoded frames, keyed by encoder config, video and frame.

Layout (``CACHE`` is a folder)::

    CACHE/zarr.json                       root group, attrs {"format": "medirl-features", "version": 1}
    CACHE/<hash>/                         one encoder config (16 hex digits, see encoder.config_hash);
                                          attrs: groups, channels, grid and the full perception config
    CACHE/<hash>/<video>/                 one video; attrs {"video", "frames", "chunk_frames", "complete"}
        H, L          [T, C, n, m]  float16 (or float32)   chunks of ``chunk_frames`` frames
        task, lane_change [T] int64, speed_kmh [T] float32 (NaN = unknown), signal [T] bool
        done          [K] uint8, one chunk file per entry: 1 once chunk k's data is written
        crc           [K] uint32: CRC-32 of chunk k's bytes (all arrays), written before ``done``

A chunk of frames is encoded independently of the others: the per-video trackers are
reset and first run over ``warmup_frames`` frames before the chunk (not stored), so an
interrupted or distributed run writes the same bytes as a single uninterrupted one.
Writes are chunk files written atomically by zarr; ``done[k]`` is set only after the
chunk's data and CRC, and ``complete`` only after every chunk, so a killed run leaves no
chunk marked done that is not fully written. On resume each done chunk is verified
against its CRC (re-encoded on mismatch) and the rest encoded.

Changing any feature-relevant config value changes the hash, so features of different
encoders never mix. Video names are stored with ``/`` escaped as ``%2F``.
"""

from __future__ import annotations

import logging
import shutil
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import zarr

from medirl.data.types import Dataset, Frame, Video
from medirl.perception.features import FeatureStack

log = logging.getLogger(__name__)

FORMAT = "medirl-features"
VERSION = 1
_SCALARS = {"task": np.int64, "lane_change": np.int64, "speed_kmh": np.float32, "signal": np.bool_}


def video_key(name: str) -> str:
    """Group name of a video inside a config group (``%`` and ``/`` escaped)."""
    if not name:
        raise ValueError("feature cache: empty video name")
    return name.replace("%", "%25").replace("/", "%2F")


def _chunk_crc(arrays: dict[str, np.ndarray]) -> int:
    crc = 0
    for key in sorted(arrays):
        crc = zlib.crc32(np.ascontiguousarray(arrays[key]).tobytes(), crc)
    return crc & 0xFFFFFFFF


@dataclass(frozen=True)
class CacheLayout:
    """How frames are chunked: ``chunk_frames`` per chunk, ``warmup_frames`` replayed before each."""

    chunk_frames: int = 64
    warmup_frames: int = 8

    def chunks(self, n_frames: int) -> list[tuple[int, int]]:
        return [(s, min(s + self.chunk_frames, n_frames)) for s in range(0, n_frames, self.chunk_frames)]


def open_root(path: str | Path, mode: str = "a") -> zarr.Group:
    """The cache's root group (created with its format attributes in mode ``a``)."""
    path = Path(path)
    if mode == "r":
        if not (path / "zarr.json").is_file():
            raise FileNotFoundError(f"feature cache {path}: no zarr.json (not a feature cache)")
        root = zarr.open_group(str(path), mode="r")
    else:
        root = zarr.open_group(str(path), mode="a")
        if root.attrs.get("format") is None:
            root.attrs.update({"format": FORMAT, "version": VERSION})
    if root.attrs.get("format") != FORMAT:
        raise ValueError(f"feature cache {path}: not a medirl feature store (format={root.attrs.get('format')!r})")
    return root


class CacheWriter:
    """Writes one encoder's features into a cache; resumable, safe for one writer per video."""

    def __init__(self, path: str | Path, encoder: Any, layout: CacheLayout | None = None, dtype: str = "float16") -> None:
        from medirl.perception.encoder import describe

        self.path = Path(path)
        self.encoder = encoder
        self.layout = layout or CacheLayout()
        self.dtype = np.dtype(dtype)
        root = open_root(self.path, "a")
        self.group = root.require_group(encoder.hash)
        info = describe(encoder)
        info["cache"] = {"chunk_frames": self.layout.chunk_frames, "warmup_frames": self.layout.warmup_frames,
                         "dtype": self.dtype.name}
        if "channels" not in self.group.attrs:
            self.group.attrs.update(info)
        elif self.group.attrs.get("cache") != info["cache"]:
            raise ValueError(f"feature cache {self.path}/{encoder.hash}: written with {self.group.attrs.get('cache')}, "
                             f"not {info['cache']}; use a new cache folder")

    def is_complete(self, video: str) -> bool:
        key = video_key(video)
        if key not in self.group:
            return False
        return bool(self.group[key].attrs.get("complete", False))

    def _video_group(self, name: str, n_frames: int) -> zarr.Group:
        key = video_key(name)
        c, (n, m) = self.encoder.channels, self.encoder.grid
        n_chunks = len(self.layout.chunks(n_frames))
        try:
            g = self.group[key] if key in self.group else None
            if g is not None and (g.attrs.get("frames") != n_frames or g["H"].shape != (n_frames, c, n, m)
                                  or g["done"].shape != (n_chunks,)):
                raise ValueError("shape mismatch")
        except Exception as exc:  # half-created group of a killed run, or a different video length
            log.warning("feature cache: rebuilding video %s (%s)", name, exc)
            shutil.rmtree(self.path / self.encoder.hash / key, ignore_errors=True)
            g = None
        if g is not None:
            return g
        g = self.group.create_group(key)
        cf = self.layout.chunk_frames
        for arr in ("H", "L"):
            g.create_array(arr, shape=(n_frames, c, n, m), chunks=(cf, c, n, m), dtype=self.dtype, fill_value=0)
        for arr, dt in _SCALARS.items():
            g.create_array(arr, shape=(n_frames,), chunks=(cf,), dtype=dt, fill_value=0)
        g.create_array("done", shape=(n_chunks,), chunks=(1,), dtype=np.uint8, fill_value=0)
        g.create_array("crc", shape=(n_chunks,), chunks=(1,), dtype=np.uint32, fill_value=0)
        g.attrs.update({"video": name, "frames": n_frames, "chunk_frames": cf, "complete": False})
        return g

    def _verified(self, g: zarr.Group, k: int, start: int, stop: int) -> bool:
        try:
            if int(g["done"][k]) != 1:
                return False
            data = {a: g[a][start:stop] for a in ("H", "L", *_SCALARS)}
            return _chunk_crc(data) == int(g["crc"][k])
        except Exception:  # unreadable chunk: not done
            return False

    def encode_video(self, video: Video, progress: Any = None) -> int:
        """Encode the chunks of ``video`` not yet in the cache; returns frames encoded now."""
        n_frames = len(video)
        if n_frames == 0:
            raise ValueError(f"video {video.name!r} has no frames")
        if self.is_complete(video.name):
            return 0
        g = self._video_group(video.name, n_frames)
        encoded = 0
        for k, (start, stop) in enumerate(self.layout.chunks(n_frames)):
            if self._verified(g, k, start, stop):
                if progress is not None:
                    progress.update(stop - start)
                continue
            data = self.encode_chunk(video, start, stop)
            for arr, values in data.items():
                g[arr][start:stop] = values
            g["crc"][k] = _chunk_crc(data)
            g["done"][k] = 1
            encoded += stop - start
            if progress is not None:
                progress.update(stop - start)
        g.attrs["complete"] = True
        return encoded

    def encode_chunk(self, video: Video, start: int, stop: int) -> dict[str, np.ndarray]:
        """Frames ``start:stop`` of ``video`` after a reset and ``warmup_frames`` frames of warm-up."""
        enc = self.encoder
        first = max(0, start - self.layout.warmup_frames)
        enc.reset()
        bs = enc.config.batch_size
        parts: dict[str, list[np.ndarray]] = {a: [] for a in ("H", "L", *_SCALARS)}
        batch: list[Frame] = []

        def flush() -> None:
            stack = enc.encode_frames(batch)
            keep = np.array([f.index >= start for f in batch])
            parts["H"].append(stack.H.numpy()[keep].astype(self.dtype))
            parts["L"].append(stack.L.numpy()[keep].astype(self.dtype))
            for arr, dt in _SCALARS.items():
                parts[arr].append(getattr(stack, arr).numpy()[keep].astype(dt))

        # the warm-up and the chunk go through in separate batches, so the chunk's batches are
        # the same whatever came before it
        for frame in video.frames(range(first, stop)):
            batch.append(frame)
            if len(batch) == bs or frame.index == start - 1:
                flush()
                batch = []
        if batch:
            flush()
        return {a: np.concatenate(v) for a, v in parts.items()}

    def encode_dataset(self, dataset: Dataset, videos: Iterable[str], progress: Any = None) -> int:
        total = 0
        for name in videos:
            total += self.encode_video(dataset.video(name), progress)
        return total


def shard(names: Sequence[str], rank: int, world: int) -> list[str]:
    """The videos rank ``rank`` of ``world`` encodes: every ``world``-th of the sorted names."""
    if not 0 <= rank < world:
        raise ValueError(f"rank {rank} not in [0, {world})")
    return sorted(names)[rank::world]


class FeatureCache:
    """Reads feature stacks for training: ``FeatureCache(path).read(video, frames)``.

    ``config_hash`` picks the encoder when the store holds several (required then).
    Decoded chunks of the most recent videos are kept in memory (``max_cached_chunks``).
    """

    def __init__(self, path: str | Path, config_hash: str | None = None, max_cached_chunks: int = 64) -> None:
        self.path = Path(path)
        root = open_root(self.path, "r")
        hashes = sorted(k for k, _ in root.groups())
        if config_hash is None:
            if len(hashes) != 1:
                raise ValueError(f"feature cache {self.path}: holds {len(hashes)} encoder configs "
                                 f"({', '.join(hashes) or 'none'}); pass config_hash")
            config_hash = hashes[0]
        if config_hash not in hashes:
            raise KeyError(f"feature cache {self.path}: no features for encoder config {config_hash} "
                           f"(has {', '.join(hashes) or 'none'}); run medirl encode with that config")
        self.hash = config_hash
        self.group = root[config_hash]
        attrs = self.group.attrs
        self.groups = {k: slice(int(v[0]), int(v[1])) for k, v in attrs["groups"].items()}
        self.channels = int(attrs["channels"])
        self.grid = tuple(attrs["grid"])
        self._videos: dict[str, zarr.Group] = {}
        self._chunks: dict[tuple[str, str, int], np.ndarray] = {}
        self._max = max_cached_chunks

    def videos(self) -> list[str]:
        """Names of the completely encoded videos."""
        out = []
        for _, g in self.group.groups():
            if g.attrs.get("complete"):
                out.append(str(g.attrs["video"]))
        return sorted(out)

    def _video(self, name: str) -> zarr.Group:
        g = self._videos.get(name)
        if g is None:
            key = video_key(name)
            if key not in self.group:
                raise KeyError(f"feature cache {self.path}/{self.hash}: video {name!r} not encoded")
            g = self.group[key]
            if not g.attrs.get("complete"):
                raise KeyError(f"feature cache {self.path}/{self.hash}: video {name!r} only partly encoded "
                               "(rerun medirl encode to finish it)")
            self._videos[name] = g
        return g

    def n_frames(self, video: str) -> int:
        return int(self._video(video).attrs["frames"])

    def _chunk(self, video: str, g: zarr.Group, arr: str, k: int, cf: int) -> np.ndarray:
        key = (video, arr, k)
        hit = self._chunks.get(key)
        if hit is None:
            hit = np.asarray(g[arr][k * cf:(k + 1) * cf])
            if len(self._chunks) >= self._max:
                self._chunks.pop(next(iter(self._chunks)))
            self._chunks[key] = hit
        return hit

    def _take(self, video: str, g: zarr.Group, arr: str, frames: np.ndarray, cf: int) -> np.ndarray:
        ks = frames // cf
        parts = []
        for k in np.unique(ks):
            chunk = self._chunk(video, g, arr, int(k), cf)
            parts.append((np.flatnonzero(ks == k), chunk[frames[ks == k] - k * cf]))
        first = parts[0][1]
        out = np.empty((len(frames),) + first.shape[1:], dtype=first.dtype)
        for idx, values in parts:
            out[idx] = values
        return out

    def read(self, video: str, frames: Sequence[int] | np.ndarray) -> FeatureStack:
        """The stacks of ``frames`` (0-based indices, any order) of ``video``: ``[B, C, n, m]`` float32."""
        g = self._video(video)
        idx = np.asarray(frames, dtype=np.int64).reshape(-1)
        total = int(g.attrs["frames"])
        if len(idx) == 0:
            raise ValueError("FeatureCache.read: no frames requested")
        if idx.min() < 0 or idx.max() >= total:
            raise IndexError(f"feature cache: video {video!r} has frames 0..{total - 1}, asked for {idx.min()}..{idx.max()}")
        cf = int(g.attrs["chunk_frames"])
        data = {a: self._take(video, g, a, idx, cf) for a in ("H", "L", *_SCALARS)}
        return FeatureStack(
            H=torch.from_numpy(data["H"].astype(np.float32)), L=torch.from_numpy(data["L"].astype(np.float32)),
            groups=dict(self.groups), task=torch.from_numpy(data["task"]),
            speed_kmh=torch.from_numpy(data["speed_kmh"]), lane_change=torch.from_numpy(data["lane_change"]),
            signal=torch.from_numpy(data["signal"]),
        )

    def nbytes_per_frame(self) -> float:
        """Stored (compressed) bytes per frame over the whole config group."""
        folder = self.path / self.hash
        size = sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
        frames = sum(int(g.attrs["frames"]) for _, g in self.group.groups())
        return size / max(frames, 1)

