"""Closed-loop VO evaluation: agents x scenes x episodes in the EventVO env, drift metrics and files.

:func:`run_logged_episode` plays one episode and keeps what a recording or a table needs
(:class:`EpisodeLog`); :func:`evaluate_vo` runs every agent on every scene's episodes and writes::

    OUT/results.json                  {"agents": {NAME: {"mean", "sem", "episodes"}}, "paired", ...}
                                      (agent_summary; paired_agents for each compare_to baseline)
    OUT/table.md                      one row per agent, a paired block per baseline (vo_table)
    OUT/<agent>/<scene>_<i>/gt.tum    true camera poses (TUM), est.tum the estimate, episode.npz the log
    OUT/<agent>/<scene>_<i>/metrics.json  the episode's row and its settings' digest, written last

Every file is written atomically; ``results.json`` once, at the end. Episodes run one after another, in
worker processes or on a Ray cluster (:func:`run_episode_task`, :mod:`etsim.tasks`), with the same
results at the same thread count; a killed run resumes at the episodes without a ``metrics.json``.
Episode ``i`` of every scene runs with seed ``seed + i`` for every agent, so agents meet the same
sensors; the same seed gives the same results, timings excepted (``wall_s_per_sim_s``,
``agent_s_per_sim_s``). Agents are anything with ``name``, ``reset(obs, info, sensor)`` and
``act(obs, info)`` (:class:`VOAgent`; the ``agents`` package implements it), made per episode by a
factory that is given the env (its slots ``config.max_features`` and mode).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import etsim
from etsim.envs.config import EnvConfig, load_env_config
from etsim.envs.event_vo import EventVOEnv
from etsim.errors import EtsimError
from etsim.eval.comparison import compare_methods, most_pairs, paired_block
from etsim.eval.trackers import Sensor
from etsim.files import atomic_path, write_text_atomic
from etsim.scene.library import resolve_scene
from etsim.scene.spec import SceneSpec
from etsim.tasks import run_tasks
from etsim.vo.metrics import trajectory_metrics
from etsim.vo.track_error import error_walk_px, errors_after_first_sight, first_sight_offsets_px
from etsim.vo.tum import write_tum

#: Images (RGB, events, depth) kept per sim second of an episode log and its recording.
IMAGE_RATE_HZ = 15.0
#: Seconds over which ``feature_walk_px`` measures how a feature's error changes: the VO's keyframe span
#: (48 steps at 240 Hz), the time a feature's drift has to spoil one fit.
WALK_SPAN_S = 0.2
#: Columns of table.md: (key of an episode's metrics, header).
TABLE_COLUMNS = (
    ("ATE_rmse_m", "ATE (m)"),
    ("RPE_trans_m", "RPE (m)"),
    ("RPE_rot_deg", "RPE (deg)"),
    ("drift_pct", "drift (%)"),
    ("rot_drift_deg_per_m", "rot. drift (deg/m)"),
    ("features_per_step", "features/step"),
    ("feature_error_px", "feature err. (px)"),
    ("wall_s_per_sim_s", "wall s / sim s"),
)
#: The metrics :func:`paired_agents` pairs against a baseline agent (each lower-is-better: in
#: :data:`etsim.eval.comparison.LOWER_IS_BETTER`).
PAIRED_METRICS = ("ATE_rmse_m", "RPE_trans_m", "drift_pct", "rot_drift_deg_per_m")
#: Metrics that measure the machine, not the episode: left out of "same seed, same results".
TIMING_KEYS = ("wall_s", "wall_s_per_sim_s", "agent_s_per_sim_s")
#: An episode's file, written after its others: its results.json row and the digest of its settings.
EPISODE_FILE = "metrics.json"


class VOAgent(Protocol):
    """What the evaluation drives: an ``agents.base.Agent`` in features mode."""

    name: str

    def reset(self, obs: dict[str, np.ndarray], info: dict[str, Any], sensor: Sensor) -> None:
        """Start an episode."""

    def act(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> dict[str, np.ndarray]:
        """The features action for ``obs``."""


AgentFactory = Callable[[EventVOEnv], VOAgent]


@dataclass
class EpisodeLog:
    """One episode, step ``k`` at the pose time ``t[k]``: poses, VO numbers, features, some images.

    ``features_*`` are the agent's action of step ``k`` and ``oracle_*`` the ground-truth features of the
    same observation (camera frame, metres, ``M`` slots). Images belong to steps ``image_steps``: the
    env's ``render()`` (RGB with the previous action's features drawn), the signed event count of the
    step's SBT-Max tensor (ON cells minus OFF cells) and, mono+depth, the depth reading.
    """

    agent: str
    scene: str
    episode: str
    seed: int
    K: np.ndarray  # (3, 3)
    width: int
    height: int
    baseline: float  # m; NaN for mono+depth
    t: np.ndarray  # (T,) s
    T_wc_gt: np.ndarray  # (T, 4, 4)
    T_wc_est: np.ndarray  # (T, 4, 4)
    drift_m: np.ndarray  # (T,)
    ate_rmse_m: np.ndarray  # (T,)
    n_features: np.ndarray  # (T,) int
    n_inliers: np.ndarray  # (T,) int
    vo_ok: np.ndarray  # (T,) bool
    features_ids: np.ndarray  # (T, M) int64
    features_points: np.ndarray  # (T, M, 3) float32
    features_valid: np.ndarray  # (T, M) bool
    oracle_ids: np.ndarray  # (T, M) int64
    oracle_points: np.ndarray  # (T, M, 3) float32
    oracle_valid: np.ndarray  # (T, M) bool
    ref_gray: np.ndarray  # (H, W) float32
    image_steps: np.ndarray  # (F,) int, indices into t
    rgb: np.ndarray  # (F, H, W, 3) uint8
    event_count: np.ndarray  # (F, H, W) int8
    depth: np.ndarray  # (F, H, W) float16 m; (0, H, W) for stereo
    terminated: bool
    wall_s: float
    agent_s: float
    odometry_seed: int = -1  # the env's VO seed; -1 in logs written before it was kept

    @property
    def sim_seconds(self) -> float:
        """Sim time the episode covered: its steps times the step length."""
        return float(len(self.t) * (self.t[1] - self.t[0])) if len(self.t) > 1 else 0.0

    def save(self, path: str | Path) -> Path:
        """Write the log as a compressed ``.npz`` atomically."""
        arrays = {f.name: np.asarray(getattr(self, f.name)) for f in fields(self)}
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)
        return Path(path)

    @classmethod
    def load(cls, path: str | Path) -> EpisodeLog:
        """Read a log written by :meth:`save`; an error naming the file and a missing key."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                # a field with a default (one that older logs lack) may be missing
                names = [f.name for f in fields(cls) if f.name in data or f.default is MISSING]
                values = {name: data[name] for name in names}
        except KeyError as err:
            raise EtsimError(f"{path}: not an episode log (no array {err})") from None
        except (OSError, ValueError) as err:
            raise EtsimError(f"{path}: not a readable episode log ({err})") from None
        for f in fields(cls):
            if f.type in ("str", "int", "float", "bool") and f.name in values:
                values[f.name] = {"str": str, "int": int, "float": float, "bool": bool}[f.type](
                    values[f.name]
                )
        return cls(**values)


