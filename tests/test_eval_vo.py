"""Closed-loop VO: the E-TraMamba agent in the env, `etsim eval vo` files, recordings, determinism, demo."""

from __future__ import annotations

import dataclasses
import json

import cv2
import gymnasium as gym
import numpy as np
import pytest
import torch

import agents.etramamba as etramamba_agent
import etsim
from agents import ETraMambaAgent, KLTAgent, OracleNoise, make_agent, run_episode
from etsim.cli import eval_vo_cmd
from etsim.cli.main import build_parser, main
from etsim.envs.evaluation import (
    TIMING_KEYS,
    EpisodeLog,
    evaluate_vo,
    paired_agents,
    sem_metrics,
    vo_table,
)
from etsim.eval.baselines import bilinear, epipolar_disparity, event_image
from etsim.eval.learned import LearnedTracker
from etsim.events.representations import events_from_sbt, merge_sbt_max, sbt_max
from etsim.events.types import make_events
from etsim.geometry import project
from etsim.models.config import ModelConfig
from etsim.models.etramamba import ETraMamba
from etsim.train.checkpoint import save_checkpoint
from etsim.vo.tum import read_tum

SMALL = {"width": 96, "height": 72}
#: A model small enough to run a window in milliseconds (window 6: refined every 3 steps).
TINY = {
    "d_model": 16,
    "d_state": 4,
    "groups": 1,
    "iterations": 1,
    "window": 6,
    "patch_size": 11,
    "cnn_channels": (8,),
    "cnn_strides": (2,),
    "cnn_pool": 2,
    "corr_hidden": 16,
    "pos_hidden": 16,
    "fusion_hidden": 16,
    "head_hidden": 16,
    "affine_hidden": 8,
    "xy_bins": 9,
    "disparity_bins": 17,
    "disparity_max_px": 32.0,
}
EPISODE_KEYS = {"ATE_rmse_m", "RPE_trans_m", "drift_pct", "rot_drift_deg_per_m", "path_length_m"}
EPISODE_KEYS |= {"features_per_step", "wall_s_per_sim_s", "episode", "scene", "seed", "steps"}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    """Random-weight tiny checkpoints, mono+depth and stereo (and mono+depth with the warm-up windows)."""
    folder = tmp_path_factory.mktemp("ckpt")
    paths = {}
    for name, mode, warmup in [
        ("mono_depth", "mono_depth", False),
        ("stereo", "stereo", False),
        ("warmup", "mono_depth", True),
    ]:
        torch.manual_seed(0)
        cfg = ModelConfig(mode=mode, warmup=warmup, **TINY)
        payload = {"model": ETraMamba(cfg).state_dict(), "model_config": cfg.model_dump(mode="json")}
        paths[name] = save_checkpoint(folder / f"{name}.pt", payload)
    return paths


def _agent(checkpoint, **options) -> ETraMambaAgent:
    """The tests' agent: 20 queries, every feature kept, one env step per tracker step, unless ``options``."""
    defaults = {"max_features": 64, "n_queries": 20, "min_confidence": 0.0, "stride": 1}
    return ETraMambaAgent(checkpoint, **{**defaults, **options})


def _actions(
    env_id: str, agent: ETraMambaAgent, seconds: float, observations: list | None = None
) -> list[dict]:
    """Every action of one episode (the env checks each one); each one's observation into ``observations``."""
    env = gym.make(env_id, scene="office", config={**SMALL, "episode_seconds": seconds})
    actions = []

    class Recorder:
        name = agent.name

        def reset(self, obs, info, sensor):
            agent.reset(obs, info, sensor)

        def act(self, obs, info):
            if observations is not None:
                observations.append(obs)
            actions.append(agent.act(obs, info))
            return actions[-1]

    run_episode(env, Recorder(), seed=0)
    env.close()
    return actions


def _check_ids(actions: list[dict]) -> list[set]:
    """Valid ids are unique per action and an id, once gone, never comes back; the ids per step."""
    seen, gone, per_step = set(), set(), []
    for a in actions:
        ids = a["ids"][a["valid"].astype(bool)]
        assert len(set(ids.tolist())) == len(ids)
        present = set(a["ids"][: np.count_nonzero(a["ids"])].tolist())  # alive slots, valid or not
        assert not present & gone, present & gone
        gone |= seen - present
        seen |= present
        per_step.append(set(ids.tolist()))
    return per_step


