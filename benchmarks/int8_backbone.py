"""The scene backbone quantised to int8 by ONNX Runtime: feature error and speed against float32.

    python benchmarks/int8_backbone.py [--root DENG2016] [--size 144x256] [--runs 30]

The video default's backbone (EfficientNet-Lite0 to stage 5, ``perception.runtime=onnxruntime``) is
exported as the encoder exports it (:func:`medirl.perception.runtime.export_onnx`), then quantised
statically (``onnxruntime.quantization.quantize_static``: QDQ format, int8 weights per channel,
uint8 activations, MinMax calibration) on the even-numbered half of the Deng development
photographs, resized to the input by area and normalised as the encoder does. On the other half it
prints the feature error as the reward net would see it: the relative L2 error of the stride-16 map
and of its mean pool onto the 12x15 grid, and their correlation. Then the median time of a batch of
2 frames (the sharp and blurred frame of the video encoder) for each session
(:func:`medirl.perception.runtime.cpu_session`, as the encoder runs it), alternating, on 2 threads.
The CV effect on maps needs the quantised backbone inside the encoder, which this script does not
do.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import torch


def photographs(root: Path) -> list[Path]:
    """The photographs of the Deng layout (``traffic_images/<n>.jpg``), by number."""
    files = sorted((root / "traffic_images").glob("*.jpg"), key=lambda p: int(p.stem))
    if not files:
        raise SystemExit(f"{root / 'traffic_images'}: no photographs")
    return files


def normalised(path: Path, size: tuple[int, int], mean: float, std: float) -> np.ndarray:
    """``[1, 3, h, w]`` float32, RGB, area-resized, ``(x - mean) / std``."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise SystemExit(f"{path}: not an image")
    rgb = cv2.cvtColor(
        cv2.resize(image, (size[1], size[0]), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB
    )
    x = (rgb.astype(np.float32) - mean) / std
    return np.ascontiguousarray(x.transpose(2, 0, 1)[None])


class Reader:
    """onnxruntime's calibration reader over a list of inputs."""

    def __init__(self, name: str, inputs: list[np.ndarray]) -> None:
        self.name, self.items = name, iter(inputs)

    def get_next(self) -> dict[str, np.ndarray] | None:
        x = next(self.items, None)
        return None if x is None else {self.name: x}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--root",
        type=Path,
        default=Path(os.environ.get("MEDIRL_DENG2016_ROOT", "../shared/data/deng2016-dev")),
    )
    ap.add_argument("--size", default="144x256", help="input HxW")
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    import onnxruntime as ort

    ort.set_default_logger_severity(3)  # the quantiser's notes on unused initialisers
    from onnxruntime.quantization import (
        CalibrationMethod,
        QuantFormat,
        QuantType,
        quantize_static,
    )

    from medirl.perception.backbones import build_backbone
    from medirl.perception.runtime import cpu_session, export_onnx

    h, w = (int(v) for v in args.size.split("x"))
    backbone = build_backbone("efficientnet_lite0")
    files = photographs(args.root)
    inputs = [normalised(p, (h, w), backbone.mean[0], backbone.std[0]) for p in files]
    calibration, held_out = inputs[0::2], inputs[1::2]
    with tempfile.TemporaryDirectory() as tmp:
        fp32 = str(Path(tmp) / "fp32.onnx")
        int8 = str(Path(tmp) / "int8.onnx")
        Path(fp32).write_bytes(export_onnx(backbone, (h, w)))
        quantize_static(
            fp32,
            int8,
            Reader("image", calibration),
            quant_format=QuantFormat.QDQ,
            per_channel=True,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            calibrate_method=CalibrationMethod.MinMax,
        )
        sessions = {
            k: cpu_session(Path(path).read_bytes(), args.threads)
            for k, path in (("float32", fp32), ("int8", int8))
        }
        feats = {
            k: np.concatenate([s.run(None, {"image": x})[0] for x in held_out])
            for k, s in sessions.items()
        }
        batch = np.concatenate(held_out[:2])
        times: dict[str, list[float]] = {k: [] for k in sessions}
        for s in sessions.values():
            s.run(None, {"image": batch})  # warm-up
        for _ in range(args.runs):
            for k, s in sessions.items():
                tic = time.perf_counter()
                s.run(None, {"image": batch})
                times[k].append(time.perf_counter() - tic)
        sizes = {k: os.path.getsize(p) for k, p in (("float32", fp32), ("int8", int8))}
    f, q = feats["float32"], feats["int8"]
    grid = (12, 15)
    fg = torch.nn.functional.adaptive_avg_pool2d(torch.from_numpy(f), grid).numpy()
    qg = torch.nn.functional.adaptive_avg_pool2d(torch.from_numpy(q), grid).numpy()

    def rel(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.linalg.norm(b - a) / np.linalg.norm(a))

    def corr(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])

    print(
        f"{len(calibration)} calibration and {len(held_out)} held-out photographs at {h}x{w}, "
        f"{args.threads} threads, {args.runs} timed runs\n"
    )
    print("| | float32 | int8 |")
    print("|---|---:|---:|")
    print(f"| model file (MB) | {sizes['float32'] / 1e6:.1f} | {sizes['int8'] / 1e6:.1f} |")
    med = {k: 1e3 * float(np.median(v)) for k, v in times.items()}
    print(f"| batch of 2, median ms | {med['float32']:.2f} | {med['int8']:.2f} |")
    print(f"| stride-16 map: relative L2 error | - | {rel(f, q):.4f} |")
    print(f"| stride-16 map: correlation | - | {corr(f, q):.5f} |")
    print(f"| 12x15 grid: relative L2 error | - | {rel(fg, qg):.4f} |")
    print(f"| 12x15 grid: correlation | - | {corr(fg, qg):.5f} |")
    print(f"\nint8 / float32 time: {med['int8'] / med['float32']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