def run_logged_episode(
    env: gym.Env,
    agent: VOAgent,
    *,
    seed: int,
    name: str | None = None,
    scene: str = "",
    episode: str = "",
    image_rate_hz: float = IMAGE_RATE_HZ,
) -> EpisodeLog:
    """Play one episode of ``agent`` (logged as ``name``, default its own) in ``env`` and log it.

    The env must be made with ``render_mode="rgb_array"`` (the log keeps its images).
    """
    base: EventVOEnv = env.unwrapped
    if base.render_mode != "rgb_array":
        raise EtsimError(
            "run_logged_episode: make the env with render_mode='rgb_array' (the log keeps images)"
        )
    every = max(1, round(base.config.tracking_rate_hz / image_rate_hz))
    rows: dict[str, list] = {
        k: [] for k in ("t", "gt", "est", "drift", "ate", "nf", "ni", "ok", "act", "oracle")
    }
    images: dict[str, list] = {"steps": [], "rgb": [], "events": [], "depth": []}
    start = time.perf_counter()
    obs, info = env.reset(seed=seed)
    clock = time.perf_counter()
    agent.reset(obs, info, base.sensor)
    agent_s = time.perf_counter() - clock
    ref_gray = obs["ref_gray"].copy()
    oracle, frame, k, terminated = info["oracle"], env.render(), 0, False
    while True:
        if k % every == 0:
            tensor = obs["events"]
            count = np.count_nonzero(tensor[1::2], axis=0) - np.count_nonzero(tensor[0::2], axis=0)
            images["steps"].append(k)
            images["rgb"].append(frame)
            images["events"].append(count.astype(np.int8))
            if "depth" in obs:
                images["depth"].append(obs["depth"].astype(np.float16))
        clock = time.perf_counter()
        action = agent.act(obs, info)
        agent_s += time.perf_counter() - clock
        obs, _, terminated, truncated, info = env.step(action)
        rows["t"].append(info["pose_t"])
        rows["gt"].append(info["T_wc_gt"])
        rows["est"].append(info["T_wc_est"])
        rows["drift"].append(info["drift_m"])
        rows["ate"].append(info["ate_rmse_m"])
        rows["nf"].append(info["n_features"])
        rows["ni"].append(info["n_inliers"])
        rows["ok"].append(info["vo_ok"])
        rows["act"].append({key: np.asarray(action[key]) for key in ("ids", "points", "valid")})
        rows["oracle"].append(oracle)
        oracle, k = info["oracle"], k + 1
        if terminated or truncated:
            break
        frame = env.render() if k % every == 0 else None
    wall_s = time.perf_counter() - start
    H, W = base.config.height, base.config.width

    def stack(items: list, key: str, dtype: type) -> np.ndarray:
        """One field of the actions or oracle features over the steps."""
        return np.stack([np.asarray(item[key]) for item in items]).astype(dtype)

    return EpisodeLog(
        agent=agent.name if name is None else name,
        scene=scene,
        episode=episode,
        seed=int(seed),
        K=np.asarray(base.sensor.K),
        width=W,
        height=H,
        baseline=math.nan if base.sensor.baseline is None else float(base.sensor.baseline),
        t=np.asarray(rows["t"], np.float64),
        T_wc_gt=np.stack(rows["gt"]),
        T_wc_est=np.stack(rows["est"]),
        drift_m=np.asarray(rows["drift"], np.float64),
        ate_rmse_m=np.asarray(rows["ate"], np.float64),
        n_features=np.asarray(rows["nf"], np.int64),
        n_inliers=np.asarray(rows["ni"], np.int64),
        vo_ok=np.asarray(rows["ok"], bool),
        features_ids=stack(rows["act"], "ids", np.int64),
        features_points=stack(rows["act"], "points", np.float32),
        features_valid=stack(rows["act"], "valid", bool),
        oracle_ids=stack(rows["oracle"], "ids", np.int64),
        oracle_points=stack(rows["oracle"], "points", np.float32),
        oracle_valid=stack(rows["oracle"], "valid", bool),
        ref_gray=ref_gray,
        image_steps=np.asarray(images["steps"], np.int64),
        rgb=np.stack(images["rgb"]),
        event_count=np.stack(images["events"]),
        depth=np.stack(images["depth"]) if images["depth"] else np.zeros((0, H, W), np.float16),
        terminated=bool(terminated),
        wall_s=float(wall_s),
        agent_s=float(agent_s),
        odometry_seed=base.odometry_seed,
    )


