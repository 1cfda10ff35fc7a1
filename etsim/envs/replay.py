"""The VO back-end replayed on an evaluation's logged features: VO settings scored on fixed feature streams.

``etsim eval vo`` keeps each episode's actions (``episode.npz``). Feeding them again through
:class:`~etsim.vo.odometry.FeatureOdometry` with the episode's own VO seed gives the logged estimate bit
for bit; with other :class:`~etsim.vo.odometry.OdometryConfig` settings it tells what they would have
made of the same features, in seconds instead of re-running trackers. It is open loop: the camera keeps
the path the logged estimate steered it on, so a closed-loop run of the new settings is the final word.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from etsim.envs.evaluation import EpisodeLog, agent_summary
from etsim.errors import EtsimError
from etsim.vo.metrics import trajectory_metrics
from etsim.vo.odometry import FeatureOdometry, OdometryConfig

#: The metrics a replay compares, logged against replayed.
REPLAY_KEYS = ("drift_pct", "ATE_rmse_m", "RPE_trans_m", "rot_drift_deg_per_m")


def replay_estimate(log: EpisodeLog, config: OdometryConfig) -> np.ndarray:
    """The estimated poses (T, 4, 4) that ``config`` makes of the episode's logged features."""
    if log.odometry_seed < 0:
        raise EtsimError(
            f"{log.agent} {log.episode}: the log has no VO seed (written before etsim kept it); "
            "run `etsim eval vo` again to replay it"
        )
    vo = FeatureOdometry(log.T_wc_gt[0], config, seed=log.odometry_seed)
    steps = zip(log.features_ids, log.features_points, log.features_valid, strict=True)
    return np.stack([vo.update(ids, points, valid).T_wc for ids, points, valid in steps])


def replay_run(run: str | Path, config: OdometryConfig) -> dict[str, Any]:
    """Replay the run's episodes: per agent and episode, logged and replayed metrics.

    The episodes are those ``RUN/results.json`` lists (``RUN/<agent>/<episode>/episode.npz``), so the logs
    of an earlier run into the same folder that this one did not repeat are left out; a run without
    ``results.json`` (stopped before its end) replays every log it holds.

    Returns ``{"agents": {NAME: {"mean": {...}, "sem": {...}, "episodes": [{...}]}}}`` (``results.json``'s
    schema, :func:`~etsim.envs.evaluation.agent_summary`), each ``{...}`` holding ``logged_<key>`` and
    ``replayed_<key>`` for :data:`REPLAY_KEYS`; an episode also holds ``same`` (the replayed estimate
    equals the logged one exactly), the mean its share.
    """
    run = Path(run)
    index = run / "results.json"
    if index.is_file():
        try:
            listed = json.loads(index.read_text())["agents"]
            logs = [run / a / e["episode"] / "episode.npz" for a, r in listed.items() for e in r["episodes"]]
        except (json.JSONDecodeError, KeyError, TypeError) as err:
            raise EtsimError(f"{index}: not an `etsim eval vo` results file ({err!r})") from None
        missing = [p for p in logs if not p.is_file()]
        if missing:
            raise EtsimError(f"{missing[0]}: listed in {index} but missing")
    else:
        logs = sorted(run.glob("*/*/episode.npz"))
    if not logs:
        raise EtsimError(f"{run}: no <agent>/<episode>/episode.npz (a folder `etsim eval vo --out` wrote)")
    rows: dict[str, list[dict[str, Any]]] = {}
    for path in logs:
        log = EpisodeLog.load(path)
        est = replay_estimate(log, config)
        logged = trajectory_metrics(log.t, log.T_wc_gt, log.T_wc_est)
        replayed = trajectory_metrics(log.t, log.T_wc_gt, est)
        row: dict[str, Any] = {"episode": log.episode, "scene": log.scene, "seed": log.seed}
        row |= {f"logged_{k}": logged[k] for k in REPLAY_KEYS}
        row |= {f"replayed_{k}": replayed[k] for k in REPLAY_KEYS}
        row["same"] = bool(np.array_equal(est, log.T_wc_est))
        rows.setdefault(log.agent, []).append(row)
    return {"agents": {name: agent_summary(r) for name, r in rows.items()}}


def replay_table(results: dict[str, Any]) -> str:
    """Markdown, one row per agent: episodes, logged -> replayed drift %, ATE, and how many are the same."""
    lines = [
        "| agent | episodes | drift (%) logged | replayed | ATE (m) logged | replayed | same estimate |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in results["agents"].items():
        m, n = r["mean"], len(r["episodes"])
        same = sum(e["same"] for e in r["episodes"])
        lines.append(
            f"| {name} | {n} | {m['logged_drift_pct']:.4g} | {m['replayed_drift_pct']:.4g} | "
            f"{m['logged_ATE_rmse_m']:.4g} | {m['replayed_ATE_rmse_m']:.4g} | {same} of {n} |"
        )
    return "\n".join(lines) + "\n"
