"""``medirl ablate``: the paper's supplementary ablation table, MEDIRL retrained with inputs masked.

Each variant is MEDIRL with ``model.disabled_groups`` (channels zeroed at the reward net
input, :func:`medirl.perception.features.group_mask`), ``model.use_task`` (the driving task's
one-hot maps) and ``model.use_speed``. The paper masks maps by setting them to zero; its 11
rows map to the encoder's groups as below (docs/method.md, "Ablation", says why). ``X``, the
scene backbone's features ("global image"), is in every row: row 11, the full model, is row 10
plus speed, and row 10 does not name it, so the paper's rows 2-10 keep it.

=========================  ===========================  ================================================
variant                    input                        paper row
=========================  ===========================  ================================================
row01_global_image         X                            1 global image
row02_non_target           X Y                          2 non target
row03_target_non_target    X Y Z                        3 target + non target
row04_distance             X Y Z D                      4 = 3 + distance
row05_lead_lane            X M U G                      5 lead vehicle + lane
row06_lane_lead            X Y Z G M U                  6 = 3 + lane + lead vehicle
row07_distance             X Y Z G M U D                7 = 6 + distance
row08_lane_task            X Y Z D G S, task            8 target + non target + distance + lane + driving task
row09_lead_task            X Y Z D M U S, task          9 target + non target + distance + lead vehicle + task
row10_no_speed             X Y Z D G M U S, task        10 target + non target + distance + lane + lead + task
row11_full                 every group, task, speed     11 = 10 + speed (full MEDIRL)
check_no_brake_lights      row 11 without U             (ours) the brake-light check
=========================  ===========================  ================================================

Groups: ``Y`` instance features of every detection (non target), ``Z`` the same amplified by
nearness (target), ``D`` nearness (distance), ``G`` ego lane, ``M`` lead vehicle with ``U`` its
brake lights, ``S`` the traffic signal, which with the lane change decides the driving task
``f_task(c, I_signal)``, so it belongs to the task. ``full`` and ``full_no_U``, the names
before these rows, still select rows 11 and the check.

A single training run is a noisy estimate: on the synthetic world two runs that differ only
in the training seed can differ by 0.15 in CC (docs/results.md, Ablation). With ``seeds``
> 1 every variant is trained once per seed (rows ``<variant>@seed<k>``, ``train.seed=k``)
and :func:`pooled_table` scores each variant on the frames of all its seeds together: every
cell is the mean over seeds and frames, its interval a bootstrap over videos.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import pandas as pd

from medirl.experiments.config import BenchmarkConfig, ModelSpec
from medirl.experiments.tables import OVERALL, ResultTable, benchmark_table

GROUPS: tuple[str, ...] = ("X", "Y", "Z", "G", "M", "U", "D", "S")


@dataclass(frozen=True)
class Variant:
    name: str
    enabled: frozenset[str]
    use_task: bool
    use_speed: bool
    paper_row: str

    @property
    def disabled(self) -> list[str]:
        return [g for g in GROUPS if g not in self.enabled]

    def model_spec(self, seed: int | None = None) -> ModelSpec:
        """The benchmark row of this variant; with ``seed``, named ``<name>@seed<seed>`` and trained with it."""
        sets = [f"model.disabled_groups=[{','.join(self.disabled)}]", f"model.use_task={str(self.use_task).lower()}",
                f"model.use_speed={str(self.use_speed).lower()}"]
        if seed is None:
            return ModelSpec(name=self.name, kind="medirl", set=sets)
        return ModelSpec(name=f"{self.name}{SEED_TAG}{seed}", kind="medirl", set=[*sets, f"train.seed={seed}"])


def _v(name: str, groups: str, task: bool, speed: bool, row: str) -> Variant:
    return Variant(name, frozenset(groups), task, speed, row)


VARIANTS: tuple[Variant, ...] = (
    _v("row01_global_image", "X", False, False, "1: global image"),
    _v("row02_non_target", "XY", False, False, "2: non target"),
    _v("row03_target_non_target", "XYZ", False, False, "3: target + non target"),
    _v("row04_distance", "XYZD", False, False, "4: target + non target + distance"),
    _v("row05_lead_lane", "XMUG", False, False, "5: lead vehicle + lane"),
    _v("row06_lane_lead", "XYZGMU", False, False, "6: target + non target + lane + lead vehicle"),
    _v("row07_distance", "XYZGMUD", False, False, "7: target + non target + distance + lane + lead vehicle"),
    _v("row08_lane_task", "XYZDGS", True, False, "8: target + non target + distance + lane + driving task"),
    _v("row09_lead_task", "XYZDMUS", True, False, "9: target + non target + distance + lead vehicle + driving task"),
    _v("row10_no_speed", "XYZDGMUS", True, False,
       "10: target + non target + distance + lane + lead vehicle + driving task"),
    _v("row11_full", "XYZDGMUS", True, True, "11: row 10 + speed (full MEDIRL)"),
    _v("check_no_brake_lights", "XYZDGMS", True, True, "row 11 without the brake lights (ours)"),
)
#: the variants' names before they followed the paper's rows
ALIASES = {"full": "row11_full", "full_no_U": "check_no_brake_lights"}
SEED_TAG = "@seed"
#: Metrics of the paper's ablation table.
ABLATION_METRICS: tuple[str, ...] = ("CC", "KLD", "F_beta")


def variants(names: Sequence[str] | None = None) -> list[Variant]:
    """The named variants (all when None), in table order; unknown names are an error listing the valid ones."""
    if not names:
        return list(VARIANTS)
    known = {v.name: v for v in VARIANTS}
    wanted = {ALIASES.get(n, n) for n in names}
    unknown = [n for n in names if ALIASES.get(n, n) not in known]
    if unknown:
        raise ValueError(f"unknown ablation variant(s) {', '.join(unknown)}; known: {', '.join(known)}")
    return [v for v in VARIANTS if v.name in wanted]


def ablation_config(base: BenchmarkConfig, names: Sequence[str] | None = None, seeds: int = 1) -> BenchmarkConfig:
    """``base`` with its models replaced by the ablation variants (``seeds`` runs each), Table 4 metrics, by task."""
    if seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    chosen = variants(names)
    models = ([v.model_spec() for v in chosen] if seeds == 1
              else [v.model_spec(base.medirl.train.seed + k) for v in chosen for k in range(seeds)])
    return BenchmarkConfig.model_validate({
        **base.model_dump(mode="json"),
        "name": f"{base.name} ablation",
        "models": [m.model_dump(mode="json") for m in models],
        "metrics": list(ABLATION_METRICS),
        "group_by": ["task"],
        "cross_dataset": False,
    })


def variant_of(model: str) -> str:
    """The variant of a benchmark row: ``full@seed3`` -> ``full``."""
    return model.split(SEED_TAG, 1)[0]


def pooled_table(frames: pd.DataFrame, metrics: Sequence[str], order: Sequence[str], title: str,
                 n_boot: int, level: float, seed: int) -> ResultTable:
    """Rows the variants in ``order``, each over the frames of all its seeds; notes give the per-seed overall values."""
    pooled = frames.assign(model=frames["model"].astype(str).map(variant_of))
    table = benchmark_table(pooled, metrics, "task", list(order), title, n_boot, level, seed)
    runs = frames.groupby("model", sort=False)[list(metrics)].mean()
    for v in order:
        mine = [m for m in runs.index if variant_of(str(m)) == v]
        if len(mine) > 1:
            per_seed = ", ".join(f"{metric} " + "/".join(f"{runs.loc[m, metric]:.3f}" for m in mine)
                                 for metric in metrics)
            table.notes.append(f"{v}: {len(mine)} seeds, {OVERALL} per seed: {per_seed}")
    return table
