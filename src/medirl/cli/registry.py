"""Where each CLI command lives, as ``module:attribute`` strings imported on use.

Commands import their heavy dependencies (torch, OpenCV) only when they run, so
``medirl --help`` stays fast. To add a command, add one line here.
"""

from __future__ import annotations

# Top-level commands; a nested dict is a group of subcommands.
COMMANDS: dict[str, str | dict[str, str]] = {
    "ablate": "medirl.cli.ablate:ablate",
    "benchmark": "medirl.cli.benchmark:benchmark",
    "demo": "medirl.cli.demo:demo",
    "encode": "medirl.cli.encode:encode",
    "evaluate": "medirl.cli.evaluate:evaluate",
    "data": {
        "prepare": "medirl.cli.data_prepare:prepare",
        "show": "medirl.cli.data_show:show",
        "stats": "medirl.cli.data_stats:stats",
        "synth": "medirl.cli.data_synth:synth",
    },
    "irl": {
        "demo": "medirl.cli.irl_demo:demo",
    },
    "perception": {
        "show": "medirl.cli.perception_show:show",
    },
    "predict": "medirl.cli.predict:predict",
    "report": "medirl.cli.report:report",
    "train": "medirl.cli.train:train",
}
