"""The EventVO environments: Gymnasium conformance, vector envs, oracle drift, bad actions, determinism."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy.spatial.transform import Rotation

import etsim
from agents import KLTAgent, OracleAgent, OracleNoise, run_episode
from etsim.envs import ActionError, EnvConfig, load_env_config
from etsim.envs.config import default_config_path
from etsim.envs.pilot import StepMotion
from etsim.errors import ConfigError
from etsim.geometry import make_pose

SMALL = {"width": 96, "height": 72, "episode_seconds": 0.05}
IDS = list(etsim.ENV_IDS)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def make(env_id: str = IDS[0], scene: str = "office", **config) -> gym.Env:
    return gym.make(env_id, scene=scene, config={**SMALL, **config})


def test_default_config_file_is_the_model_default_and_errors_name_the_key(tmp_path):
    assert load_env_config() == EnvConfig() == load_env_config(default_config_path())
    with pytest.raises(ConfigError, match="max_featurs"):
        load_env_config({"max_featurs": 3})
    bad = tmp_path / "env.yaml"
    bad.write_text("pilot: {mode: sideways}\n")
    with pytest.raises(ConfigError, match=r"env.yaml: pilot.mode"):
        load_env_config(bad)
    with pytest.raises(ConfigError, match=r"episode_seconds: Input should be a finite number \(got inf\)"):
        load_env_config({"episode_seconds": float("inf")})
    with pytest.raises(ConfigError, match=r"max_features 5 is below odometry\.min_inliers 8"):
        load_env_config({"max_features": 5})


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes(env_id):
    env = make(env_id, scene="objects" if "Stereo" in env_id else "office")  # objects: moving bodies
    check_env(env.unwrapped)
    env.close()


def test_spaces_are_declared_exactly():
    mono, stereo = make(IDS[0]), make(IDS[1])
    assert set(mono.observation_space) == {"events", "depth", "ref_gray"}
    assert set(stereo.observation_space) == {"events", "events_right", "ref_gray"}
    assert mono.observation_space["events"].shape == (10, 72, 96)
    assert mono.observation_space["depth"].shape == (72, 96)
    assert mono.action_space["points"].shape == (64, 3) and mono.action_space["ids"].dtype == np.int64
    pose = make(action_mode="pose")
    assert pose.action_space.shape == (7,)
    for env in (mono, stereo, pose):
        env.close()


def test_async_vector_env_steps():
    envs = gym.make_vec(
        IDS[0],
        num_envs=2,
        vectorization_mode="async",
        vector_kwargs={"context": "spawn"},
        scene="office",
        config=SMALL,
    )
    try:
        obs, info = envs.reset(seed=3)
        assert obs["events"].shape == (2, 10, 72, 96)
        for _ in range(3):
            obs, reward, _, _, info = envs.step(dict(info["oracle"]))
        assert reward.shape == (2,) and info["n_features"].min() > 10 and info["vo_ok"].all()
        assert np.abs(obs["events"]).sum() > 0
    finally:
        envs.close()


def test_oracle_drifts_under_a_thousandth_of_the_path_in_closed_loop():
    env = make(episode_seconds=1.0)
    infos = run_episode(env, OracleAgent(), seed=0)
    env.close()
    last = infos[-1]
    assert len(infos) == 241 and last["path_length_m"] > 0.2
    assert last["drift_pct"] < 0.1, last["drift_pct"]
    assert all(i["vo_ok"] for i in infos) and min(i["n_inliers"] for i in infos[2:]) >= 8
    assert sum(i["n_events"] for i in infos) > 1000


@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_pose_errors_move_the_real_camera_in_closed_loop_but_not_open_loop(tau):
    """An agent that believes it is 5 mm to the right of where it is makes the pilot steer it left.

    Deadbeat (``correction_time_s`` 0) the whole 5 mm in the first step; with a time constant ``tau`` the
    offset closes as a first-order lag, ``5 mm (1 - exp(-n dt / tau))`` after ``n`` steps. The agent reads
    the true pose of the present step from the sim (``info`` holds the pose of the step its action was for).
    """
    bias = make_pose(np.eye(3), np.array([0.005, 0.0, 0.0]))  # within one step's speed limit
    steps, offsets = 20, {}
    for mode in ("closed_loop", "open_loop"):
        env = make(action_mode="pose", pilot={"mode": mode, "correction_time_s": tau}, episode_seconds=0.1)
        _, info = env.reset(seed=0)
        sim = env.unwrapped._stream.sim
        for _ in range(steps):
            T = sim.camera_pose(0) @ bias
            q = Rotation.from_matrix(T[:3, :3]).as_quat()
            _, _, _, _, info = env.step(np.concatenate([T[:3, 3], q]).astype(np.float32))
        reference = env.unwrapped.scene.trajectory.pose(info["t"])
        offsets[mode] = (np.linalg.inv(reference) @ sim.camera_pose(0))[:3, 3]  # in the reference frame
        env.close()
    share = 1.0 if tau == 0 else 1.0 - np.exp(-steps / 240.0 / tau)
    assert 0.0 < share <= 1.0 and (tau == 0 or share < 0.9)  # with the lag, not yet converged
    np.testing.assert_allclose(offsets["open_loop"], 0.0, atol=1e-9)
    np.testing.assert_allclose(offsets["closed_loop"], [-0.005 * share, 0.0, 0.0], atol=5e-5)


def test_bad_actions_give_clear_errors_or_the_documented_fallback():
    env = make()
    _, info = env.reset(seed=0)
    good = info["oracle"]
    m = len(good["ids"])
    nan = {**good, "points": good["points"].copy()}
    nan["points"][np.flatnonzero(good["valid"])[0]] = np.nan
    dup = {**good, "ids": np.where(good["valid"].astype(bool), 7, good["ids"])}
    far = {**good, "points": good["points"].astype(np.float64) * 1e200}  # once an SVD failure in the fit
    huge = {**good, "ids": np.where(good["valid"].astype(bool), 2**63 + 5, 0).astype(np.uint64)}  # > int64
    cases = [
        (nan, r"action\['points'\]\[\d+\].*NaN"),
        (far, r"action\['points'\]\[\d+\].*outside the action space's \+-200 m"),
        ({**good, "points": good["points"][:, :2]}, r"action\['points'\]: expected shape \(64, 3\)"),
        ({**good, "ids": good["ids"][:10]}, r"action\['ids'\]: expected shape"),
        (dup, r"action\['ids'\]: id 7 appears"),
        (huge, r"action\['ids'\]\[\d+\] = 9223372036854775813: valid ids must be in \[0, 2147483647\]"),
        ({**good, "valid": np.full(m, 2)}, r"action\['valid'\]"),
        ({"ids": good["ids"], "points": good["points"]}, "expected a dict with keys"),
        ({**good, "ids": good["ids"].astype(np.float32)}, r"action\['ids'\]: expected integers"),
        (np.zeros(7), "expected a dict"),
    ]
    for action, message in cases:
        with pytest.raises(ActionError, match=message):
            env.step(action)
        assert issubclass(ActionError, ValueError)
    # nothing valid: not an error; constant-velocity prediction, flagged in info
    invalid = {**good, "valid": np.zeros(m, np.int8), "points": np.full((m, 3), np.nan, np.float32)}
    _, _, _, _, info = env.step(good)
    _, _, _, _, info = env.step(invalid)
    assert info["n_features"] == 0 and not info["vo_ok"] and np.isfinite(info["T_wc_est"]).all()
    env.close()
    pose = make(action_mode="pose")
    pose.reset(seed=0)
    with pytest.raises(ActionError, match="quaternion"):
        pose.step(np.zeros(7, np.float32))
    with pytest.raises(ActionError, match="NaN"):
        pose.step(np.full(7, np.nan, np.float32))
    pose.close()


def test_same_seed_same_episode():
    runs = []
    for _ in range(2):
        env = make(episode_seconds=0.05, depth_noise={"rel_sigma": 0.01, "dropout": 0.05})
        infos = run_episode(env, OracleAgent(OracleNoise(metres=0.001), seed=5), seed=11)
        obs, _ = env.reset(seed=11)
        runs.append((infos, obs))
        env.close()
    (a, obs_a), (b, obs_b) = runs
    assert len(a) == len(b) == 13
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x["T_wc_gt"], y["T_wc_gt"])
        np.testing.assert_array_equal(x["T_wc_est"], y["T_wc_est"])
        np.testing.assert_array_equal(x["oracle"]["points"], y["oracle"]["points"])
    for key in obs_a:
        np.testing.assert_array_equal(obs_a[key], obs_b[key])


@pytest.mark.parametrize("env_id", IDS)
def test_klt_agent_tracks_and_redetects(env_id):
    env = make(env_id, episode_seconds=0.25, pilot={"mode": "open_loop"})  # 96 x 72: KLT drifts fast
    agent = KLTAgent(redetect_below=0.9)  # re-detect as soon as a few features are lost
    obs, info = env.reset(seed=0)
    agent.reset(obs, info, env.unwrapped.sensor)
    ids, used, truncated = set(), [], False
    while not truncated:
        action = agent.act(obs, info)
        ids |= set(action["ids"][action["valid"] == 1].tolist())
        obs, _, _, truncated, info = env.step(action)
        used.append(info["n_features"])
    env.close()
    assert len(used) == 60 and np.mean(used[2:]) > 20
    assert max(ids) > 64  # lost features were replaced by new ones with new ids


def test_step_motion_reaches_its_end_pose_with_a_constant_twist():
    T0 = make_pose(Rotation.from_rotvec([0.1, -0.2, 0.3]).as_matrix(), np.array([1.0, 2.0, 3.0]))
    D = make_pose(Rotation.from_rotvec([0.01, 0.02, -0.01]).as_matrix(), np.array([0.004, -0.001, 0.002]))
    motion = StepMotion(T0, t0=0.5, dt=0.01, D=D)
    np.testing.assert_allclose(motion.pose(0.5), T0, atol=1e-12)
    np.testing.assert_allclose(motion.pose(0.51), T0 @ D, atol=1e-12)
    v, w = motion.twist(0.505)
    h = 1e-6
    p_dot = (motion.pose(0.505 + h)[:3, 3] - motion.pose(0.505 - h)[:3, 3]) / (2 * h)
    R_dot = (motion.pose(0.505 + h)[:3, :3] - motion.pose(0.505 - h)[:3, :3]) / (2 * h)
    W = R_dot @ motion.pose(0.505)[:3, :3].T  # [w]x
    np.testing.assert_allclose(v, p_dot, atol=1e-6)
    np.testing.assert_allclose(w, [W[2, 1], W[0, 2], W[1, 0]], atol=1e-6)
