"""``medirl ablate``: the paper's Table 4, MEDIRL retrained with feature groups masked.

Each variant is MEDIRL with ``model.disabled_groups`` (channels zeroed at the reward net
input, :func:`medirl.perception.features.group_mask`) and ``model.use_speed``. Our mapping
of the paper's rows to the encoder's groups (``X`` scene, ``Y`` instance / non-target
objects, ``Z`` depth-amplified instance / target objects, ``G`` ego lane, ``M`` lead
vehicle, ``U`` brake lights, ``D`` nearness, ``S`` traffic signal), cumulative as in the
paper, plus the one-group-removed check of the brake lights:

==================  =========================  ==========================================
variant             enabled groups             paper row
==================  =========================  ==========================================
global_X            X                          global image only
nontarget_XY        X Y                        non-target
target_XYZ          X Y Z                      target + non-target
distance_XYZD       X Y Z D                    + distance
lead_lane_XYZDMG    X Y Z D M G                lead vehicle + lane
brake_XYZDMGU       X Y Z D M G U              + brake lights
all_no_speed        X Y Z D M G U S            + traffic signal (full model without speed)
full                every group, with speed    full model with speed
full_no_U           every group but U, speed   (ours) full model without brake lights
==================  =========================  ==========================================
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from medirl.experiments.config import BenchmarkConfig, ModelSpec

GROUPS: tuple[str, ...] = ("X", "Y", "Z", "G", "M", "U", "D", "S")


@dataclass(frozen=True)
class Variant:
    name: str
    enabled: frozenset[str]
    use_speed: bool
    paper_row: str

    @property
    def disabled(self) -> list[str]:
        return [g for g in GROUPS if g not in self.enabled]

    def model_spec(self) -> ModelSpec:
        return ModelSpec(name=self.name, kind="medirl", set=[
            f"model.disabled_groups=[{','.join(self.disabled)}]", f"model.use_speed={str(self.use_speed).lower()}"])


def _v(name: str, groups: str, speed: bool, row: str) -> Variant:
    return Variant(name, frozenset(groups), speed, row)


VARIANTS: tuple[Variant, ...] = (
    _v("global_X", "X", False, "global image only"),
    _v("nontarget_XY", "XY", False, "non-target"),
    _v("target_XYZ", "XYZ", False, "target + non-target"),
    _v("distance_XYZD", "XYZD", False, "+ distance"),
    _v("lead_lane_XYZDMG", "XYZDMG", False, "lead vehicle + lane"),
    _v("brake_XYZDMGU", "XYZDMGU", False, "+ brake lights"),
    _v("all_no_speed", "XYZDMGUS", False, "+ traffic signal (full model without speed)"),
    _v("full", "XYZDMGUS", True, "full model with speed"),
    _v("full_no_U", "XYZDMGS", True, "full model without brake lights (ours)"),
)
#: Metrics of the paper's Table 4.
ABLATION_METRICS: tuple[str, ...] = ("CC", "KLD", "F_beta")


def variants(names: Sequence[str] | None = None) -> list[Variant]:
    """The named variants (all when None), in table order; unknown names are an error listing the valid ones."""
    if not names:
        return list(VARIANTS)
    known = {v.name: v for v in VARIANTS}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown ablation variant(s) {', '.join(unknown)}; known: {', '.join(known)}")
    return [v for v in VARIANTS if v.name in set(names)]


def ablation_config(base: BenchmarkConfig, names: Sequence[str] | None = None) -> BenchmarkConfig:
    """``base`` with its models replaced by the ablation variants, Table 4 metrics, grouped by task."""
    models = [v.model_spec() for v in variants(names)]
    return BenchmarkConfig.model_validate({
        **base.model_dump(mode="json"),
        "name": f"{base.name} ablation",
        "models": [m.model_dump(mode="json") for m in models],
        "metrics": list(ABLATION_METRICS),
        "group_by": ["task"],
        "cross_dataset": False,
    })
