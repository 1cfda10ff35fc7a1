"""Paired comparison of trackers: differences, their bootstrap interval and wins against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from etsim.errors import EtsimError
from etsim.eval.comparison import compare_methods, paired_difference, scene_of
from etsim.eval.tables import comparison_table


def test_differences_and_wins_follow_each_metrics_direction():
    fa = paired_difference(np.array([0.5, 0.7, 0.9]), np.array([0.4, 0.7, 1.0]), False)
    assert fa["mean_diff"] == pytest.approx(0.0, abs=1e-12)
    assert (fa["wins"], fa["ties"], fa["losses"], fa["pairs"]) == (1, 1, 1, 3)
    assert -0.1 - 1e-12 <= fa["ci95"][0] <= 0 <= fa["ci95"][1] <= 0.1 + 1e-12  # a mean of the three
    rmse = paired_difference(np.array([1.0, 2.0, 5.0]), np.array([2.0, 2.0, 3.0]), True)
    assert rmse["mean_diff"] == pytest.approx(1.0 / 3.0)
    assert (rmse["wins"], rmse["ties"], rmse["losses"]) == (1, 1, 1)  # lower is better: 1 < 2 wins


def test_the_interval_is_the_normal_one_for_many_sequences_and_a_point_for_a_constant_difference():
    rng = np.random.default_rng(5)
    d = rng.normal(0.3, 1.0, 400)
    c = paired_difference(d, np.zeros(400), False)
    half = 1.96 * d.std(ddof=1) / math.sqrt(400)  # the normal approximation of the mean's interval
    assert c["ci95"][0] == pytest.approx(d.mean() - half, abs=0.01)
    assert c["ci95"][1] == pytest.approx(d.mean() + half, abs=0.01)
    const = paired_difference(np.full(6, 0.7), np.full(6, 0.5), False)
    assert const["ci95"] == pytest.approx([0.2, 0.2]) and const["wins"] == 6
    assert paired_difference(np.full(6, 0.7), np.full(6, 0.5), False, seed=0) == const  # seeded


def test_non_finite_pairs_are_left_out_and_one_pair_has_no_interval():
    c = paired_difference(np.array([0.2, np.nan, 0.4]), np.array([0.1, 0.3, np.inf]), True)
    assert c["pairs"] == 1 and c["mean_diff"] == pytest.approx(0.1) and c["losses"] == 1
    assert all(math.isnan(v) for v in c["ci95"])
    with pytest.raises(EtsimError, match="one length"):
        paired_difference(np.zeros(3), np.zeros(4), False)


def test_grouped_pairs_are_resampled_by_group_as_the_hand_computed_distribution_says():
    # scene A's three sequences differ by +1, scene B's one by -1. Drawing two scenes: AA (1/4) gives a
    # mean of +1, AB or BA (1/2) (3 - 1) / 4 = +0.5, BB (1/4) -1; so the 2.5 / 97.5 % points are -1 and +1
    d, labels = np.array([1.0, 1.0, 1.0, -1.0]), ["A", "A", "A", "B"]
    grouped = paired_difference(d, np.zeros(4), False, groups=labels)
    assert grouped["ci95"] == [-1.0, 1.0] and (grouped["pairs"], grouped["groups"]) == (4, 2)
    assert grouped["mean_diff"] == pytest.approx(0.5) and grouped["wins"] == 3
    # drawn one by one: the mean is (4 - 2 k) / 4 for k of the 4 draws on the -1, k ~ Bin(4, 1/4);
    # P(k >= 3) = 13/256 > 2.5 % > P(k = 4) = 1/256, so the low end is k = 3's -0.5: a narrower interval
    assert paired_difference(d, np.zeros(4), False)["ci95"] == [-0.5, 1.0]
    # a group of one pair each is the plain bootstrap, bit for bit
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=9), rng.normal(size=9)
    singles = paired_difference(a, b, True, groups=[f"s{i}" for i in range(9)])
    assert singles == {**paired_difference(a, b, True), "groups": 9}
    with pytest.raises(EtsimError, match="a group for each of the 4 pairs, got 3"):
        paired_difference(d, np.zeros(4), False, groups=labels[:3])


def test_methods_pair_with_the_baseline_on_shared_metrics_and_the_table_shows_them():
    per = {
        "klt": {"s/0": {"FA_5px": 0.5, "RMSE_2D": 4.0}, "s/1": {"FA_5px": 0.9, "RMSE_2D": 2.0}},
        "model": {
            "s/0": {"FA_5px": 0.7, "RMSE_2D": 3.0, "TFR_0.10m": 0.6},
            "s/1": {"FA_5px": 0.9, "RMSE_2D": 3.0, "TFR_0.10m": 0.8},
        },
    }
    out = compare_methods(per, "klt", group_of=scene_of)
    assert set(out) == {"model"} and set(out["model"]) == {"FA_5px", "RMSE_2D"}  # klt has no 3D
    assert out["model"]["FA_5px"]["mean_diff"] == pytest.approx(0.1)
    assert out["model"]["FA_5px"]["groups"] == 1 and math.isnan(out["model"]["FA_5px"]["ci95"][0])
    out = compare_methods(per, "klt")  # each sequence drawn on its own
    assert out["model"]["FA_5px"]["groups"] == 2
    results = {"split": "test", "comparisons": {"klt": out}}
    table = comparison_table(results, "small")
    assert "### Paired against klt (small, split test, 2 sequences in 2 scenes)" in table
    lo, hi = out["model"]["FA_5px"]["ci95"]
    assert f"| model | - | +0.100 [{lo:+.3f}, {hi:+.3f}] 1/1/0 | - | +0.000 " in table  # no FA_2px, TFR_5px
    with pytest.raises(EtsimError, match="compare to 'kalman': not among the methods"):
        compare_methods(per, "kalman")