def test_events_from_sbt_inverts_sbt_max():
    rng = np.random.default_rng(0)
    n, t0, t1 = 3000, 1000, 5167
    t = np.sort(rng.integers(t0 + 1, t1, n))
    events = make_events(rng.integers(0, 30, n), rng.integers(0, 20, n), t, rng.random(n) < 0.5)
    tensor = sbt_max(events, t0, t1, 20, 30)
    back = events_from_sbt(tensor, t0, t1)
    np.testing.assert_array_equal(sbt_max(back, t0, t1, 20, 30), tensor)
    assert np.all(np.diff(back["t"]) >= 0) and len(back) == np.count_nonzero(tensor)


def test_event_image_adds_each_cells_contrast_and_decays_to_the_mean():
    """A flat frame plus one step: a pixel gains c_on per ON cell and loses c_off per OFF cell of the SBT-Max
    tensor (counted by hand below), and a step of dt decays the rest towards the frame's mean."""
    t0, t1, H, W = 0, 5000, 20, 30
    # pixel (x 7, y 5): ON events in two of the five bins and one OFF event; pixel (x 2, y 3): one OFF
    events = make_events(
        np.array([7, 2, 7, 7]),
        np.array([5, 3, 5, 5]),
        np.array([100, 300, 2100, 4100]),
        np.array([True, False, True, False]),
    )
    image = etramamba_agent.EventImage(np.full((H, W), 0.5, np.float32), (0.2, 0.25), 10.0, 20.0)
    flat = image._log.copy()
    image.update(sbt_max(events, t0, t1, H, W), 1 / 240)
    change = image._log - flat
    expected = np.zeros((H, W))
    expected[5, 7], expected[3, 2] = 2 * 0.2 - 0.25, -0.25
    np.testing.assert_allclose(change, expected, atol=1e-12)
    # an empty step: what differs from the mean decays by exp(-cutoff dt)
    image.update(np.zeros((10, H, W), np.float32), 0.05)
    np.testing.assert_allclose(image._log - flat, expected * np.exp(-10.0 * 0.05), atol=1e-12)


@pytest.mark.parametrize("env_id", list(etsim.ENV_IDS))
def test_etramamba_agent_actions_pass_the_env_checks_with_unique_stable_ids(env_id, checkpoints):
    stereo = etsim.ENV_IDS[env_id]
    agent = _agent(checkpoints["stereo" if stereo else "mono_depth"], min_confidence=0.3)
    actions = _actions(env_id, agent, 0.05)
    per_step = _check_ids(actions)
    assert len(actions) == 12 and all(a["points"].shape == (64, 3) for a in actions)
    # valid at the queries' step (mono+depth: reset; stereo: the first step) and where a window ends
    # (window 6: the group's steps 2, 5, 8, ...), never at the extrapolated steps between
    first = 1 if stereo else 0
    assert len(per_step[first]) >= 10
    assert per_step[first + 2] and per_step[first + 2] <= per_step[first]
    ends = {first, *range(first + 2, len(actions), 3)}
    assert all(ids == set() for k, ids in enumerate(per_step) if k not in ends)
    assert all(np.isfinite(a["points"]).all() for a in actions)


def test_features_are_sent_from_the_first_warmup_refinement(checkpoints):
    """With the warm-up windows the tracker refines [0, 2) at step 1 and [0, 3) at step 2: the features are
    valid there, not only from the first full partial window (step 2 here, w/2 - 1), then at step 5."""
    agent = _agent(checkpoints["warmup"])
    per_step = _check_ids(_actions("etsim/EventVO-v0", agent, 0.05))
    assert len(per_step[0]) >= 10 and per_step[1] == per_step[0] and per_step[2] == per_step[0]
    assert per_step[3] == per_step[4] == set() and per_step[5] == per_step[0]


