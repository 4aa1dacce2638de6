"""The paper's learning-rate schedule as a pure function of the epoch."""

from __future__ import annotations

from medirl.config.train import ScheduleConfig


def learning_rate(epoch: int, schedule: ScheduleConfig) -> float:
    """Learning rate of 1-based ``epoch``.

    Epochs 1..W rise linearly from ``lr_start`` to ``lr_peak`` (epoch W has the peak);
    from epoch W+1 on, the peak is multiplied by ``decay_factor`` once every
    ``decay_every`` epochs, the first multiplication at epoch W+1:
    ``lr(e) = peak * factor ** (1 + (e - W - 1) // every)``. With the paper's values,
    epochs 11-13 use 1.25e-4, 14-16 use 3.125e-5, and so on.
    """
    if epoch < 1:
        raise ValueError(f"epoch is 1-based, got {epoch}")
    w = schedule.warmup_epochs
    if epoch <= w:
        if w == 1:
            return schedule.lr_peak
        frac = (epoch - 1) / (w - 1)
        return schedule.lr_start + frac * (schedule.lr_peak - schedule.lr_start)
    steps = 1 + (epoch - w - 1) // schedule.decay_every
    return schedule.lr_peak * schedule.decay_factor**steps
