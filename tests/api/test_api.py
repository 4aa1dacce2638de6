"""The Python door (docs/api.md): light to import; the command's maps, fixations and scores."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import medirl
from medirl.cli.main import cli

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "model"))
from test_model_predict_cli import _checkpoint, _scene  # noqa: E402

Rows = list[tuple[int, float, float]]


def _cli_fixations(out: Path) -> dict[tuple[str, int], Rows]:
    got: dict[tuple[str, int], Rows] = {}
    with (out / "scanpath.csv").open() as fh:
        for row in csv.DictReader(fh):
            got.setdefault((row["video"], int(row["frame"])), []).append(
                (int(row["k"]), float(row["x"]), float(row["y"]))
            )
    return got


def _rows(p: medirl.Prediction) -> Rows:
    """The prediction's fixations as scanpath.csv writes them (two decimals)."""
    return [(int(k), round(x, 2), round(y, 2)) for k, x, y in p.fixations.itertuples(index=False)]


def test_import_medirl_loads_neither_numpy_nor_torch() -> None:
    heavy = "('numpy', 'torch', 'pandas', 'medirl.api')"
    code = f"import sys, medirl, medirl.cli.main; print([m for m in {heavy} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    assert medirl.load is medirl.api.load and medirl.evaluate is medirl.api.evaluate
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        medirl.nope  # noqa: B018


@pytest.mark.slow
def test_api_and_cli_give_identical_maps_on_a_real_photograph(
    tmp_path: Path, deng_root: Path
) -> None:
    photo = deng_root / "traffic_images" / "1.jpg"
    res = CliRunner().invoke(
        cli,
        [
            "predict",
            "--video",
            str(photo),
            "--out",
            str(tmp_path / "o"),
            "--set",
            "predict.write_video=false",
        ],
    )
    assert res.exit_code == 0, res.output
    lines: list[str] = []
    model = medirl.load(say=lines.append)  # the packaged model, as the command without --checkpoint
    assert len(lines) == 1 and lines[0] in res.output and "packaged deng2016-drivers" in lines[0]
    p = model.predict_image(photo)
    assert p.map.dtype == np.float32 and p.map.shape == (768, 1024) == p.frame_size
    assert p.scale == 1.0 and float(p.map.sum(dtype=np.float64)) == pytest.approx(1.0, abs=1e-5)
    assert np.array_equal(p.map, np.load(tmp_path / "o" / "maps" / "1" / "0.npy"))
    assert list(p.fixations.columns) == ["k", "x", "y"]
    assert _rows(p) == _cli_fixations(tmp_path / "o")[("1", 0)]
    # the same photograph as an array: the same map
    from medirl.data.datasets.base import read_image_rgb

    assert np.array_equal(model.predict_image(read_image_rgb(photo)).map, p.map)


@pytest.mark.slow
def test_api_and_cli_give_identical_maps_on_a_video(tmp_path: Path) -> None:
    import cv2

    run = tmp_path / "run"
    _checkpoint(run)
    video = tmp_path / "clip.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (320, 180))
    for i in range(4):
        writer.write(cv2.cvtColor(_scene(i), cv2.COLOR_RGB2BGR))
    writer.release()
    sets = ["predict.fixations_per_frame=2", "perception.batch_size=3"]
    args = [
        "predict",
        "--checkpoint",
        str(run),
        "--video",
        str(video),
        "--out",
        str(tmp_path / "o"),
    ]
    res = CliRunner().invoke(cli, args + [a for s in sets for a in ("--set", s)])
    assert res.exit_code == 0, res.output
    model = medirl.load(
        run, overrides={"predict.fixations_per_frame": 2, "perception.batch_size": 3}
    )
    assert model.config.predict.fixations_per_frame == 2
    stream = model.predict_video(video)
    assert iter(stream) is stream  # a generator: frames come one by one
    preds = list(stream)
    cli_fix = _cli_fixations(tmp_path / "o")
    assert [(p.video, p.frame) for p in preds] == [("clip", f) for f in range(4)]
    summary = json.loads((tmp_path / "o" / "predict.json").read_text())
    for p in preds:
        assert np.array_equal(p.map, np.load(tmp_path / "o" / "maps" / "clip" / f"{p.frame}.npy"))
        assert _rows(p) == cli_fix[("clip", p.frame)] and len(p.fixations) == 2
        assert list(p.map.shape) == summary["maps"]["clip"]["map_size"]
        assert p.frame_size == (180, 320) and p.latency_s > 0
    # frames in memory are a video too, with frame-size maps; leaving the stream early is allowed
    first = next(iter(model.predict_video([_scene(i) for i in range(4)], name="mem")))
    assert first.video == "mem" and first.map.shape == (180, 320)
    with pytest.raises(ValueError, match=r"mem frame 0: expected an \[H, W, 3\] uint8"):
        list(model.predict_video([np.zeros((4, 4))], name="mem"))
    with pytest.raises(FileNotFoundError, match="no such video"):
        model.predict_video(tmp_path / "missing.mp4")
    with pytest.raises(ValueError, match="not an image file"):
        model.predict_image(video)