def test_extrapolated_steps_are_sent_only_when_asked(checkpoints):
    agent = _agent(checkpoints["mono_depth"], send_extrapolated=True)
    per_step = _check_ids(_actions("etsim/EventVO-v0", agent, 0.05))
    assert per_step[1] == set() and all(ids == per_step[0] for ids in per_step[2:])


@pytest.mark.parametrize("depth_from", ["sensor", "model"])
def test_mono_features_take_their_depth_from_the_map_at_their_pixel(checkpoints, depth_from):
    """Sent points project to a pixel whose depth-map value is their z (sensor; bilinear, as KLT+depth),
    or carry the random model's own depth estimate, which is not the map's."""
    agent = _agent(checkpoints["mono_depth"], depth_from=depth_from)
    observations = []
    actions = _actions("etsim/EventVO-v0", agent, 0.05, observations)
    agree = []
    for obs, a in zip(observations[1:], actions[1:], strict=True):  # the reset action holds the queries
        p = a["points"][a["valid"].astype(bool)]
        if len(p):  # window ends: steps 2, 5, 8, 11
            uv, _ = project(agent._sensor.K, p)
            agree.append(np.allclose(bilinear(obs["depth"], uv), p[:, 2], atol=1e-4))
    assert len(agree) == 4 and all(agree) == (depth_from == "sensor")


@pytest.mark.parametrize("depth_from", ["sensor", "model"])
def test_stereo_features_take_their_depth_from_the_stereo_match_at_their_pixel(checkpoints, depth_from):
    """Sent points' z is fx b / d for ``d`` the NCC match, as klt+stereo makes it, of the step's left and
    right event images at the pixel they project to (sensor), or the random model's disparity (model)."""
    agent = _agent(checkpoints["stereo"], depth_from=depth_from)
    observations = []
    actions = _actions("etsim/EventVOStereo-v0", agent, 0.05, observations)
    s, agree = agent._sensor, []
    for obs, a in zip(observations[2:], actions[2:], strict=True):  # after the queries' step
        valid = a["valid"].astype(bool)
        if not valid.any():
            continue
        p = a["points"][valid]
        uv, _ = project(s.K, p)
        images = [event_image(events_from_sbt(obs[k], 0, 1 << 16), s) for k in ("events", "events_right")]
        d = epipolar_disparity(*(im.astype(np.float32) for im in images), uv, 21, 32, 0.5)
        matched = np.isfinite(d) & (d > 0)
        assert matched.sum() >= 5  # at 96 x 72 the slow first steps leave about half unmatched
        agree.append(np.allclose(s.K[0, 0] * s.baseline / d[matched], p[matched, 2], rtol=1e-4))
    assert len(agree) >= 3 and all(agree) == (depth_from == "sensor")


def test_lost_features_are_redetected_with_new_ids(checkpoints):
    """A confidence bar no random model reaches: every feature is lost at the first refinement."""
    agent = _agent(checkpoints["mono_depth"], n_queries=16, min_confidence=0.999)
    actions = _actions("etsim/EventVO-v0", agent, 0.05)
    per_step = _check_ids(actions)
    assert agent.redetections >= 2
    first, later = per_step[0], set().union(*per_step[2:])
    assert first and later and min(later) > max(first)  # the re-detected features have new ids


@pytest.fixture
def half_of_id_1s_group_lost_at_step_2(monkeypatch):
    """The group holding feature id 1 loses every second feature at its tracker step 2."""
    real = ETraMambaAgent._kept

    def kept(self, group):
        keep = real(self, group)
        if group.ids[0] == 1 and group.steps == 2:
            keep[1::2] = False
        return keep

    monkeypatch.setattr(ETraMambaAgent, "_kept", kept)


