"""Paired comparison of trackers over the sequences both scored: mean difference, interval, wins.

A split's mean hides how much of a difference between two trackers is the draw of sequences: on small's
test split (13 sequences) one scene moves FA_5px by 0.04. Differencing per sequence pairs away what the
sequences share; resampling the differences (scipy's bootstrap, percentile interval) says how far the
mean difference could move with other sequences of the same kind; wins / ties / losses count them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.stats import bootstrap

from etsim.errors import EtsimError

#: Metrics where a lower value is better (errors); for every other metric (FA, TFR) higher is better.
LOWER_IS_BETTER = frozenset({"RMSE_2D", "E3DTrack_RMSE", "RMSE_3D"})
#: Resamples of the bootstrap and its confidence level.
RESAMPLES, CONFIDENCE = 10_000, 0.95


def paired_difference(values: np.ndarray, baseline: np.ndarray, metric: str, seed: int = 0) -> dict:
    """``values - baseline`` over the pairs where both are finite, for ``metric``.

    Returns ``mean_diff`` (method minus baseline), ``ci95`` ``[lo, hi]`` (NaN with fewer than 2
    pairs), ``wins``, ``ties`` and ``losses`` (sequences where the method is better, equal, worse, by the
    metric's direction) and ``sequences`` (pairs used).
    """
    a, b = np.asarray(values, np.float64), np.asarray(baseline, np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise EtsimError(
            f"paired_difference({metric}): need two 1-D arrays of one length, got {a.shape}, {b.shape}"
        )
    both = np.isfinite(a) & np.isfinite(b)
    d = a[both] - b[both]
    better = -d if metric in LOWER_IS_BETTER else d
    out = {
        "mean_diff": float(d.mean()) if d.size else math.nan,
        "ci95": [math.nan, math.nan],
        "wins": int((better > 0).sum()),
        "ties": int((better == 0).sum()),
        "losses": int((better < 0).sum()),
        "sequences": int(d.size),
    }
    if d.size >= 2:
        ci = bootstrap(
            (d,),
            np.mean,
            n_resamples=RESAMPLES,
            confidence_level=CONFIDENCE,
            method="percentile",
            rng=np.random.default_rng(seed),
        ).confidence_interval
        out["ci95"] = [float(ci.low), float(ci.high)]
    return out


def compare_methods(
    per_method: Mapping[str, Mapping[str, Mapping[str, float]]], baseline: str, seed: int = 0
) -> dict[str, dict[str, dict]]:
    """Every other method against ``baseline``: ``{method: {metric: paired_difference}}``.

    ``per_method`` is ``{method: {sequence id: {metric: value}}}`` (``results.json``'s ``sequences``);
    each method is paired with the baseline on the sequences and metrics both have.
    """
    if baseline not in per_method:
        raise EtsimError(f"compare to {baseline!r}: not among the methods {sorted(per_method)}")
    base = per_method[baseline]
    out = {}
    for name, seqs in per_method.items():
        if name == baseline:
            continue
        ids = [s for s in seqs if s in base]
        metrics = [m for m in next(iter(seqs.values()), {}) if ids and m in base[ids[0]]]
        out[name] = {
            m: paired_difference(
                np.array([seqs[s][m] for s in ids]), np.array([base[s][m] for s in ids]), m, seed
            )
            for m in metrics
        }
    return out