def test_load_refuses_features_that_do_not_fit_and_names_the_key(tmp_path: Path) -> None:
    run = tmp_path / "run"
    _checkpoint(run, encoder_hash="0123456789abcdef")
    with pytest.raises(ValueError, match="0123456789abcdef.*training run's perception config"):
        medirl.load(run)
    with pytest.raises(ValueError, match="predict.nope"):
        medirl.load(run, overrides=["predict.nope=1"])


def _maps_and_fixations(
    folder: Path, rng: np.random.Generator
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], pd.DataFrame]:
    pred, gt, rows = {}, {}, []
    for v in ("a", "b"):
        for f in range(3):
            name = f"{v}/{f}"
            pred[name] = rng.random((30, 40))
            gt[name] = rng.random((60, 80)) ** 4
            rows += [
                {"frame": name, "x": float(x), "y": float(y), "video": v}
                for x, y in zip(rng.uniform(0, 80, 5), rng.uniform(0, 60, 5), strict=True)
            ]
    for side, maps in (("pred", pred), ("gt", gt)):
        for name, m in maps.items():
            (folder / side / name).parent.mkdir(parents=True, exist_ok=True)
            np.save(folder / side / f"{name}.npy", m)
    table = pd.DataFrame(rows)
    table.to_csv(folder / "FIX.csv", index=False)
    return pred, gt, table


def test_evaluate_gives_the_commands_scores_on_folders_and_on_arrays(
    tmp_path: Path, rng: np.random.Generator
) -> None:
    pred, gt, table = _maps_and_fixations(tmp_path, rng)
    res = CliRunner().invoke(
        cli,
        [
            "evaluate",
            "--pred",
            str(tmp_path / "pred"),
            "--gt",
            str(tmp_path / "gt"),
            "--fixations",
            str(tmp_path / "FIX.csv"),
            "--json",
            str(tmp_path / "e.json"),
        ],
    )
    assert res.exit_code == 0, res.output
    expected = json.loads((tmp_path / "e.json").read_text())
    on_files = medirl.evaluate(tmp_path / "pred", tmp_path / "gt", tmp_path / "FIX.csv")
    in_memory = medirl.evaluate(pred, gt, table)
    for result in (on_files, in_memory):
        got = json.loads(json.dumps(result.to_json()))
        assert got["metrics"] == expected["metrics"] and got["per_frame"] == expected["per_frame"]
        assert set(got["metrics"]) == {
            "CC",
            "KLD",
            "SIM",
            "NSS",
            "AUC_Judd",
            "AUC_Borji",
            "sAUC",
            "IG",
            "F_beta",
        }
    maps_only = medirl.evaluate(pred, gt, overrides={"eval.f_beta_squared": 1.0})
    assert "NSS" not in maps_only.means() and maps_only.conventions["F_beta"]["beta_squared"] == 1.0
    with pytest.raises(ValueError, match="missing in"):
        medirl.evaluate({"a/0": pred["a/0"]}, gt)
    with pytest.raises(ValueError, match="relative name"):
        medirl.evaluate({"../x": pred["a/0"]}, gt)


def test_overrides_may_be_a_mapping_of_python_values() -> None:
    from medirl.api.model import _override_list
    from medirl.config.root import load_config

    sets = _override_list(
        {
            "predict.map_size": "frame",
            "eval.f_beta_squared": 0.3,
            "predict.write_png": False,
            "data.map_size": [36, 64],
        }
    )
    cfg = load_config([], sets)
    assert cfg.predict.map_size == "frame" and cfg.eval.f_beta_squared == 0.3
    assert cfg.predict.write_png is False
    assert list(cfg.data.map_size) == [36, 64]
    assert _override_list(["irl.horizon=40"]) == ["irl.horizon=40"]


def test_a_frame_folder_takes_a_frame_rate_and_a_file_keeps_its_own(tmp_path: Path) -> None:
    import cv2

    from medirl.api.sources import array_source, folder_source, path_source

    folder = tmp_path / "clip"
    folder.mkdir()
    for i in range(3):
        cv2.imwrite(str(folder / f"{i}.png"), np.full((8, 10, 3), 40 * i, np.uint8))
    timed = path_source(folder, 25.0)
    assert timed.fps == 25.0 and timed.kind == "frames"
    assert [f.timestamp for f in timed.frames] == pytest.approx([0.0, 0.04, 0.08])
    assert folder_source(folder).fps is None
    with pytest.raises(ValueError, match="a frame rate is for a folder of frames"):
        path_source(folder / "0.png", 25.0)
    for bad in (float("nan"), 0.0, -5.0, float("inf")):
        with pytest.raises(ValueError, match=r"clip: expected a frame rate in \(0, "):
            folder_source(folder, bad)
    with pytest.raises(ValueError, match=r"arrays: expected a frame rate"):
        array_source("arrays", [], fps=float("nan"))