@pytest.mark.usefixtures("half_of_id_1s_group_lost_at_step_2")
def test_groups_end_their_windows_on_the_same_steps_and_send_only_there(checkpoints):
    """Half the first group is lost at its first refinement (step 2; window 6, window stride 3): the new group
    starts at step 3, a whole window stride after the first group's start, not at once, so both groups'
    windows end at steps 5, 8 and 11, each of which sends both groups' features; at step 3 the new group
    sends its queries alone (exact: the detections and the depth map), which the VO takes into its
    reference at the predicted pose (``FeatureOdometry``), and the first group, between windows, nothing."""
    agent = _agent(checkpoints["mono_depth"], n_queries=16, redetect_below=0.75)
    alive, act = [], agent.act

    def recording_act(obs, info):
        action = act(obs, info)
        alive.append([set(g.ids[g.alive].tolist()) for g in agent._groups])
        return action

    agent.act = recording_act
    per_step = _check_ids(_actions("etsim/EventVO-v0", agent, 0.05))
    assert agent.redetections == 1
    assert [len(groups) for groups in alive] == [1, 1, 1] + [2] * 9
    assert [len(ids) for ids in per_step[:3]] == [16, 0, 8]
    assert [k for k, ids in enumerate(per_step) if ids and k >= 3] == [3, 5, 8, 11]
    assert per_step[3] == alive[3][1] and min(alive[3][1]) > max(alive[3][0])  # the new queries alone
    assert all(per_step[k] == set().union(*alive[k]) for k in (5, 8, 11))


@pytest.mark.usefixtures("half_of_id_1s_group_lost_at_step_2")
def test_the_agents_trackers_hand_their_step_buffers_on(checkpoints):
    """One group at most: each re-detection ends the old tracker, whose buffers the new one takes, and a
    second episode makes none either; two blocks in all (events, depth) where each tracker made two."""
    agent = _agent(checkpoints["mono_depth"], n_queries=16, redetect_below=0.75, max_groups=1)
    for _ in range(2):
        _check_ids(_actions("etsim/EventVO-v0", agent, 0.03))
        assert agent.redetections >= 1  # the new group takes over id 1, which loses half again
    assert agent._blocks.allocated == 2


def test_a_stride_steps_the_tracker_on_merged_observations(checkpoints, monkeypatch):
    """stride 2: the tracker steps at every 2nd env step on the SBT-Max of the two observations merged,
    and the features are valid at the queries' step and where its windows end (window 6: its steps 2
    and 5, env steps 4 and 10), at no other step."""
    calls = []
    real = LearnedTracker.step

    def spy(self, events, t, **kwargs):
        calls.append((self, events.copy(), t))
        return real(self, events, t, **kwargs)

    monkeypatch.setattr(LearnedTracker, "step", spy)
    agent = _agent(checkpoints["mono_depth"], stride=2)
    observations = []
    per_step = _check_ids(_actions("etsim/EventVO-v0", agent, 0.05, observations))
    first = [(events, t) for tracker, events, t in calls if tracker is calls[0][0]]
    assert [t for _, t in first] == pytest.approx([k / 240 for k in (2, 4, 6, 8, 10)])
    for (events, _), k in zip(first, (2, 4, 6, 8, 10), strict=True):
        pair = np.stack([observations[k - 1]["events"], observations[k]["events"]])
        np.testing.assert_array_equal(events, merge_sbt_max(pair))
    assert len(per_step[0]) >= 10 and per_step[4] and per_step[10]
    assert all(ids == set() for k, ids in enumerate(per_step) if k not in (0, 4, 10))


@pytest.mark.parametrize(("speed", "stride"), [(0.25, 6), (1.0, 4), (0.05, 8)])
def test_the_adaptive_stride_follows_the_features_image_speed(checkpoints, monkeypatch, speed, stride):
    """Every feature moved ``speed`` px per env step (the tracker's estimates replaced): the adaptive stride
    merges 8 env steps per tracker step until the second shared window end (window 6: the 2nd and 5th
    tracker steps, env steps 16 and 40), then round(1.5 / speed) within 4..8."""
    env_steps = []
    real = LearnedTracker.step

    def moving(self, events, t, **kwargs):
        state = real(self, events, t, **kwargs)
        env_steps.append(round(t * 240))
        x = np.full(len(state.xy), 10.0 + speed * env_steps[-1])
        return dataclasses.replace(state, xy=np.column_stack([x, np.linspace(10.0, 60.0, len(x))]))

    monkeypatch.setattr(LearnedTracker, "step", moving)
    agent = _agent(checkpoints["mono_depth"], stride=None)
    _check_ids(_actions("etsim/EventVO-v0", agent, 0.3))
    assert agent.redetections == 0
    assert env_steps[:5] == [8, 16, 24, 32, 40]
    assert set(np.diff(env_steps[4:]).tolist()) == {stride} and len(env_steps) >= 8


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"stride": 0}, "stride must be a positive integer or None, got 0"),
        ({"stride": 1.5}, "stride must be a positive integer or None, got 1.5"),
        ({"stride": True}, "stride must be a positive integer or None, got True"),
        ({"stride_range": (5, 4)}, r"stride_range must be two integers 1 <= lo <= hi, got \(5, 4\)"),
        ({"stride_range": (4,)}, r"stride_range must be two integers 1 <= lo <= hi, got \(4,\)"),
        ({"target_step_px": 0.0}, "target_step_px must be > 0, got 0.0"),
        ({"target_step_px": "1.5"}, "target_step_px must be > 0, got '1.5'"),
    ],
)
def test_a_bad_stride_is_refused_at_construction(checkpoints, options, message):
    with pytest.raises(etsim.errors.EtsimError, match=message):
        ETraMambaAgent(checkpoints["mono_depth"], **options)


