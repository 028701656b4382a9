"""Statistics over training runs: the hierarchical bootstrap (runs, then episodes) and the validation seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fpgym.eval import protocol


def _runs(means: tuple[float, ...], episodes: int = 20, noise: float = 0.1, seed: int = 1) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [m + noise * rng.standard_normal(episodes) for m in means]


def test_the_interval_is_seeded() -> None:
    runs = _runs((1.0, 2.0, 6.0))
    assert protocol.hierarchical_bootstrap_ci(runs) == protocol.hierarchical_bootstrap_ci(runs)
    assert protocol.hierarchical_bootstrap_ci(runs, seed=1) != protocol.hierarchical_bootstrap_ci(runs, seed=2)
    for statistic in ("mean", "iqm"):
        low, high = protocol.hierarchical_bootstrap_ci(runs, statistic=statistic)
        assert low < high


def test_spread_between_runs_widens_the_interval() -> None:
    """Three runs at means 1, 2, 6 with small episode noise: the pooled episode bootstrap takes the 60 episodes
    for independent and gives a narrow interval; resampling the runs gives one nearly as wide as the runs' means."""
    runs = _runs((1.0, 2.0, 6.0))
    low, high = protocol.hierarchical_bootstrap_ci(runs)
    pooled_low, pooled_high = protocol.bootstrap_ci(np.concatenate(runs))
    assert high - low > 3 * (pooled_high - pooled_low)
    assert low < 1.5 and high > 5.5  # the interval spans the runs
    iqm_low, iqm_high = protocol.hierarchical_bootstrap_ci(runs, statistic="iqm")
    assert iqm_high - iqm_low > 3 * (pooled_high - pooled_low)


def test_identical_runs_give_the_pooled_interval() -> None:
    run = _runs((2.0,), noise=0.5)[0]
    low, high = protocol.hierarchical_bootstrap_ci([run, run, run])
    pooled_low, pooled_high = protocol.bootstrap_ci(np.concatenate([run, run, run]))
    assert low == pytest.approx(pooled_low, abs=0.03) and high == pytest.approx(pooled_high, abs=0.03)


def test_one_run_is_the_episode_bootstrap() -> None:
    run = _runs((2.0,), noise=0.5)[0]
    assert protocol.hierarchical_bootstrap_ci([run]) == protocol.bootstrap_ci(run)
    stats, plain = protocol.run_statistics([run]), protocol.statistics(run)
    assert stats == {**plain, "runs": 1}


def test_run_statistics() -> None:
    runs = _runs((1.0, 2.0, 6.0))
    stats = protocol.run_statistics([list(runs[0]) + [math.nan], runs[1], runs[2], []])
    assert stats["n"] == 60 and stats["runs"] == 3  # non-finite values and empty runs are left out
    assert stats["mean"] == pytest.approx(np.concatenate(runs).mean())
    assert stats["iqm"] == pytest.approx(protocol.iqm(np.concatenate(runs)))
    assert (stats["ci_low"], stats["ci_high"]) == protocol.hierarchical_bootstrap_ci(runs)


def test_empty_input_is_nan() -> None:
    assert all(math.isnan(v) for v in protocol.hierarchical_bootstrap_ci([]))
    assert all(math.isnan(v) for v in protocol.hierarchical_bootstrap_ci([[], []], statistic="iqm"))
    stats = protocol.run_statistics([[], [math.nan]])
    assert stats["n"] == 0 and stats["runs"] == 0
    assert all(math.isnan(stats[k]) for k in ("mean", "iqm", "ci_low", "ci_high"))
    with pytest.raises(ValueError, match="statistic"):
        protocol.hierarchical_bootstrap_ci([[1.0]], statistic="median")


def test_runs_of_different_lengths() -> None:
    """The pooled statistic weights every episode once, however many a run has."""
    low, high = protocol.hierarchical_bootstrap_ci([[1.0, 1.0, 1.0, 1.0], [3.0]], resamples=4000)
    assert low == pytest.approx(1.0) and high == pytest.approx(3.0)
    means = {protocol.hierarchical_bootstrap_ci([[1.0, 1.0, 1.0, 1.0], [3.0]], confidence=c)[0] for c in (0.2, 0.4)}
    assert means <= {1.0, 1.4, 3.0}  # the pooled means: 4 × 1 (1.0), 4 × 1 + 1 × 3 (1.4), or 3 only (3.0)


def test_validation_seeds_are_not_the_evaluation_seeds() -> None:
    assert len(protocol.VALIDATION_SEEDS) == 20 and len(set(protocol.VALIDATION_SEEDS)) == 20
    assert not set(protocol.VALIDATION_SEEDS) & set(protocol.EVAL_SEEDS)
