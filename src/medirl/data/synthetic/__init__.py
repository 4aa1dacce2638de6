"""The synthetic dash-cam world with simulated attentive drivers (the embedded default).

``generate_dataset(out_dir, n_videos, seed, config)`` writes the generic folder format
(docs/synthetic.md); ``render_video`` gives one video in memory. The heavy modules
(OpenCV) load on first use so that importing the config stays cheap.
"""

from __future__ import annotations

import importlib
from typing import Any

from medirl.data.synthetic.config import SyntheticConfig

_LAZY = {
    "generate_dataset": "medirl.data.synthetic.generate",
    "render_video": "medirl.data.synthetic.generate",
    "SyntheticVideo": "medirl.data.synthetic.generate",
    "GENERATOR_VERSION": "medirl.data.synthetic.generate",
    "build_scene": "medirl.data.synthetic.scene",
    "Scene": "medirl.data.synthetic.scene",
    "render_frame": "medirl.data.synthetic.render",
    "simulate_driver": "medirl.data.synthetic.drivers",
    "brake_light_attention": "medirl.data.synthetic.checks",
}

__all__ = ["SyntheticConfig", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