def test_an_unknown_depth_source_is_refused_at_construction(checkpoints):
    with pytest.raises(
        etsim.errors.EtsimError, match=r"depth_from must be one of \('sensor', 'model'\), got 'lidar'"
    ):
        ETraMambaAgent(checkpoints["mono_depth"], depth_from="lidar")


def test_model_and_env_modes_must_agree(checkpoints):
    env = gym.make("etsim/EventVOStereo-v0", scene="office", config={**SMALL, "episode_seconds": 0.05})
    obs, info = env.reset(seed=0)
    with pytest.raises(etsim.errors.EtsimError, match="mono_depth model cannot drive a stereo env"):
        ETraMambaAgent(checkpoints["mono_depth"]).reset(obs, info, env.unwrapped.sensor)
    env.close()


@pytest.fixture(scope="module")
def evaluated(checkpoints, tmp_path_factory):
    """`etsim eval vo` with the oracle and a tiny-checkpoint E-TraMamba agent, 0.1 s at 96 x 72."""
    out = tmp_path_factory.mktemp("eval_vo")
    args = ["eval", "vo", "--agents", "etramamba,oracle", "--scenes", "office", "--episodes", "1"]
    args += ["--seconds", "0.1", "--width", "96", "--height", "72", "--image-rate", "60"]
    assert main([*args, "--checkpoint", str(checkpoints["mono_depth"]), "--out", str(out)]) == 0
    return out


def test_eval_vo_writes_the_schema_and_every_file(evaluated):
    out = evaluated
    results = json.loads((out / "results.json").read_text())
    assert set(results["agents"]) == {"etramamba", "oracle"}
    for r in results["agents"].values():
        assert EPISODE_KEYS - {"episode", "scene", "seed"} <= set(r["mean"])
        assert len(r["episodes"]) == 1 and EPISODE_KEYS <= set(r["episodes"][0])
    oracle = results["agents"]["oracle"]["episodes"][0]
    assert oracle["steps"] == 24 and oracle["drift_pct"] < 0.1 and oracle["features_per_step"] > 20
    table = (out / "table.md").read_text().splitlines()
    assert table[2].startswith("| agent | ATE") and len(table) == 6
    assert [row.split(" | ")[0] for row in table[4:]] == ["| etramamba", "| oracle"]
    image = cv2.imread(str(out / "trajectories.png"))
    assert image is not None and image.shape[2] == 3
    folder = out / "oracle" / "office_000"
    t, gt = read_tum(folder / "gt.tum")
    _, est = read_tum(folder / "est.tum")
    assert len(t) == 24 and gt.shape == est.shape == (24, 4, 4)
    log = EpisodeLog.load(folder / "episode.npz")
    np.testing.assert_allclose(log.T_wc_gt, gt, atol=1e-9)
    assert len(log.image_steps) == 6 and log.rgb.shape == (6, 72, 96, 3) and log.depth.shape == (6, 72, 96)
    for agent in ("etramamba", "oracle"):
        assert (out / agent / "office_000" / "recording.rrd").stat().st_size > 10_000


