"""An ensemble measured on a cross-validated benchmark: several runs' maps combined.

    python benchmarks/seed_ensemble.py runs/cv-s0 runs/cv-s1 runs/cv-s2 [--model medirl]
    python benchmarks/seed_ensemble.py runs/prior-s{0,1,2} --prior-free runs/free-s{0,1,2} \
        --prior-free-weight 0.7 --power 1.2 --against runs/old-s{0,1,2}

Each run is a `medirl benchmark` output folder of a cross-validated config with another training
seed (e.g. `--set medirl.train.seed=S`); `--prior-free` runs are heads trained without the centre
prior (`--set medirl.model.prior_map=false`). For every fold the ensemble's map of a frame is
:func:`medirl.model.ensemble.combine_maps` of the runs' maps
(``OUT/folds/K/<test>/predictions/<model>/maps``): what the package's ensemble does with
``predict.prior_free_weight`` and ``predict.map_power``. It is scored against the fold's prepared
test split by the benchmark's own scorer
(:func:`medirl.experiments.split_scoring.evaluate_prepared`, all frames, as ``medirl evaluate
--prepared`` does), and the folds are pooled. Printed: each run scored the same way (which
reproduces its ``frames.csv``), their mean, the ensemble, the ensemble minus that mean per frame,
and with ``--against`` the ensemble minus the plain mean of those other runs' maps, each with a 95
% bootstrap interval over videos. No timing.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from medirl.eval.aggregate import cluster_bootstrap_ci

METRICS = ("CC", "KLD", "NSS", "SIM", "AUC_Judd", "sAUC")


def fold_parts(run: Path, test: str) -> list[tuple[Path, Path]]:
    """``[(prepared folder, fold output folder)]`` of ``run``'s folds, in fold order."""
    steps = json.loads((run / "plan.json").read_text())["steps"]
    out = []
    for k, step in enumerate(steps):
        path = Path(step["path"])
        if path.parent.name.isdigit() and path.parent.parent.name == "folds" and path.name == test:
            prepared = next(
                Path(s["path"])
                for s in reversed(steps[:k])
                if Path(s["path"]).parent.name == "prepared"
            )
            out.append((prepared, path))
    if not out:
        raise SystemExit(f"{run}: no cross-validation folds of {test!r} in plan.json")
    return out


def score(pred: Path, prepared: Path) -> pd.DataFrame:
    from medirl.experiments.split_scoring import evaluate_prepared

    return evaluate_prepared(pred, prepared, "test", "all").frame_table()


def combined(
    runs: list[Path],
    prior_free: list[bool],
    weight: float | None,
    power: float,
    model: str,
    test: str,
    tmp: Path,
) -> tuple[list[pd.DataFrame], pd.DataFrame]:
    """Each run's frame table and the combination's, pooled over the folds."""
    from medirl.model.ensemble import combine_maps

    parts = [fold_parts(run, test) for run in runs]
    if len({len(p) for p in parts}) != 1:
        raise SystemExit("the runs have different numbers of folds")
    singles: list[list[pd.DataFrame]] = [[] for _ in runs]
    ensemble: list[pd.DataFrame] = []
    for k in range(len(parts[0])):
        prepared = parts[0][k][0]
        if any(p[k][0] != prepared for p in parts):
            raise SystemExit(f"fold {k}: the runs' test splits differ")
        preds = [p[k][1] / "predictions" / model for p in parts]
        for i, pred in enumerate(preds):
            singles[i].append(score(pred, prepared))
        target = tmp / str(k)
        for path in sorted((preds[0] / "maps").rglob("*.npy")):
            rel = path.relative_to(preds[0])
            maps = [np.load(p / rel) for p in preds]
            (target / rel).parent.mkdir(parents=True, exist_ok=True)
            np.save(target / rel, combine_maps(maps, prior_free, weight, power).astype(np.float32))
        ensemble.append(score(target, prepared))
    return [pd.concat(s) for s in singles], pd.concat(ensemble)


def paired_cells(a: pd.DataFrame, b: pd.DataFrame, metrics: list[str]) -> list[str]:
    """``a - b`` per frame, mean and 95 % bootstrap interval over videos, per metric."""
    key = ["video", "frame"]
    diff = a.set_index(key)[metrics] - b.set_index(key)[metrics]
    cells = []
    for m in metrics:
        per_video = diff[m].groupby(level="video").agg(["sum", "count"])
        lo, hi = cluster_bootstrap_ci(
            per_video["sum"].to_numpy(), per_video["count"].to_numpy(), 2000
        )
        cells.append(f"{float(diff[m].mean()):+.4f} [{lo:+.4f}, {hi:+.4f}]")
    return cells


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument(
        "--prior-free", nargs="*", type=Path, default=[], help="runs without the centre prior"
    )
    parser.add_argument("--prior-free-weight", type=float, default=None)
    parser.add_argument("--power", type=float, default=1.0)
    parser.add_argument(
        "--against", nargs="*", type=Path, default=[], help="another ensemble (plain mean)"
    )
    parser.add_argument("--model", default="medirl")
    parser.add_argument("--test", default="deng2016")
    args = parser.parse_args()
    runs = [*args.runs, *args.prior_free]
    flags = [False] * len(args.runs) + [True] * len(args.prior_free)
    with tempfile.TemporaryDirectory() as tmp:
        singles, ens = combined(
            runs, flags, args.prior_free_weight, args.power, args.model, args.test, Path(tmp) / "a"
        )
        against = (
            combined(
                args.against,
                [False] * len(args.against),
                None,
                1.0,
                args.model,
                args.test,
                Path(tmp) / "b",
            )[1]
            if args.against
            else None
        )
    rows = {run.name: table for run, table in zip(runs, singles, strict=True)}
    metrics = [m for m in METRICS if m in ens.columns]
    print(f"| {args.model} | frames | " + " | ".join(metrics) + " |")
    print("|---|---:|" + "---:|" * len(metrics))
    for name, table in rows.items():
        print(
            f"| {name} | {len(table)} | "
            + " | ".join(f"{table[m].mean():.4f}" for m in metrics)
            + " |"
        )
    mean_single = {m: float(np.mean([t[m].mean() for t in rows.values()])) for m in metrics}
    print("| mean of the runs | | " + " | ".join(f"{mean_single[m]:.4f}" for m in metrics) + " |")
    label = f"ensemble of {len(runs)}" + (
        f" (prior-free weight {args.prior_free_weight}, power {args.power})"
        if args.prior_free or args.power != 1.0
        else ""
    )
    print(f"| {label} | {len(ens)} | " + " | ".join(f"{ens[m].mean():.4f}" for m in metrics) + " |")
    base = pd.concat(rows.values()).groupby(["video", "frame"])[metrics].mean().reset_index()
    print(
        "| ensemble - mean of the runs [95 %] | | "
        + " | ".join(paired_cells(ens, base, metrics))
        + " |"
    )
    if against is not None:
        print(
            f"| the plain mean of {len(args.against)} other runs | {len(against)} | "
            + " | ".join(f"{against[m].mean():.4f}" for m in metrics)
            + " |"
        )
        print(
            "| ensemble - that mean [95 %] | | "
            + " | ".join(paired_cells(ens, against, metrics))
            + " |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