def episode_metrics(log: EpisodeLog) -> dict[str, Any]:
    """The episode's row of results.json: drift metrics, features, VO health, timings.

    ``feature_error_px`` is the median of :func:`~etsim.vo.track_error.first_sight_errors_px` (NaN when
    no feature was sent twice); ``feature_walk_px`` is :func:`~etsim.vo.track_error.error_walk_px` over
    :data:`WALK_SPAN_S` (NaN when no feature was sent that far apart): ``oracle:Wpx@0.2s`` flies the
    ground truth with a walk of that size.
    """
    if len(log.t) < 2:
        raise EtsimError(f"{log.agent} {log.episode}: the episode ended after {len(log.t)} step(s)")
    sim_s = log.sim_seconds
    steps, ids, offsets = first_sight_offsets_px(
        log.features_ids, log.features_points, log.features_valid, log.T_wc_gt, log.K
    )
    _, errors = errors_after_first_sight(steps, ids, offsets)
    lag = max(1, round(WALK_SPAN_S / float(np.median(np.diff(log.t)))))
    return {
        "episode": log.episode,
        "scene": log.scene,
        "seed": log.seed,
        **trajectory_metrics(log.t, log.T_wc_gt, log.T_wc_est),
        "final_drift_m": float(log.drift_m[-1]),
        "features_per_step": float(log.n_features.mean()),
        "feature_error_px": float(np.median(errors)) if errors.size else math.nan,
        "feature_walk_px": error_walk_px(steps, ids, offsets, lag),
        "inliers_per_step": float(log.n_inliers.mean()),
        "vo_ok_share": float(log.vo_ok.mean()),
        "steps": len(log.t),
        "terminated": log.terminated,
        "wall_s": log.wall_s,
        "wall_s_per_sim_s": log.wall_s / sim_s,
        "agent_s_per_sim_s": log.agent_s / sim_s,
    }