def _results(agents: dict) -> dict:
    """A results dict for :func:`vo_table`: 3 episodes of 4 s in office, these agents' entries."""
    return {
        "env": "etsim/EventVO-v0",
        "scenes": ["office"],
        "episodes": 3,
        "seconds": 4.0,
        "config": {"width": 346, "height": 260},
        "agents": agents,
    }


def test_the_standard_error_over_episodes_is_the_sample_sd_over_sqrt_n_and_shows_in_the_table():
    """Drifts 2, 4, 9: mean 5, sample SD sqrt(26 / 2), SE sqrt(13 / 3) = 2.08; a NaN episode is left out."""
    rows = [
        {"seed": 0, "drift_pct": 2.0, "ATE_rmse_m": 0.1},
        {"seed": 1, "drift_pct": 4.0, "ATE_rmse_m": float("nan")},
        {"seed": 2, "drift_pct": 9.0, "ATE_rmse_m": 0.3},
    ]
    sem = sem_metrics(rows)
    assert sem["drift_pct"] == pytest.approx((13 / 3) ** 0.5) and "seed" not in sem
    assert sem["ATE_rmse_m"] == pytest.approx(0.1)  # 0.1 and 0.3: SD sqrt(0.02), n 2
    assert np.isnan(sem_metrics(rows[:1])["drift_pct"])
    results = _results(
        {
            "many": {"mean": {"drift_pct": 5.0}, "sem": sem},
            "one": {"mean": {"drift_pct": 2.0}, "sem": sem_metrics(rows[:1])},
        }
    )
    header, _, many, one = vo_table(results).splitlines()[2:]
    column = header.split(" | ").index("drift (%)")
    assert many.split(" | ")[column] == "5 ± 2.1" and one.split(" | ")[column] == "2"


def test_agents_pair_with_a_baseline_episode_by_episode_and_the_table_shows_it(tmp_path):
    """Drifts 3, 5, 9 against the baseline's 4, 5, 6: differences -1, 0, +3, mean 2/3, one episode lower,
    one equal, one higher; an episode the baseline lacks is left out; an unknown baseline is refused."""
    row = {"ATE_rmse_m": 0.1, "RPE_trans_m": 0.01, "rot_drift_deg_per_m": 1.0}
    rows = {
        "klt": [{**row, "episode": f"office_00{i}", "drift_pct": d} for i, d in enumerate((4.0, 5.0, 6.0))],
        "etramamba": [
            {**row, "episode": f"office_00{i}", "drift_pct": d} for i, d in enumerate((3.0, 5.0, 9.0, 1.0))
        ],
    }
    paired = paired_agents(rows, "klt")
    drift = paired["etramamba"]["drift_pct"]
    assert drift["mean_diff"] == pytest.approx(2 / 3) and drift["pairs"] == 3
    assert (drift["wins"], drift["ties"], drift["losses"]) == (1, 1, 1)
    assert drift["ci95"][0] <= 2 / 3 <= drift["ci95"][1] and -1 <= drift["ci95"][0] and drift["ci95"][1] <= 3
    assert paired["etramamba"]["ATE_rmse_m"]["ties"] == 3 and set(paired) == {"etramamba"}
    with pytest.raises(etsim.errors.EtsimError, match="compare to 'oracle': not among the agents"):
        paired_agents(rows, "oracle")
    results = _results({n: {"mean": {"drift_pct": 5.0}, "sem": {"drift_pct": 1.0}} for n in rows})
    results["paired"] = {"klt": paired}
    table = vo_table(results)
    assert "### Paired against klt (3 episodes, the same scenes and seeds)" in table
    lo, hi = drift["ci95"]
    assert f"| +0.667 [{lo:+.3g}, {hi:+.3g}] 1/1/1 |" in table
    with pytest.raises(etsim.errors.EtsimError, match="compare to 'oracle': not among the agents run"):
        evaluate_vo({"klt": KLTAgent}, ["office"], tmp_path, compare_to=["oracle"])
    assert not any(tmp_path.iterdir())  # refused before any episode


