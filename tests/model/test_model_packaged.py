"""The model in the box: it loads, predicts without --checkpoint, and matches its card."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from medirl.cli.main import cli
from medirl.config.root import load_config
from medirl.model.checkpoint import load_checkpoint
from medirl.model.config import PredictConfig
from medirl.model.packaged import (
    DEFAULT_MODEL,
    MODELS_DIR,
    packaged_members,
    packaged_model,
    packaged_models,
    packaged_variants,
    variant_for,
)


def test_packaged_model_loads_and_matches_its_card() -> None:
    from medirl.perception.encoder import Encoder

    assert DEFAULT_MODEL in packaged_models()
    weights = packaged_model()
    folder = weights.parent
    model, card = load_checkpoint(weights)
    assert card["kind"] == "medirl" and model.kind == "medirl"
    config = load_config([folder / "config.yaml"])
    assert (
        config.data.dataset == "deng2016"
        and config.model.prior_map
        and config.model.kind == "medirl"
    )
    encoder = Encoder(config.perception)
    assert encoder.hash == card["encoder_hash"] and encoder.channels == model.feature_channels
    assert tuple(card["grid"]) == (config.perception.grid_rows, config.perception.grid_cols)
    text = (folder / "MODEL_CARD.md").read_text()
    git = re.search(r"\| revision \| ([0-9a-f]{40})", text)
    assert git is not None
    assert (
        f"hash {card['encoder_hash']}" in text
        and f"grid {card['grid'][0]}x{card['grid'][1]}" in text
    )
    data = re.search(r"(\d+) training and (\d+) validation photographs", text)
    assert data is not None
    assert (int(data[1]), int(data[2])) == (
        card["training_data"]["train_sequences"],
        card["training_data"]["val_sequences"],
    )
    assert f"best epoch | {card['extra']['epoch']} of" in text
    assert f"CC {card['metrics']['val_CC']:.3f}" in text
    with pytest.raises(FileNotFoundError, match="no packaged model 'nope'"):
        packaged_model("nope")
    assert MODELS_DIR.name == "models"


@pytest.mark.slow
def test_predict_without_checkpoint_uses_the_packaged_model(tmp_path: Path) -> None:
    import cv2

    rng = np.random.default_rng(0)
    photo = cv2.GaussianBlur(rng.integers(0, 256, (240, 320, 3), dtype=np.uint8), (0, 0), 4)
    cv2.imwrite(str(tmp_path / "street.jpg"), photo)
    out = tmp_path / "out"
    res = CliRunner().invoke(
        cli, ["predict", "--video", str(tmp_path / "street.jpg"), "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    assert (
        f"model: the packaged {DEFAULT_MODEL}, photo variant, an ensemble of 6 heads, 3 of them "
        "without the centre prior (384x512 input"
        in res.output
        and "trained on deng2016" in res.output
    )
    summary = json.loads((out / "predict.json").read_text())
    assert summary["checkpoint"] == str(packaged_model()) and summary["heads"] == 6
    packaged = yaml.safe_load((packaged_model().parent / "config.yaml").read_text())
    # the run's prediction settings; keys added since it was packaged take their defaults
    assert {k: summary["predict"][k] for k in packaged["predict"]} == packaged["predict"]
    defaults = PredictConfig().model_dump(mode="json")
    assert {k: v for k, v in summary["predict"].items() if k not in packaged["predict"]} == {
        k: defaults[k] for k in summary["predict"] if k not in packaged["predict"]
    }
    m = np.load(out / "maps" / "street" / "0.npy")
    assert m.shape == (240, 320) and m.sum() == pytest.approx(1.0, abs=1e-4) and (m >= 0).all()


def test_the_video_variant_matches_its_card_and_serves_video_input() -> None:
    from medirl.perception.encoder import Encoder

    assert packaged_variants() == ["photo", "video"]
    # the photo variant: three seeds of the default training and three without the centre
    # prior, its predictor weighing those 0.7 and sharpening (docs/results.md); the video
    # variant one head
    members = packaged_members()
    assert [p.parent.name for p in members] == [
        DEFAULT_MODEL,
        "prior-free-seed0",
        "prior-free-seed1",
        "prior-free-seed2",
        "seed1",
        "seed2",
    ]
    loaded = [load_checkpoint(p) for p in members]
    assert len({card["encoder_hash"] for _, card in loaded}) == 1
    assert [m.config.prior_map for m, _ in loaded] == [True, False, False, False, True, True]
    assert [m.irl_config.horizon for m, _ in loaded] == [3, 5, 5, 5, 3, 3]
    predict = load_config([members[0].parent / "config.yaml"]).predict
    assert (predict.prior_free_weight, predict.map_power, predict.mirror_average) == (
        0.7,
        1.2,
        True,
    )
    assert packaged_members(variant="video") == [packaged_model(variant="video")]
    weights = packaged_model(variant="video")
    assert weights.parent == MODELS_DIR / DEFAULT_MODEL / "video"
    model, card = load_checkpoint(weights)
    config = load_config([weights.parent / "config.yaml"])
    assert (config.perception.input_height, config.perception.input_width) == (192, 256)
    assert Encoder(config.perception).hash == card["encoder_hash"]
    text = (MODELS_DIR / DEFAULT_MODEL / "MODEL_CARD.md").read_text()
    section = text.split("## The video variant (`video/`)")[1]
    assert f"hash {card['encoder_hash']}" in section and "192x256 input" in section
    assert f"CC {card['metrics']['val_CC']:.3f}" in section
    for kind, variant in (
        ("video", "video"),
        ("live", "video"),
        ("frames", "video"),
        ("image", "photo"),
        ("dataset", "photo"),
        (None, "photo"),
    ):
        assert variant_for(DEFAULT_MODEL, kind) == variant, kind
    with pytest.raises(ValueError, match="unknown packaged variant 'sketch'"):
        packaged_model(variant="sketch")


@pytest.mark.slow
def test_predict_without_checkpoint_on_a_video_uses_the_video_variant(tmp_path: Path) -> None:
    """Offline: a video file gets the video variant, a photograph the photo variant, and the
    log says which."""
    import cv2

    rng = np.random.default_rng(1)
    video = tmp_path / "drive.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (320, 180))
    for _ in range(6):
        writer.write(
            cv2.GaussianBlur(rng.integers(0, 256, (180, 320, 3), dtype=np.uint8), (0, 0), 4)
        )
    writer.release()
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["predict", "--video", str(video), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert f"model: the packaged {DEFAULT_MODEL}, video variant (192x256 input" in res.output
    summary = json.loads((out / "predict.json").read_text())
    assert summary["checkpoint"] == str(packaged_model(variant="video"))
    assert summary["frames"] == 6 and summary["dwell"] == {"drive": "policy"}
    assert summary["heads"] == 1
    # the Python door: the same choice by input kind
    import medirl

    said: list[str] = []
    model = medirl.load(input_kind="video", say=said.append)
    assert "video variant" in said[0] and model.weights == packaged_model(variant="video")
    preds = list(model.predict_video(video))
    assert len(preds) == 6 and all(p.map.sum() == pytest.approx(1.0, abs=1e-4) for p in preds)
