"""Paired comparison of two methods over shared sequences or episodes: mean difference, interval, wins.

A split's mean hides how much of a difference between two trackers is the draw of sequences: on small's
test split (13 sequences) two sequences move FA_5px by 0.06. Differencing per sequence (per closed-loop
episode: :func:`etsim.envs.evaluation.paired_agents`) pairs away what they share; resampling the
differences (scipy's bootstrap, percentile interval) says how far the mean difference could move with
other sequences of the same kind; wins / ties / losses count them. Sequences of one scene share its
textures, layout and motion, so they are not independent draws: with ``groups`` the bootstrap resamples
whole groups (a tracking split's scenes) with their pairs, so the interval says what other scenes could
give (with few groups it is coarse: 3 scenes allow 10 distinct draws).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from scipy.stats import bootstrap

from etsim.errors import EtsimError

#: Metrics where a lower value is better: the trackers' errors and the closed loop's drift metrics
#: (:data:`etsim.envs.evaluation.PAIRED_METRICS`); for every other metric (FA, TFR) higher is better.
LOWER_IS_BETTER = frozenset(
    {"RMSE_2D", "E3DTrack_RMSE", "RMSE_3D", "ATE_rmse_m", "RPE_trans_m", "drift_pct", "rot_drift_deg_per_m"}
)
#: Resamples of the bootstrap and its confidence level.
RESAMPLES, CONFIDENCE = 10_000, 0.95


def paired_difference(
    values: np.ndarray,
    baseline: np.ndarray,
    lower_is_better: bool,
    seed: int = 0,
    groups: Sequence[str] | None = None,
) -> dict:
    """``values - baseline`` over the pairs (sequences, episodes) where both are finite.

    Returns ``mean_diff`` (method minus baseline), ``ci95`` ``[lo, hi]`` (NaN with fewer than 2
    groups), ``wins``, ``ties`` and ``losses`` (pairs where the method is better, equal, worse: lower or
    higher, as ``lower_is_better`` says), ``pairs`` (how many were used) and ``groups`` (how many
    groups they fall in). ``groups`` labels each pair's group (a sequence's scene); the bootstrap
    resamples groups, each with all its pairs, and takes the mean over the pairs drawn. Without it
    each pair is a group of its own.
    """
    if not isinstance(lower_is_better, bool):
        raise EtsimError(f"paired_difference: lower_is_better must be a bool, got {lower_is_better!r}")
    a, b = np.asarray(values, np.float64), np.asarray(baseline, np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise EtsimError(f"paired_difference: need two 1-D arrays of one length, got {a.shape}, {b.shape}")
    labels = np.arange(a.size) if groups is None else np.asarray(groups)
    if labels.shape != a.shape:
        raise EtsimError(f"paired_difference: need a group for each of the {a.size} pairs, got {labels.size}")
    both = np.isfinite(a) & np.isfinite(b)
    d = a[both] - b[both]
    better = -d if lower_is_better else d
    _, group = np.unique(labels[both], return_inverse=True)
    out = {
        "mean_diff": float(d.mean()) if d.size else math.nan,
        "ci95": [math.nan, math.nan],
        "wins": int((better > 0).sum()),
        "ties": int((better == 0).sum()),
        "losses": int((better < 0).sum()),
        "pairs": int(d.size),
        "groups": int(group.max(initial=-1) + 1),
    }
    if out["groups"] >= 2:
        out["ci95"] = _interval(d, group, seed)
    return out


def _interval(d: np.ndarray, group: np.ndarray, seed: int) -> list[float]:
    """The percentile bootstrap interval of ``d``'s mean, resampling the groups ``group`` numbers."""
    rng = np.random.default_rng(seed)
    common = {"n_resamples": RESAMPLES, "confidence_level": CONFIDENCE, "method": "percentile", "rng": rng}
    if group.max() + 1 == d.size:  # each pair a group: the plain bootstrap of the mean
        ci = bootstrap((d,), np.mean, **common).confidence_interval
    else:  # a group is drawn with its pairs: the mean over pairs is their sum over their count
        sums, counts = np.bincount(group, weights=d), np.bincount(group).astype(np.float64)
        ci = bootstrap(
            (sums, counts),
            lambda s, c, axis: s.sum(axis=axis) / c.sum(axis=axis),
            paired=True,
            vectorized=True,
            **common,
        ).confidence_interval
    return [float(ci.low), float(ci.high)]


def compare_methods(
    per_method: Mapping[str, Mapping[str, Mapping[str, float]]],
    baseline: str,
    seed: int = 0,
    group_of: Callable[[str], str] | None = None,
) -> dict[str, dict[str, dict]]:
    """Every other method against ``baseline``: ``{method: {metric: paired_difference}}``.

    ``per_method`` is ``{method: {sequence id: {metric: value}}}`` (``results.json``'s ``sequences``);
    each method is paired with the baseline on the sequences and metrics both have. ``group_of`` maps
    a sequence id to its bootstrap group (:func:`scene_of` for a tracking split); without it every
    sequence (episode) is drawn on its own.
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
                np.array([seqs[s][m] for s in ids]),
                np.array([base[s][m] for s in ids]),
                m in LOWER_IS_BETTER,
                seed,
                None if group_of is None else [group_of(s) for s in ids],
            )
            for m in metrics
        }
    return out


def scene_of(sequence_id: str) -> str:
    """The scene of a manifest sequence id ``<scene>/<sequence>``: its bootstrap group."""
    return sequence_id.split("/", 1)[0]


def most_pairs(paired: Mapping[str, Mapping[str, dict]], key: str = "pairs") -> int:
    """The most pairs (``key="groups"``: groups) a method's metric was compared on (a table title's count)."""
    return max((c[key] for metrics in paired.values() for c in metrics.values()), default=0)


def _paired_cell(c: dict | None, fmt: str) -> str:
    """A table cell ``+0.025 [-0.074, +0.121] 12/5/18``: mean difference, 95 % interval, wins/ties/losses."""
    if c is None or math.isnan(c["mean_diff"]):
        return "-"
    lo, hi = c["ci95"]
    ci = "" if math.isnan(lo) else f" [{lo:{fmt}}, {hi:{fmt}}]"
    return f"{c['mean_diff']:{fmt}}{ci} {c['wins']}/{c['ties']}/{c['losses']}"


def paired_block(
    title: str,
    note: str,
    paired: Mapping[str, Mapping[str, dict]],
    columns: Sequence[tuple[str, str]],
    fmt: str = "+.3f",
    row_head: str = "method",
) -> list[str]:
    """Markdown lines of one baseline's table: ``title``, ``note`` (how to read it), a row per method.

    ``paired`` is ``{method: {metric: paired_difference}}``, ``columns`` ``(metric, header)`` pairs;
    ``row_head`` heads the first column.
    """
    lines = [title, "", note, "", f"| {row_head} | " + " | ".join(h for _, h in columns) + " |"]
    lines.append("|---" * (len(columns) + 1) + "|")
    for name, metrics in paired.items():
        lines.append(
            f"| {name} | " + " | ".join(_paired_cell(metrics.get(k), fmt) for k, _ in columns) + " |"
        )
    return lines
