"""An ensemble of heads: the mean of the members' maps, the first member's scanpath."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from medirl.model.config import PredictConfig
from medirl.model.ensemble import EnsembleModel, combine_maps, ensemble_of
from medirl.model.medirl import MedirlModel
from medirl.model.predict import Predictor, make_predictor
from medirl.perception.features import FeatureStack

FRAME = (90, 105)


def test_the_ensemble_map_is_the_mean_of_the_members_maps(
    model_factory: Callable[..., MedirlModel], stack_factory: Callable[..., FeatureStack]
) -> None:
    a, b = model_factory(seed=1, horizon=15), model_factory(seed=2, horizon=15)
    stacks = [stack_factory(i) for i in range(5)]
    cfg = PredictConfig(seed=4)
    alone = [list(Predictor(m, cfg).predict_video(iter(stacks), FRAME)) for m in (a, b)]
    # the two members differ (the test can fail)
    assert not np.allclose(alone[0][0].attention, alone[1][0].attention)
    ensemble = make_predictor(ensemble_of([a, b]), cfg)
    preds = list(ensemble.predict_video(iter(stacks), FRAME))
    assert len(preds) == 5 and ensemble.frames == 5 and ensemble.seconds > 0
    for t, p in enumerate(preds):
        mean = (alone[0][t].attention.astype(np.float64) + alone[1][t].attention) / 2
        np.testing.assert_allclose(p.attention, mean, rtol=1e-6, atol=1e-9)
        assert float(p.attention.sum(dtype=np.float64)) == pytest.approx(1.0, abs=1e-5)
        np.testing.assert_allclose(
            p.grid_map, (alone[0][t].grid_map + alone[1][t].grid_map) / 2, rtol=1e-6
        )
        assert p.cells == alone[0][t].cells and p.fixations == alone[0][t].fixations


def test_members_must_share_the_layout(model_factory: Callable[..., MedirlModel]) -> None:
    a = model_factory(horizon=15)
    assert ensemble_of([a]) is a
    with pytest.raises(ValueError, match="at least two members"):
        EnsembleModel([a])
    other = model_factory(horizon=15)
    other.grid = (3, 3)
    with pytest.raises(ValueError, match="member 1 has another feature layout or grid"):
        EnsembleModel([a, other])


def test_mirror_average_is_the_mean_with_the_mirrored_frames_map_mirrored_back(
    model_factory: Callable[..., MedirlModel], stack_factory: Callable[..., FeatureStack]
) -> None:
    model = model_factory(seed=3, horizon=15)
    stacks = [stack_factory(i) for i in range(4)]
    plain = PredictConfig(seed=2)
    start = (30.0, 40.0)  # (x, y) px, off the axis, so the mirrored head starts elsewhere
    alone = list(Predictor(model, plain).predict_video(iter(stacks), FRAME, start))
    mirrored = list(
        Predictor(model, plain).predict_video(
            (s.mirrored() for s in stacks), FRAME, (FRAME[1] - start[0], start[1])
        )
    )
    # the mirrored frame's map is not the map mirrored (the test can fail)
    assert not np.allclose(alone[0].grid_map, mirrored[0].grid_map[:, ::-1], atol=1e-4)
    both = make_predictor(model, PredictConfig(seed=2, mirror_average=True))
    preds = list(both.predict_video(iter(stacks), FRAME, start))
    for t, p in enumerate(preds):
        mean = (alone[t].grid_map.astype(np.float64) + mirrored[t].grid_map[:, ::-1]) / 2
        np.testing.assert_allclose(p.grid_map, mean, rtol=1e-6, atol=1e-9)
        att = (alone[t].attention.astype(np.float64) + mirrored[t].attention[:, ::-1]) / 2
        np.testing.assert_allclose(p.attention, att, rtol=1e-6, atol=1e-9)
        assert p.cells == alone[t].cells and p.fixations == alone[t].fixations
    # an ensemble with mirror_average runs each member twice
    ens = make_predictor(
        ensemble_of([model, model_factory(seed=5, horizon=15)]),
        PredictConfig(seed=2, mirror_average=True),
    )
    assert [mirror for _, mirror in ens.heads] == [False, False, True, True]  # type: ignore[attr-defined]


def _maps(seed: int, count: int, shape: tuple[int, int] = (5, 6)) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        m = rng.gamma(0.5, size=shape)
        out.append(m / m.sum())
    return out


def test_combine_maps_weighs_the_prior_free_heads_and_sharpens() -> None:
    a, b, c = _maps(0, 3)
    np.testing.assert_allclose(combine_maps([a, b, c], [False] * 3), (a + b + c) / 3, rtol=1e-12)
    # two heads with the prior share 0.3, the prior-free one has 0.7
    np.testing.assert_allclose(
        combine_maps([a, b, c], [False, False, True], 0.7), 0.15 * a + 0.15 * b + 0.7 * c
    )
    # one kind only: the weight has nothing to split
    np.testing.assert_allclose(combine_maps([a, b], [True, True], 0.7), (a + b) / 2)
    sharp = combine_maps([a, b], [False, False], None, 1.2)
    expected = ((a + b) / 2) ** 1.2
    np.testing.assert_allclose(sharp, expected / expected.sum(), rtol=1e-12)
    with pytest.raises(ValueError, match="2 maps for 3 heads"):
        combine_maps([a, b], [False] * 3)
    with pytest.raises(ValueError, match="sum to zero"):
        combine_maps([np.zeros((2, 2))], [False])


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    free=st.lists(st.booleans(), min_size=1, max_size=5),
    weight=st.one_of(st.none(), st.floats(0.0, 1.0)),
    power=st.floats(0.5, 2.0),
)
def test_combine_maps_is_a_distribution_and_ignores_the_order_of_heads(
    seed: int, free: list[bool], weight: float | None, power: float
) -> None:
    maps = _maps(seed, len(free))
    out = combine_maps(maps, free, weight, power)
    assert out.shape == maps[0].shape and (out >= 0).all()
    assert float(out.sum()) == pytest.approx(1.0, abs=1e-9)
    order = np.random.default_rng(seed).permutation(len(free))
    again = combine_maps([maps[i] for i in order], [free[i] for i in order], weight, power)
    np.testing.assert_allclose(out, again, rtol=1e-9, atol=1e-15)


def test_an_ensemble_with_prior_free_heads_combines_their_maps(
    model_factory: Callable[..., MedirlModel], stack_factory: Callable[..., FeatureStack]
) -> None:
    with_prior = model_factory(seed=1, horizon=15, prior_map=True)
    free = model_factory(seed=2, horizon=5)
    assert with_prior.config.prior_map and not free.config.prior_map
    stacks = [stack_factory(i) for i in range(3)]
    cfg = PredictConfig(seed=1)
    alone = [list(Predictor(m, cfg).predict_video(iter(stacks), FRAME)) for m in (with_prior, free)]
    both = make_predictor(
        ensemble_of([with_prior, free]),
        PredictConfig(seed=1, prior_free_weight=0.7, map_power=1.2),
    )
    for t, p in enumerate(both.predict_video(iter(stacks), FRAME)):
        expected = (
            0.3 * alone[0][t].attention.astype(np.float64) + 0.7 * alone[1][t].attention
        ) ** 1.2
        np.testing.assert_allclose(p.attention, expected / expected.sum(), rtol=1e-5, atol=1e-9)
        assert p.cells == alone[0][t].cells
    # map_power alone on one model goes through the same combination
    one = make_predictor(with_prior, PredictConfig(seed=1, map_power=1.2))
    p0 = next(iter(one.predict_video(iter(stacks), FRAME)))
    expected = alone[0][0].attention.astype(np.float64) ** 1.2
    np.testing.assert_allclose(p0.attention, expected / expected.sum(), rtol=1e-5, atol=1e-9)
