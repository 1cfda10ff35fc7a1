"""`etsim eval replay`: a run's logged features through the VO again, exact with the run's own settings."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from etsim.cli.main import main
from etsim.envs.config import load_env_config
from etsim.envs.evaluation import EpisodeLog
from etsim.envs.replay import replay_estimate, replay_run
from etsim.errors import EtsimError

pytestmark = pytest.mark.usefixtures("one_torch_thread")


#: The run's own VO settings: keyframes renewed every 6 steps (the bundled config: 48).
RUN_ODOMETRY = {"keyframe_steps": 6}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A noisy oracle (its fits depend on the RANSAC seed) in `office`, 2 episodes of 0.1 s at 96 x 72."""
    out = tmp_path_factory.mktemp("replay_run")
    config = out / "env.yaml"
    config.write_text(f"odometry:\n  keyframe_steps: {RUN_ODOMETRY['keyframe_steps']}\n")
    args = ["eval", "vo", "--agents", "oracle:0.005", "--scenes", "office", "--episodes", "2"]
    args += ["--seconds", "0.1", "--width", "96", "--height", "72", "--config", str(config)]
    assert main([*args, "--no-recording", "--out", str(out / "run")]) == 0
    return out / "run"


def test_the_runs_own_settings_give_the_logged_estimate_bit_for_bit(run):
    odometry = load_env_config({"odometry": RUN_ODOMETRY}).odometry
    results = replay_run(run, odometry)
    episodes = results["agents"]["oracle:0.005"]["episodes"]
    assert len(episodes) == 2 and all(e["same"] for e in episodes)
    logged = json.loads((run / "results.json").read_text())["agents"]["oracle:0.005"]["episodes"]
    for e, row in zip(episodes, logged, strict=True):
        assert e["replayed_drift_pct"] == e["logged_drift_pct"] == row["drift_pct"] > 0
    log = EpisodeLog.load(run / "oracle:0.005" / "office_000" / "episode.npz")
    other_seed = replay_estimate(dataclasses.replace(log, odometry_seed=log.odometry_seed + 1), odometry)
    assert not np.array_equal(other_seed, log.T_wc_est)  # the logged seed is what makes it exact


def _replay(run, out, *options) -> tuple[int, list[bool]]:
    """`etsim eval replay RUN --out OUT [options]`: keyframe_steps, and each episode the same?."""
    assert main(["eval", "replay", str(run), *options, "--out", str(out)]) == 0
    results = json.loads((out / "replay.json").read_text())
    return results["odometry"]["keyframe_steps"], [
        e["same"] for e in results["agents"]["oracle:0.005"]["episodes"]
    ]


def test_the_command_replays_the_runs_own_settings_unless_given_others(run, tmp_path):
    assert _replay(run, tmp_path / "own") == (6, [True, True])
    bundled = tmp_path / "bundled.yaml"
    bundled.write_text("{}\n")
    assert _replay(run, tmp_path / "b", "--config", str(bundled)) == (48, [False, False])


def test_a_vo_that_never_fits_holds_the_first_pose(run):
    """More inliers needed than there are features: every step predicts, at zero velocity."""
    never = load_env_config(None).odometry.model_copy(update={"min_inliers": 1000})
    log = EpisodeLog.load(run / "oracle:0.005" / "office_001" / "episode.npz")
    est = replay_estimate(log, never)
    np.testing.assert_allclose(est, np.broadcast_to(log.T_wc_gt[0], est.shape), atol=1e-12)
    assert not np.allclose(log.T_wc_gt[-1], log.T_wc_gt[0])


def test_the_command_writes_its_table_and_names_what_it_cannot_replay(run, tmp_path, capsys):
    config = tmp_path / "env.yaml"
    config.write_text("odometry:\n  keyframe_steps: 1\n")
    assert _replay(run, tmp_path / "r", "--config", str(config)) == (1, [False, False])
    table = (tmp_path / "r" / "table.md").read_text().splitlines()
    assert table[2].startswith("| oracle:0.005 | 2 |") and table[2].endswith("| 0 of 2 |")
    old = tmp_path / "old" / "oracle" / "office_000"
    old.mkdir(parents=True)
    with np.load(run / "oracle:0.005" / "office_000" / "episode.npz") as data:
        np.savez(old / "episode.npz", **{k: data[k] for k in data.files if k != "odometry_seed"})
    assert main(["eval", "replay", str(tmp_path / "old"), "--config", str(config)]) == 2
    assert "oracle:0.005 office_000: the log has no VO seed" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["eval", "replay", str(empty), "--config", str(config)]) == 2
    assert f"{empty}: no <agent>/<episode>/episode.npz" in capsys.readouterr().err
    assert main(["eval", "replay", str(empty)]) == 2
    assert f"{empty / 'results.json'}: no env config to replay" in capsys.readouterr().err
    assert main(["eval", "replay", str(tmp_path / "missing")]) == 2
    assert f"{tmp_path / 'missing'}: no such folder" in capsys.readouterr().err


def test_only_the_episodes_the_run_lists_are_replayed(run, tmp_path):
    """An earlier run's logs left in the folder (another agent) are not this run's: results.json says which
    are; a listed log that is gone is an error naming it."""
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    shutil.copytree(copy / "oracle:0.005", copy / "oracle:0.01")  # as `--agents oracle:0.01` left it before
    cfg = load_env_config(json.loads((copy / "results.json").read_text())["config"]).odometry
    assert list(replay_run(copy, cfg)["agents"]) == ["oracle:0.005"]
    (copy / "oracle:0.005" / "office_001" / "episode.npz").unlink()
    with pytest.raises(EtsimError, match=r"office_001/episode\.npz: listed in .*results\.json but missing"):
        replay_run(copy, cfg)
