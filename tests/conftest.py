"""Shared fixtures: seeded RNGs and the real data under ../shared (skipped where absent)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]

#: Environment variable naming the Deng et al. 2016 traffic-image folder.
DENG_ENV = "MEDIRL_DENG2016_ROOT"
DENG_DEFAULT = REPO_ROOT.parent / "shared" / "data" / "deng2016-dev"


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def deng_root() -> Path:
    """Root of the real traffic photographs with drivers' fixations; skips where it is absent."""
    root = Path(os.environ.get(DENG_ENV, DENG_DEFAULT))
    if not (root / "traffic_images").is_dir():
        pytest.skip(f"Deng 2016 traffic images not found at {root} (set {DENG_ENV} to its folder)")
    return root


@pytest.fixture(autouse=True)
def _one_torch_thread(request: pytest.FixtureRequest) -> Iterator[None]:
    """One intra-op torch thread for the model, training and experiment tests.

    Their ops are tiny: on the shared 2-core machine (pytest -n 2) more threads only add
    synchronisation stalls. Other folders keep torch's default.
    """
    if not {"model", "training", "experiments"} & set(request.path.parts):
        yield
        return
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