def test_agent_names_give_the_oracle_a_noise_and_refuse_bad_ones(capsys):
    assert make_agent("oracle:0.02", 64).noise == OracleNoise(metres=0.02)
    assert make_agent("oracle", 64).noise == OracleNoise()
    bad = {
        "klt:0.1": "only the oracle takes a parameter",
        "oracle:abc": "'oracle:abc': oracle noise 'abc': need a non-negative number of metres",
        "oracle:-1": "oracle noise '-1': need a non-negative number",
        "kalman": "not one of etramamba, klt, oracle",
    }
    for name, message in bad.items():
        with pytest.raises(etsim.errors.EtsimError, match=message):
            make_agent(name, 64)
    assert main(["eval", "vo", "--agents", "oracle,oracle:x", "--out", "unused"]) == 2
    assert (
        "--agents: agent 'oracle:x': oracle noise 'x': need a non-negative number" in capsys.readouterr().err
    )
    assert main(["eval", "vo", "--agents", "oracle,oracle", "--out", "unused"]) == 2
    assert "--agents: an agent is named twice in 'oracle,oracle'" in capsys.readouterr().err


def test_eval_vo_refuses_bad_runs_before_any_episode(checkpoints, tmp_path, capsys):
    """Scenes that share a folder name, a bad scene after a good one, a checkpoint of the other mode and a
    pose-action config are refused before anything runs, so no finished episode's results are lost."""
    base = ["eval", "vo", "--seconds", "0.05", "--width", "32", "--height", "24", "--no-recording"]
    cases = {
        ("--agents", "oracle", "--scenes", "office,scenes/office.yaml"): "'office' twice",
        ("--agents", "oracle", "--scenes", "office,offfice"): "scene 'offfice': not a .yaml or .xml file",
        ("--agents", "oracle,etramamba", "--checkpoint", str(checkpoints["stereo"])): "a stereo model cannot "
        "drive a mono+depth env (no --stereo)",
    }
    pose = tmp_path / "pose.yaml"
    pose.write_text("action_mode: pose\n")
    cases[("--agents", "oracle", "--config", str(pose))] = "action_mode 'pose'; the agents of eval vo send"
    for options, message in cases.items():
        out = tmp_path / "run"
        assert main([*base, *options, "--out", str(out)]) == 2
        assert message in capsys.readouterr().err
        assert not out.exists()


def test_a_noisy_oracle_is_a_row_of_its_own_and_drifts(tmp_path):
    """5 mm of noise per coordinate, or half a pixel lifted by the depth map: still mostly VO inliers (2 cm),
    but no longer an exact fit."""
    agents = "oracle,oracle:0.005,oracle:0.5px"
    args = ["eval", "vo", "--agents", agents, "--scenes", "office", "--seconds", "0.05"]
    args += ["--width", "96", "--height", "72", "--no-recording", "--out", str(tmp_path)]
    assert main(args) == 0
    results = json.loads((tmp_path / "results.json").read_text())["agents"]
    exact = results["oracle"]["mean"]
    for noisy in (results["oracle:0.005"]["mean"], results["oracle:0.5px"]["mean"]):
        assert exact["drift_pct"] < 0.1 < noisy["drift_pct"]
        assert exact["feature_error_px"] < 1e-3 < noisy["feature_error_px"]
    assert (tmp_path / "oracle:0.005" / "office_000" / "est.tum").is_file()


def _entities(path) -> set[str]:
    from rerun.chunk import RrdReader

    return {str(chunk.entity_path) for chunk in RrdReader(path).stream()}


def test_recordings_hold_the_episode_and_view_remakes_them(evaluated, tmp_path):
    entities = _entities(evaluated / "etramamba" / "office_000" / "recording.rrd")
    expected = {"/world/camera_gt", "/world/camera_est", "/world/path_gt", "/world/path_est", "/events"}
    expected |= {"/world/camera_gt/image/rgb", "/world/camera_gt/image/depth", "/world/features"}
    expected |= {"/world/camera_gt/image/features", "/world/gt_features", "/metrics/drift_m"}
    expected |= {"/metrics/feature_error_px"}
    assert expected <= entities
    out = tmp_path / "again.rrd"
    assert main(["view", str(evaluated / "oracle" / "office_000"), "--out", str(out)]) == 0
    assert expected <= _entities(out)


