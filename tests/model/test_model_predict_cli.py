"""``medirl predict`` end to end with the offline encoder on a short video, an image and a
dataset."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from medirl.cli.main import cli
from medirl.core.groups import group_layout
from medirl.model.checkpoint import save_checkpoint
from medirl.model.config import ModelConfig
from medirl.model.medirl import MedirlModel
from medirl.perception.config import PerceptionConfig
from medirl.perception.encoder import config_hash


def _checkpoint(
    run: Path, encoder_hash: str | None = None, training_data: dict[str, object] | None = None
) -> Path:
    pc = PerceptionConfig()
    groups = group_layout(pc.x_channels, pc.roi_bins)
    torch.manual_seed(0)
    model = MedirlModel(ModelConfig(), groups["S"].stop, groups)
    return save_checkpoint(
        run / "best.safetensors",
        model,
        encoder_hash=encoder_hash or config_hash(pc),
        training_data=training_data,
    )


def _scene(i: int) -> np.ndarray:
    import cv2

    img = np.full((180, 320, 3), 110, np.uint8)
    img[100:] = 60
    cv2.rectangle(img, (140 + 6 * i, 92), (180 + 6 * i, 122), (200, 30, 30), -1)
    return img


@pytest.mark.slow
def test_predict_video_and_image(tmp_path: Path) -> None:
    import cv2

    _checkpoint(tmp_path / "run")
    video = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (320, 180))
    for i in range(3):
        writer.write(cv2.cvtColor(_scene(i), cv2.COLOR_RGB2BGR))
    writer.release()
    out = tmp_path / "out"
    res = CliRunner().invoke(
        cli,
        [
            "predict",
            "--checkpoint",
            str(tmp_path / "run"),
            "--video",
            str(video),
            "--out",
            str(out),
            "--set",
            "predict.fixations_per_frame=2",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "frames/s" in res.output
    with (out / "scanpath.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["video"], r["frame"], r["k"]) for r in rows] == [
        ("clip", str(f), str(k)) for f in range(3) for k in range(2)
    ]
    for f in range(3):
        m = np.load(out / "maps" / "clip" / f"{f}.npy")
        assert m.shape == (180, 320) and m.dtype == np.float32
        assert float(m.sum(dtype=np.float64)) == pytest.approx(1.0, abs=1e-5)
        assert (out / "maps" / "clip" / f"{f}.png").is_file()
    cap = cv2.VideoCapture(str(out / "clip_overlay.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 3
    cap.release()
    summary = json.loads((out / "predict.json").read_text())
    assert summary["frames"] == 3 and summary["fps"] > 0

    image = tmp_path / "street.png"
    cv2.imwrite(str(image), _scene(0))
    res = CliRunner().invoke(
        cli,
        [
            "predict",
            "--checkpoint",
            str(tmp_path / "run" / "best.safetensors"),
            "--video",
            str(image),
            "--out",
            str(tmp_path / "o2"),
            "--start",
            "5,170",
        ],
    )
    assert res.exit_code == 0, res.output
    assert np.load(tmp_path / "o2" / "maps" / "street" / "0.npy").shape == (180, 320)
    with (tmp_path / "o2" / "scanpath.csv").open() as fh:
        assert {r["video"] + r["frame"] for r in csv.DictReader(fh)} == {"street0"}


def test_predict_argument_errors(tmp_path: Path) -> None:
    ckpt = _checkpoint(tmp_path / "run", encoder_hash="0123456789abcdef")
    image = tmp_path / "a.png"
    import cv2

    cv2.imwrite(str(image), _scene(0))
    res = CliRunner().invoke(
        cli, ["predict", "--checkpoint", str(ckpt), "--out", str(tmp_path / "o")]
    )
    assert res.exit_code != 0 and "exactly one of" in res.output
    res = CliRunner().invoke(
        cli,
        [
            "predict",
            "--checkpoint",
            str(ckpt),
            "--video",
            str(image),
            "--split",
            "val",
            "--out",
            str(tmp_path / "o"),
        ],
    )
    assert res.exit_code != 0 and "--split needs --dataset" in res.output
    res = CliRunner().invoke(
        cli,
        [
            "predict",
            "--checkpoint",
            str(ckpt),
            "--video",
            str(image),
            "--start",
            "3",
            "--out",
            str(tmp_path / "o"),
        ],
    )
    assert res.exit_code != 0 and "X,Y" in res.output
    res = CliRunner().invoke(
        cli,
        ["predict", "--checkpoint", str(ckpt), "--video", str(image), "--out", str(tmp_path / "o")],
    )
    assert res.exit_code != 0 and "0123456789abcdef" in res.output


@pytest.mark.slow
def test_predict_real_photographs(tmp_path: Path, deng_root: Path) -> None:
    _checkpoint(tmp_path / "run")
    res = CliRunner().invoke(
        cli,
        [
            "predict",
            "--checkpoint",
            str(tmp_path / "run"),
            "--dataset",
            "deng2016",
            "--root",
            str(deng_root),
            "--split",
            "test",
            "--out",
            str(tmp_path / "o"),
            "--set",
            "predict.write_video=false",
        ],
    )
    assert res.exit_code == 0, res.output
    with (tmp_path / "o" / "scanpath.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    videos = {r["video"] for r in rows}
    assert videos and {r["frame"] for r in rows} == {"0"}
    for v in videos:
        m = np.load(tmp_path / "o" / "maps" / v / "0.npy")
        assert float(m.sum(dtype=np.float64)) == pytest.approx(1.0, abs=1e-5)


@pytest.mark.slow
def test_predict_dataset_from_feature_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    runner = CliRunner()
    res = runner.invoke(
        cli,
        [
            "data",
            "synth",
            "--out",
            str(tmp_path / "syn"),
            "--videos",
            "1",
            "--set",
            "synthetic.duration_s=[1,1]",
        ],
    )
    assert res.exit_code == 0, res.output
    res = runner.invoke(
        cli,
        [
            "encode",
            "--dataset",
            "synthetic",
            "--root",
            str(tmp_path / "syn"),
            "--out",
            str(tmp_path / "cache"),
        ],
    )
    assert res.exit_code == 0, res.output
    _checkpoint(tmp_path / "run")
    from medirl.data.datasets.base import IndexedDataset

    opened: list[str] = []
    video = IndexedDataset.video
    monkeypatch.setattr(
        IndexedDataset, "video", lambda self, name: (opened.append(name), video(self, name))[1]
    )
    out = tmp_path / "out"
    res = runner.invoke(
        cli,
        [
            "predict",
            "--checkpoint",
            str(tmp_path / "run"),
            "--dataset",
            "synthetic",
            "--root",
            str(tmp_path / "syn"),
            "--cache",
            str(tmp_path / "cache"),
            "--out",
            str(out),
            "--set",
            "predict.mode=sample",
            "--set",
            "predict.fixations_per_frame=1",
        ],
    )
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "predict.json").read_text())
    assert summary["cache"] == str(tmp_path / "cache") and summary["frames"] > 1
    assert len(opened) == 1  # the one video was opened once, for its length and its frames
    with (out / "scanpath.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == summary["frames"]
    video = rows[0]["video"]
    assert len(list((out / "maps" / video).glob("*.npy"))) == summary["frames"]
    assert (out / f"{video}_overlay.mp4").is_file()


def test_predict_dataset_with_a_gap_detects_each_keyframe_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Keyframes are the tracker's (every 4th frame it sees), not frame numbers: a video that skips
    a frame (e.g. a blank map) still gets each keyframe's detections once, ahead in the reader
    thread."""
    from medirl.data.datasets.base import IndexedVideo
    from medirl.perception import encoder as encoder_module

    runner = CliRunner()
    res = runner.invoke(
        cli,
        [
            "data",
            "synth",
            "--out",
            str(tmp_path / "syn"),
            "--videos",
            "1",
            "--set",
            "synthetic.duration_s=[1,1]",
        ],
    )
    assert res.exit_code == 0, res.output
    frames = IndexedVideo.frames
    monkeypatch.setattr(
        IndexedVideo,
        "frames",
        lambda self, *a, **k: (f for f in frames(self, *a, **k) if f.index != 1),
    )
    images: list[int] = []
    build = encoder_module.build_detector

    def counting(*args: object, **kwargs: object) -> object:
        detector = build(*args, **kwargs)
        detect = detector.detect
        detector.detect = lambda batch, shape: (images.append(len(batch)), detect(batch, shape))[1]  # type: ignore[method-assign]
        return detector

    monkeypatch.setattr(encoder_module, "build_detector", counting)
    out = tmp_path / "out"
    _checkpoint(tmp_path / "run")
    res = runner.invoke(
        cli,
        [
            "predict",
            "--checkpoint",
            str(tmp_path / "run"),
            "--dataset",
            "synthetic",
            "--root",
            str(tmp_path / "syn"),
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    n = json.loads((out / "predict.json").read_text())["frames"]
    assert n > 8 and sum(images) == -(
        -n // 4
    )  # one detector image per keyframe: 0, 4, 8, ... of the n frames seen


@pytest.mark.slow
def test_a_frame_folder_with_a_frame_rate_gets_the_durations_dwell(tmp_path: Path) -> None:
    """``--frames DIR --fps F``: the folder is timed like a video (fixation durations in seconds,
    predict.dwell=durations from the card's quantiles); without ``--fps`` it has no rate."""
    import cv2

    from medirl.model.dwell import duration_quantiles

    quantiles = duration_quantiles(np.full(20, 0.3))  # every fixation 0.3 s: 3 frames at 10/s
    _checkpoint(
        tmp_path / "run",
        training_data={"fixation_durations_s": {"quantiles": quantiles, "source": "events"}},
    )
    folder = tmp_path / "drive"
    folder.mkdir()
    for i in range(9):
        cv2.imwrite(str(folder / f"{i:04d}.png"), cv2.cvtColor(_scene(i), cv2.COLOR_RGB2BGR))
    for fps, dwell in ((10.0, "durations"), (None, "policy")):
        out = tmp_path / f"out-{dwell}"
        args = ["predict", "--checkpoint", str(tmp_path / "run"), "--frames", str(folder)]
        res = CliRunner().invoke(cli, [*args, "--out", str(out), *(["--fps", "10"] if fps else [])])
        assert res.exit_code == 0, res.output
        summary = json.loads((out / "predict.json").read_text())
        assert summary["dwell"] == {"drive": dwell} and summary["frames"] == 9
        with (out / "fixations.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        if fps:
            # three fixations of 3 frames each (the clock's draw), 0.3 s apiece
            assert [(r["onset_frame"], r["offset_frame"]) for r in rows] == [
                ("0", "2"),
                ("3", "5"),
                ("6", "8"),
            ]
            assert [float(r["duration_s"]) for r in rows] == pytest.approx([0.3, 0.3, 0.3])
        else:
            assert all(r["duration_s"] == "" for r in rows)
    res = CliRunner().invoke(
        cli,
        [
            "predict",
            "--checkpoint",
            str(tmp_path / "run"),
            "--video",
            str(folder / "0000.png"),
            "--out",
            str(tmp_path / "o3"),
            "--fps",
            "10",
        ],
    )
    assert res.exit_code != 0 and "--fps is for a folder of frames" in res.output
    assert not (tmp_path / "o3").exists()
    res = CliRunner().invoke(
        cli,
        [*args[:-1], str(folder), "--out", str(tmp_path / "o4"), "--fps", "nan"],
    )
    assert res.exit_code != 0 and "drive: expected a frame rate in (0, 1000]" in res.output
    assert not (tmp_path / "o4").exists()
