"""`medirl ablate`: the Table 4 variants as masked feature groups, and the brake-light claim on synthetic data."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from experiments_helpers import write_tiny_config

from medirl.cli.main import cli
from medirl.experiments.ablation import VARIANTS, ablation_config, variants
from medirl.experiments.config import load_benchmark_config
from medirl.experiments.runner import variant_config
from medirl.experiments.tables import ResultTable


def test_variants_mask_the_named_groups(tmp_path: Path) -> None:
    base = load_benchmark_config([write_tiny_config(tmp_path)])
    cfg = ablation_config(base)
    assert [m.name for m in cfg.models] == [v.name for v in VARIANTS]
    assert cfg.metrics == ["CC", "KLD", "F_beta"] and cfg.group_by == ["task"]
    got = {m.name: variant_config(cfg.medirl, m).model for m in cfg.models}
    assert got["global_X"].disabled_groups == ["Y", "Z", "G", "M", "U", "D", "S"] and not got["global_X"].use_speed
    assert got["target_XYZ"].disabled_groups == ["G", "M", "U", "D", "S"]
    assert got["lead_lane_XYZDMG"].disabled_groups == ["U", "S"]
    assert got["all_no_speed"].disabled_groups == [] and not got["all_no_speed"].use_speed
    assert got["full"].disabled_groups == [] and got["full"].use_speed
    assert got["full_no_U"].disabled_groups == ["U"] and got["full_no_U"].use_speed
    # each row adds groups to the one before (the paper's cumulative rows)
    for a, b in zip(VARIANTS[:7], VARIANTS[1:7], strict=False):
        assert a.enabled < b.enabled
    with pytest.raises(ValueError, match="unknown ablation variant"):
        variants(["nope"])


def test_ablate_dry_run(tmp_path: Path) -> None:
    config = write_tiny_config(tmp_path)
    result = CliRunner().invoke(cli, ["ablate", "--config", str(config), "--out", str(tmp_path / "out"), "--dry-run",
                                      "--variants", "full,full_no_U"])
    assert result.exit_code == 0, result.output
    plan = json.loads((tmp_path / "out" / "plan.json").read_text())
    trains = [s for s in plan["steps"] if s["kind"] == "train"]
    assert [s["target"] for s in trains] == ["full on synthetic", "full_no_U on synthetic"]
    assert "['U']" in trains[1]["detail"]


BRAKING = """
name: brake
train:
  - &s
    name: synthetic
    generate: {videos: 10, seed: 2, synthetic: {fps: 15.0, duration_s: [2.0, 2.5], drivers: 3, tasks: [braking]}}
test:
  - <<: *s
models:
  - {name: medirl, kind: medirl}
frames: all
medirl:
  maps: {sequence_length: 4}
  train: {epochs: 6, sampling: all, tensorboard: false, threads: 1, batch_sequences: 10,
          schedule: {lr_start: 0.003, lr_peak: 0.003, warmup_epochs: 0, decay_factor: 1.0}}
  eval: {bootstrap_samples: 200, auc_borji_splits: 10}
"""


@pytest.mark.slow
def test_removing_brake_lights_lowers_braking_scores(tmp_path: Path) -> None:
    """The synthetic drivers look at lit brake lights: without the U group MEDIRL must do worse on braking."""
    config = write_tiny_config(tmp_path, BRAKING)
    result = CliRunner().invoke(cli, ["ablate", "--config", str(config), "--out", str(tmp_path / "out"),
                                      "--variants", "full,full_no_U", "--no-progress"])
    assert result.exit_code == 0, result.output
    table = ResultTable.from_json(json.loads((tmp_path / "out" / "tables" / "ablation.json").read_text()))
    assert table.rows == ["full", "full_no_U"] and table.groups == ["braking", "overall"]
    for suffix in ("csv", "md", "tex"):
        assert (tmp_path / "out" / "tables" / f"ablation.{suffix}").is_file()
    cc = {r: table.value(r, "braking", "CC") for r in table.rows}
    kld = {r: table.value(r, "braking", "KLD") for r in table.rows}
    assert cc["full"] > cc["full_no_U"], (cc, kld)
    assert kld["full"] < kld["full_no_U"], (cc, kld)