def _metric_values(rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Every numeric metric's values over the episodes, as floats (the seed is not a metric)."""
    keys = [k for k, v in rows[0].items() if isinstance(v, int | float) and k != "seed"]
    return {key: np.array([float(r[key]) for r in rows]) for key in keys}


def mean_metrics(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Mean over episodes of every numeric metric (NaN-aware; NaN where no episode has a value)."""
    return {
        key: float(np.nanmean(values)) if np.isfinite(values).any() else math.nan
        for key, values in _metric_values(rows).items()
    }


def sem_metrics(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Standard error of each mean over episodes (sample SD / sqrt(n) of the finite values; NaN below 2).

    Closed-loop episodes scatter widely (one episode's drift % by 2-5 points in the bundled scenes), so a
    mean is read with its standard error: two agents closer than about two of them are not told apart.
    """
    out = {}
    for key, values in _metric_values(rows).items():
        finite = values[np.isfinite(values)]
        out[key] = float(finite.std(ddof=1) / np.sqrt(finite.size)) if finite.size >= 2 else math.nan
    return out


def paired_agents(rows: dict[str, list[dict[str, Any]]], baseline: str) -> dict[str, dict[str, dict]]:
    """Every other agent against ``baseline``, episode by episode (the same scene and seed).

    ``{agent: {metric: paired_difference}}`` for :data:`PAIRED_METRICS` (all lower-is-better): the
    closed loop scatters widely from episode to episode, and an episode's scene and seed are shared by
    the agents, so their difference per episode is what tells two agents apart.
    """
    if baseline not in rows:
        raise EtsimError(f"compare to {baseline!r}: not among the agents {list(rows)}")
    per_episode = {
        name: {r["episode"]: {m: float(r[m]) for m in PAIRED_METRICS} for r in agent_rows}
        for name, agent_rows in rows.items()
    }
    return compare_methods(per_episode, baseline)


def agent_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """One agent's entry of ``results.json``: ``{"mean", "sem", "episodes"}`` over its episode rows."""
    return {"mean": mean_metrics(rows), "sem": sem_metrics(rows), "episodes": rows}


@dataclass(frozen=True)
class EpisodeTask:
    """One episode of one agent in plain values: it pickles for processes and Ray (a module-level factory)."""

    factory: AgentFactory
    name: str
    env_id: str
    scene: str
    spec_json: str
    config_json: str
    seed: int
    episode: str
    image_rate_hz: float
    folder: str
    digest: str
    on_episode: Callable[[EpisodeLog, Path], None] | None


#: The env of this process's last episode, by (env id, scene, config): the next episode in the same
#: scene resets it (the same as a new env, by seed), instead of building the scene and renderer again.
_ENV: dict[tuple[str, str, str], gym.Env] = {}


def _episode_env(task: EpisodeTask) -> gym.Env:
    """The env for ``task``: this process's last one when it has the same scene and config."""
    key = (task.env_id, task.spec_json, task.config_json)
    if key not in _ENV:
        close_episode_env()
        spec = SceneSpec.model_validate_json(task.spec_json)
        cfg = EnvConfig.model_validate_json(task.config_json)
        _ENV[key] = gym.make(task.env_id, scene=spec, config=cfg, render_mode="rgb_array")
    return _ENV[key]


def close_episode_env() -> None:
    """Close the env :func:`run_episode_task` keeps between episodes."""
    while _ENV:
        _ENV.popitem()[1].close()


def run_episode_task(task: EpisodeTask) -> tuple[str, str, dict[str, Any]]:
    """Play one episode, write its files (``metrics.json`` last: the episode is finished); its row.

    Returns ``(agent name, episode, results.json row)``; ``task.on_episode(log, folder)`` runs after
    the log's files are written, in the process that played the episode.
    """
    env = _episode_env(task)
    log = run_logged_episode(
        env,
        task.factory(env.unwrapped),
        seed=task.seed,
        name=task.name,
        scene=task.scene,
        episode=task.episode,
        image_rate_hz=task.image_rate_hz,
    )
    folder = Path(task.folder)
    write_tum(folder / "gt.tum", log.t, log.T_wc_gt)
    write_tum(folder / "est.tum", log.t, log.T_wc_est)
    log.save(folder / "episode.npz")
    if task.on_episode is not None:
        task.on_episode(log, folder)
    row = episode_metrics(log)
    record = {"settings_sha256": task.digest, "metrics": row}
    write_text_atomic(folder / EPISODE_FILE, json.dumps(record, indent=1))
    return task.name, task.episode, row


def finished_episode(folder: Path, digest: str) -> dict[str, Any] | None:
    """The row of an episode finished in ``folder`` with the settings of ``digest``; None if there is none."""
    path = folder / EPISODE_FILE
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    if not isinstance(record, dict) or record.get("settings_sha256") != digest:
        return None
    return record.get("metrics")


def evaluate_vo(
    agents: dict[str, AgentFactory],
    scenes: list[str],
    out: str | Path,
    *,
    episodes: int = 1,
    seconds: float = 2.0,
    config: dict[str, Any] | str | Path | None = None,
    stereo: bool = False,
    seed: int = 0,
    image_rate_hz: float = IMAGE_RATE_HZ,
    on_episode: Callable[[EpisodeLog, Path], None] | None = None,
    compare_to: Sequence[str] = (),
    workers: int = 1,
    ray_address: str | None = None,
    threads: int | None = None,
    settings: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run every agent on ``episodes`` episodes of ``seconds`` per scene; write the files of the module doc.

    ``config`` is an env config (dict, YAML path or None for the default) whose ``episode_seconds``
    ``seconds`` replaces. ``on_episode(log, folder)`` runs after each episode's files are written (the
    CLI writes its recording there). Each agent named in ``compare_to`` is a baseline every other agent
    is paired with, episode by episode (``results.json``'s ``paired``: :func:`paired_agents`). Returns
    the results dict written to ``results.json``.

    The episodes run as :func:`etsim.tasks.run_tasks` runs them: in ``workers`` processes or on the Ray
    cluster at ``ray_address``, torch and numba on ``threads`` threads each; the factories and
    ``on_episode`` must then pickle (module-level functions, ``functools.partial``). An episode whose
    folder holds a ``metrics.json`` of the same settings (these arguments, the episode's seed, the
    per-episode thread count and ``settings``: what else the agents depend on, such as a checkpoint) is
    not run again: a killed run resumes at the episodes it had not finished.
    """
    if not agents or not scenes or episodes < 1 or not seconds > 0:
        raise EtsimError(
            f"evaluate_vo: need agents, scenes, episodes >= 1 and seconds > 0, got {list(agents)}, "
            f"{scenes}, {episodes}, {seconds}"
        )
    unknown = [b for b in compare_to if b not in agents]
    if unknown:
        raise EtsimError(f"compare to {unknown[0]!r}: not among the agents run, {list(agents)}")
    stems = [Path(scene).stem for scene in scenes]  # the episodes' folder names
    twice = sorted({stem for stem in stems if stems.count(stem) > 1})
    if twice:
        raise EtsimError(f"scenes {list(scenes)}: {twice[0]!r} twice; its episodes would share folders")
    specs = [resolve_scene(scene) for scene in scenes]  # a bad scene fails before the others have run
    cfg = load_env_config(config).model_copy(update={"episode_seconds": float(seconds)})
    cfg = load_env_config(cfg.model_dump(mode="json"))  # validated again with the new length
    out = Path(out)
    env_id = next(i for i, s in etsim.ENV_IDS.items() if s == stereo)
    per_episode_threads = threads if threads is not None else (1 if workers > 1 or ray_address else None)
    rows: dict[tuple[str, str], dict[str, Any]] = {}
    order, tasks = [], []
    for scene, spec in zip(scenes, specs, strict=True):
        for name, factory in agents.items():
            for i in range(episodes):
                episode = f"{Path(scene).stem}_{i:03d}"
                common = {"env_id": env_id, "scene": scene, "spec_json": spec.model_dump_json()}
                common |= {"config_json": cfg.model_dump_json(), "seed": seed + i, "episode": episode}
                digest = _settings_digest(
                    {**common, "name": name, "image_rate_hz": image_rate_hz, "threads": per_episode_threads},
                    settings or {},
                )
                folder = out / name / episode
                order.append((name, episode))
                done = finished_episode(folder, digest)
                if done is not None:
                    rows[name, episode] = done
                    continue
                task = EpisodeTask(
                    factory=factory,
                    name=name,
                    image_rate_hz=image_rate_hz,
                    folder=str(folder),
                    digest=digest,
                    on_episode=on_episode,
                    **common,
                )
                tasks.append((task,))
    results_of = run_tasks(run_episode_task, tasks, workers=workers, ray_address=ray_address, threads=threads)
    with tqdm(total=len(order), initial=len(rows), desc="eval vo", unit="episode", disable=None) as bar:
        try:
            for name, episode, row in results_of:
                rows[name, episode] = row
                bar.set_postfix_str(f"{name} {episode}")
                bar.update()
        finally:
            close_episode_env()
    by_agent = {name: [rows[n, e] for n, e in order if n == name] for name in agents}
    results = {
        "agents": {name: agent_summary(r) for name, r in by_agent.items()},
        "paired": {b: paired_agents(by_agent, b) for b in compare_to},
        "env": env_id,
        "scenes": list(scenes),
        "episodes": episodes,
        "seconds": float(seconds),
        "seed": seed,
        "config": cfg.model_dump(mode="json"),
    }
    write_text_atomic(out / "results.json", json.dumps(results, indent=1))
    write_text_atomic(out / "table.md", vo_table(results))
    return results


def _settings_digest(episode: dict[str, Any], settings: dict[str, Any]) -> str:
    """SHA-256 of what an episode's row depends on: its ``metrics.json`` is reused only under the same."""
    text = json.dumps({"episode": episode, "settings": settings}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _cell(value: float | None) -> str:
    """A table cell: 4 significant digits, ``-`` for a missing or NaN value."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.4g}"


def vo_table(results: dict[str, Any]) -> str:
    """Markdown: one row per agent, the means over its episodes (:data:`TABLE_COLUMNS`).

    With two episodes or more the drift's cell also gives its standard error (``5.99 ± 0.88``).
    """
    scenes = ", ".join(Path(s).stem for s in results["scenes"])
    title = (
        f"### Closed-loop VO ({results['env']}, {scenes}; {results['episodes']} episode(s) of "
        f"{results['seconds']:g} s, {results['config']['width']} x {results['config']['height']})"
    )
    lines = [title, "", "| agent | " + " | ".join(h for _, h in TABLE_COLUMNS) + " |"]
    lines.append("|---" * (len(TABLE_COLUMNS) + 1) + "|")
    drift = [k for k, _ in TABLE_COLUMNS].index("drift_pct")
    for name, r in results["agents"].items():
        cells = [_cell(r["mean"].get(k)) for k, _ in TABLE_COLUMNS]
        if math.isfinite(sem := r["sem"]["drift_pct"]):
            cells[drift] += f" ± {sem:.2g}"
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    for baseline, agents in results.get("paired", {}).items():
        title = f"### Paired against {baseline} ({most_pairs(agents)} episodes, the same scenes and seeds)"
        note = (
            "Agent minus baseline, averaged over the episodes; in brackets its 95 % bootstrap interval; "
            "then the episodes where the agent is lower / equal / higher."
        )
        columns = [(k, h) for k, h in TABLE_COLUMNS if k in PAIRED_METRICS]
        lines += ["", *paired_block(title, note, agents, columns, "+.3g", row_head="agent")]
    return "\n".join(lines) + "\n"