def test_view_records_a_dataset_sequence(ci_dataset, tmp_path, capsys):
    manifest = json.loads((ci_dataset / "manifest.json").read_text())
    seq = manifest["sequences"][-1]["id"]
    out = tmp_path / "seq.rrd"
    assert main(["view", str(ci_dataset), "--sequence", seq, "--out", str(out)]) == 0
    assert {"/world/camera_gt", "/world/gt_features", "/events", "/world/camera_gt/image/depth"} <= _entities(
        out
    )
    assert main(["view", str(ci_dataset), "--sequence", "nope/0000", "--out", str(out)]) == 2
    assert "--sequence 'nope/0000' is not a sequence id" in capsys.readouterr().err


def test_same_seed_same_results(checkpoints, tmp_path):
    def run(out):
        factories = {
            "etramamba": lambda env: ETraMambaAgent(checkpoints["mono_depth"], n_queries=16),
            "klt": lambda env: KLTAgent(env.config.max_features),
        }
        results = evaluate_vo(factories, ["office"], out, seconds=0.05, config=SMALL, seed=3)
        for r in results["agents"].values():
            for row in [r["mean"], *r["episodes"]]:
                for key in TIMING_KEYS:
                    row.pop(key, None)
        return results

    a, b = run(tmp_path / "a"), run(tmp_path / "b")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    for name in ("etramamba", "klt"):
        est = [(tmp_path / run_dir / name / "office_000" / "est.tum").read_bytes() for run_dir in ("a", "b")]
        assert est[0] == est[1]


def test_demo_without_the_shipped_checkpoint_names_it_and_its_training(tmp_path, monkeypatch, capsys):
    missing = {False: tmp_path / "small_mono" / "model.pt", True: tmp_path / "small_stereo" / "model.pt"}
    monkeypatch.setattr(etramamba_agent, "DEFAULT_CHECKPOINTS", missing)
    assert main(["demo", "--out", str(tmp_path / "demo")]) == 2
    err = capsys.readouterr().err
    assert str(missing[False]) in err and "etsim train --config small_mono" in err
    assert not (tmp_path / "demo").exists()


def test_demo_runs_eval_vo_with_the_options_the_readme_gives(tmp_path, monkeypatch):
    """``etsim demo`` is ``etsim eval vo --agents etramamba,klt,oracle --scenes office --episodes 1
    --seconds 4``: every option of eval vo arrives, with its default where the demo sets none."""
    seen = []
    monkeypatch.setattr(eval_vo_cmd, "run_vo", seen.append)
    out = str(tmp_path / "demo")
    assert main(["demo", "--out", out]) == 0
    argv = ["eval", "vo", "--agents", "etramamba,klt,oracle", "--scenes", "office", "--episodes", "1"]
    expected = vars(build_parser().parse_args([*argv, "--seconds", "4", "--out", out]))
    for key in ("command", "action", "run"):
        expected.pop(key)
    assert vars(seen[0]) == expected


@pytest.mark.parametrize("command", [["eval", "vo", "--agents", "oracle"], ["demo"]])
def test_a_bad_thread_count_is_an_error_naming_the_option(tmp_path, capsys, command):
    assert main([*command, "--threads", "0", "--out", str(tmp_path / "out")]) == 2
    assert "--threads: threads must be a positive integer, got 0" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_feature_walk_of_an_oracle_walk_is_its_size(tmp_path):
    """``oracle:1px@0.1s`` walks 1 px per axis in 0.1 s, so sqrt(2) px in results.json's 0.2 s span."""
    args = ["eval", "vo", "--agents", "oracle,oracle:1px@0.1s", "--scenes", "office", "--seconds", "0.3"]
    args += ["--width", "96", "--height", "72", "--no-recording", "--out", str(tmp_path)]
    assert main(args) == 0
    results = json.loads((tmp_path / "results.json").read_text())["agents"]
    assert results["oracle"]["mean"]["feature_walk_px"] == pytest.approx(0, abs=1e-3)
    assert results["oracle:1px@0.1s"]["mean"]["feature_walk_px"] == pytest.approx(np.sqrt(2), rel=0.1)
