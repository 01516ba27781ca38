import numpy as np
import pytest

from cafe_ad.analysis.bootstrap import diff_ci, keyed_rng, mean_ci


def test_interval_covers_a_known_mean_at_about_the_nominal_rate():
    rng = np.random.default_rng(123)
    trials, hits = 200, 0
    for _ in range(trials):
        x = rng.normal(2.0, 1.0, size=60)
        ci = mean_ci(x, 500, 0.9, rng)
        hits += ci.low <= 2.0 <= ci.high
        assert ci.low <= ci.estimate <= ci.high
    assert 0.82 <= hits / trials <= 0.97


def test_same_seed_same_interval_and_nans_dropped():
    x = np.r_[np.linspace(0, 1, 30), np.nan]
    a = mean_ci(x, 300, 0.95, np.random.default_rng(7))
    b = mean_ci(x, 300, 0.95, np.random.default_rng(7))
    assert a == b and a.n == 30 and a.estimate == pytest.approx(0.5)
    assert mean_ci(np.array([np.nan]), 10, 0.95, np.random.default_rng(0)).n == 0


def test_paired_difference_of_a_constant_shift_is_exact():
    a = np.random.default_rng(1).uniform(size=40)
    ci = diff_ci(a, a + 0.25, 200, 0.95, np.random.default_rng(0))
    assert ci.estimate == pytest.approx(0.25) and ci.low == pytest.approx(0.25) and ci.high == pytest.approx(0.25)
    unpaired = diff_ci(a, a + 0.25, 200, 0.95, np.random.default_rng(0), paired=False)
    assert unpaired.low < 0.25 < unpaired.high
    with pytest.raises(ValueError):
        diff_ci(a, a[:3], 10, 0.9, np.random.default_rng(0), paired=True)


def test_keyed_rng_follows_the_seed_and_every_key_part():
    draw = lambda *a: keyed_rng(*a).integers(0, 2**31, 4).tolist()  # noqa: E731
    assert draw(0, "mean", "pluto", 1) == draw(0, "mean", "pluto", 1)
    assert (
        len(
            {
                str(draw(*k))
                for k in [
                    (0, "mean", "pluto", 1),
                    (1, "mean", "pluto", 1),
                    (0, "diff", "pluto", 1),
                    (0, "mean", "cafe", 1),
                    (0, "mean", "pluto", 2),
                ]
            }
        )
        == 5
    )
