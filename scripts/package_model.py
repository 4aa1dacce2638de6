"""Copy a finished `medirl train` run into the package as a model in the box, with its card.

    medirl train --dataset deng2016 --root deng2016-dev --out runs/package   # docs/data.md
    python scripts/package_model.py runs/package src/medirl/resources/models/deng2016-drivers
    # the video variant (smaller input, for speed; docs/results.md "The model in the box"):
    medirl train --dataset deng2016 --root deng2016-dev --out runs/package-video \\
        --set perception.input_height=192 --set perception.input_width=256 \\
        --set perception.grid_rows=12 --set perception.grid_cols=15 --set predict.sigma_px=12
    python scripts/package_model.py runs/package-video \\
        src/medirl/resources/models/deng2016-drivers --variant video
    # more seeds of the photo variant, whose maps are averaged with its own (an ensemble):
    medirl train --dataset deng2016 --root deng2016-dev --out runs/package-seed1 --set train.seed=1
    python scripts/package_model.py runs/package-seed1 \\
        src/medirl/resources/models/deng2016-drivers --member seed1

Writes DEST/best.safetensors and best.json (the run's best checkpoint), DEST/config.yaml (the run's
resolved config, which `medirl predict` encodes with) and DEST/MODEL_CARD.md: the command, the
revision, the data and the run's validation metrics, all read from the run folder.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import yaml


def _run_table(run: Path) -> list[str]:
    """The card's table of one run: command, revision, data, encoder, best epoch, validation."""
    card = json.loads((run / "best.json").read_text())
    env = json.loads((run / "environment.json").read_text())
    git = json.loads((run / "git.json").read_text())
    config = yaml.safe_load((run / "config.yaml").read_text())
    data = json.loads((run / "training_data.json").read_text())
    metrics = {k: v for k, v in card["metrics"].items() if k.startswith("val_") and v is not None}
    perception = config["perception"]
    return [
        "| | |",
        "|---|---|",
        f"| command | `{' '.join(['medirl', *env['argv'][1:]])}` |",
        f"| revision | {git['revision']}{' (dirty)' if git['dirty'] else ''} |",
        f"| created | {env['created']} |",
        f"| data | {config['data']['dataset']}, {config['data']['options'] or 'drivers'}: "
        f"{data['train:videos']} training and {data['val:videos']} validation photographs |",
        f"| kind | {card.get('kind', 'medirl')} |",
        f"| encoder | {perception['backbone']} "
        f"({perception['backbone_layer'] or 'default layer'}), "
        f"{perception['input_height']}x{perception['input_width']} input, "
        f"{perception['x_channels']} X channels, "
        f"detector {perception['detector']}, grid {card['grid'][0]}x{card['grid'][1]}; hash "
        f"{card['encoder_hash']} |",
        f"| best epoch | {card['extra']['epoch']} of {config['train']['epochs']} (by validation "
        f"{config['train']['best_metric']}) |",
        f"| validation | {', '.join(f'{k[4:]} {v:.3f}' for k, v in metrics.items())} |",
    ]


def model_card(run: Path, dest_name: str, cv: str = "") -> str:
    config = yaml.safe_load((run / "config.yaml").read_text())
    lines = [
        f"# Model card: {dest_name}",
        "",
        "MEDIRL (Baee et al., ICCV 2021) as `medirl train` trains it by default on one-frame, "
        "map-only data",
        f"(the `{config['data']['dataset']}` loader's training preset `single_frame_maps`).",
        "",
        *_run_table(run),
        "",
        'The data are the 50 development photographs of Deng, Yang, Li and Yan, "Where Does the '
        "Driver",
        'Look? Top-Down Based Saliency Detection in a Traffic Driving Environment", IEEE T-ITS '
        "17(7), 2016:",
        "`deng2016-dev` is the odd-numbered half (1, 3, ..., 99) of the authors' public release "
        "(GitHub",
        "repository `taodeng/Top-down-based-traffic-driving-saliency-model`, folder `data/`), "
        "converted from",
        'BMP to JPEG at quality 95, made by the shell lines of docs/data.md ("Deng 2016: the '
        'development half"),',
        "with the fixations of their 20 drivers; the photographs are in the public domain (the "
        "authors ask",
        "that use be acknowledged and cited). Trained on photographs of urban traffic seen from a "
        "car: on",
        "dash-cam video it has never seen a moving scene, a task or a speed. Cross-validated "
        "quality of this",
        'training on those photographs: docs/results.md, "The model in the box".',
        "",
        *([cv, ""] if cv else []),
    ]
    return "\n".join(lines)


#: Where the video variant's section of MODEL_CARD.md starts (replaced when repackaged).
VIDEO_SECTION = "## The video variant (`video/`)"


def video_section(run: Path, cv: str = "") -> str:
    """MODEL_CARD.md's section on the video variant trained by ``run``."""
    config = yaml.safe_load((run / "config.yaml").read_text())
    p = config["perception"]
    return "\n".join(
        [
            VIDEO_SECTION,
            "",
            "`medirl predict` without `--checkpoint` (and `medirl.load(input_kind=...)`) uses this "
            "variant for video",
            "files, frame folders and live input, and the photograph variant above for images and "
            "datasets;",
            f"the log names the variant. The same training at {p['input_height']}x"
            f"{p['input_width']} input, for speed on video: its",
            'cross-validated quality and rate are in docs/results.md ("The model in the box") and',
            "docs/benchmarks.md.",
            "",
            *_run_table(run),
            "",
            *([cv, ""] if cv else []),
        ]
    )


def member_line(args: argparse.Namespace) -> str:
    """MODEL_CARD.md's line on one ensemble member."""
    card = json.loads((args.run / "best.json").read_text())
    env = json.loads((args.run / "environment.json").read_text())
    git = json.loads((args.run / "git.json").read_text())
    metrics = {k: v for k, v in card["metrics"].items() if k.startswith("val_") and v is not None}
    return (
        f"- {args.variant} ensemble member `{args.member}`: "
        f"`{' '.join(['medirl', *env['argv'][1:]])}`, revision {git['revision'][:12]}, best epoch "
        f"{card['extra']['epoch']}, validation "
        f"{', '.join(f'{k[4:]} {v:.3f}' for k, v in metrics.items())}"
    )


def with_member_line(text: str, args: argparse.Namespace, line: str) -> str:
    """``text`` with ``line`` replacing that member's line, or added at the end of its
    variant's section."""
    prefix = f"- {args.variant} ensemble member `{args.member}`:"
    lines = [ln for ln in text.rstrip("\n").split("\n") if not ln.startswith(prefix)]
    if args.variant == "photo" and VIDEO_SECTION in lines:
        at = lines.index(VIDEO_SECTION)
        while at > 0 and not lines[at - 1].strip():
            at -= 1
        return "\n".join([*lines[:at], line, *lines[at:]]) + "\n"
    return "\n".join([*lines, line]) + "\n"


def predict_settings(items: list[str]) -> dict[str, object]:
    """``["KEY=VALUE", ...]`` as predict settings, each value parsed as YAML and the whole checked
    by the predict config (an unknown key or a bad value is a ``ValueError``)."""
    from medirl.model.config import PredictConfig

    out: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"{item!r} is not KEY=VALUE")
        out[key.removeprefix("predict.")] = yaml.safe_load(value)
    if out:
        PredictConfig(**out)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path, help="a finished medirl train run folder")
    parser.add_argument("dest", type=Path, help="src/medirl/resources/models/<name>")
    parser.add_argument(
        "--variant",
        choices=("photo", "video"),
        default="photo",
        help="photo: the package's main model (DEST); video: its video variant (DEST/video, and "
        "a section of DEST/MODEL_CARD.md)",
    )
    parser.add_argument(
        "--cv",
        default="",
        help="a line on the training's cross-validated quality for the card (from docs/results.md)",
    )
    parser.add_argument(
        "--member",
        default=None,
        metavar="NAME",
        help="package the run as another member of the variant's ensemble (DEST[/video]/ensemble/"
        "NAME; its maps are averaged with the others'), with a line in MODEL_CARD.md",
    )
    parser.add_argument(
        "--predict",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a predict setting of the variant (e.g. prior_free_weight=0.7), written into its "
        "config.yaml's predict section and named in the card; not for --member",
    )
    args = parser.parse_args()
    if args.predict and args.member:
        print("--predict sets the variant's predictor; give it without --member", file=sys.stderr)
        return 1
    try:
        predict = predict_settings(args.predict)
    except ValueError as exc:
        print(f"--predict: {exc}", file=sys.stderr)
        return 1
    for name in (
        "best.safetensors",
        "best.json",
        "config.yaml",
        "environment.json",
        "git.json",
        "training_data.json",
    ):
        if not (args.run / name).is_file():
            print(
                f"{args.run / name}: missing; is {args.run} a finished medirl train run?",
                file=sys.stderr,
            )
            return 1
    card_md = args.dest / "MODEL_CARD.md"
    if (args.variant == "video" or args.member) and not card_md.is_file():
        print(f"{card_md}: missing; package the photo variant first", file=sys.stderr)
        return 1
    target = args.dest / "video" if args.variant == "video" else args.dest
    if args.member:
        target = target / "ensemble" / args.member
    target.mkdir(parents=True, exist_ok=True)
    for name in ("best.safetensors", "best.json", "config.yaml"):
        shutil.copy2(args.run / name, target / name)
    if predict:
        config = yaml.safe_load((target / "config.yaml").read_text())
        config["predict"].update(predict)
        (target / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
        note = (
            "Predictor settings of this variant beyond its training's (`config.yaml`): "
            + ", ".join(f"`predict.{k}={v}`" for k, v in predict.items())
            + "."
        )
        args.cv = f"{args.cv}\n\n{note}" if args.cv else note
    if args.member:
        card_md.write_text(with_member_line(card_md.read_text(), args, member_line(args)))
    elif args.variant == "video":
        text = card_md.read_text()
        keep = text.split("\n" + VIDEO_SECTION)[0].rstrip("\n")
        card_md.write_text(keep + "\n\n" + video_section(args.run, args.cv))
    else:
        card_md.write_text(model_card(args.run, args.dest.name, args.cv))
    print(f"packaged {args.run} into {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
