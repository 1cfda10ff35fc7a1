"""Episodes and sequences in worker processes and on Ray: the serial run's results, resumed after a kill."""

from __future__ import annotations

import json
import math

import numba
import pytest
import torch

from etsim.cli.main import main
from etsim.envs.evaluation import EPISODE_FILE, TIMING_KEYS
from etsim.errors import EtsimError
from etsim.eval.tracking_eval import SEQUENCE_DIR
from etsim.tasks import run_tasks

#: The shortest closed loop of tests/test_eval_vo.py: 0.05 s (12 steps) at 96 x 72, two agents, two seeds.
VO = ["eval", "vo", "--agents", "oracle,klt", "--scenes", "office", "--episodes", "2", "--seconds", "0.05"]
VO += ["--width", "96", "--height", "72", "--image-rate", "60"]
#: Two cheap methods of tests/test_eval_tracking.py, one with 3D.
TRACKING = ["eval", "tracking", "--methods", "zero,klt+depth"]


@pytest.fixture
def restore_threads():
    """Put torch's and numba's thread counts back after a test that sets them (a serial run at --threads)."""
    counts = torch.get_num_threads(), numba.get_num_threads()
    yield
    torch.set_num_threads(counts[0])
    numba.set_num_threads(counts[1])


def _episodes(out) -> dict[str, list[dict]]:
    """results.json's episode rows per agent, timing fields left out (they measure the machine)."""
    agents = json.loads((out / "results.json").read_text())["agents"]
    return {
        name: [{k: v for k, v in row.items() if k not in TIMING_KEYS} for row in a["episodes"]]
        for name, a in agents.items()
    }


def _same(a, b) -> bool:
    """Equal as JSON text: NaN equals NaN, floats bit for bit."""
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


@pytest.mark.usefixtures("restore_threads")
def test_run_tasks_returns_every_result_and_sets_each_workers_threads():
    assert sorted(run_tasks(pow, [(2, 3), (4, 5), (3, 2)], workers=2)) == [8, 9, 1024]
    assert list(run_tasks(torch.get_num_threads, [(), ()], workers=2)) == [1, 1]  # the workers' default
    assert list(run_tasks(numba.get_num_threads, [()], workers=2, threads=1)) == [1]
    assert list(run_tasks(pow, [(2, 10)], threads=1)) == [1024] and torch.get_num_threads() == 1
    for bad in ({"workers": 0}, {"threads": 0}, {"workers": True}):
        with pytest.raises(EtsimError, match="must be a positive integer"):
            run_tasks(pow, [(1, 1)], **bad)


@pytest.fixture(scope="module")
def serial_vo(tmp_path_factory):
    """The serial closed-loop run at one thread: the truth the parallel runs are held to."""
    out = tmp_path_factory.mktemp("vo_serial")
    assert main([*VO, "--threads", "1", "--out", str(out)]) == 0
    return out


def _check_same_vo(out, serial) -> None:
    """``out`` holds the serial run's episode rows and files (timings aside), episode for episode."""
    rows = _episodes(serial)
    assert _same(_episodes(out), rows)
    assert rows["klt"][0]["ATE_rmse_m"] != rows["klt"][1]["ATE_rmse_m"]  # the seeds differ: order matters
    for agent in ("oracle", "klt"):
        for episode in ("office_000", "office_001"):
            for name in ("gt.tum", "est.tum"):
                assert (out / agent / episode / name).read_bytes() == (
                    serial / agent / episode / name
                ).read_bytes()
            assert (out / agent / episode / "recording.rrd").stat().st_size > 10_000


@pytest.mark.usefixtures("restore_threads")
def test_eval_vo_in_two_workers_gives_the_serial_runs_episodes(serial_vo, tmp_path):
    assert main([*VO, "--workers", "2", "--out", str(tmp_path)]) == 0
    _check_same_vo(tmp_path, serial_vo)


@pytest.mark.usefixtures("restore_threads")
def test_eval_vo_on_a_local_ray_cluster_gives_the_serial_runs_episodes(serial_vo, tmp_path):
    ray = pytest.importorskip("ray")
    try:
        assert main([*VO, "--ray", "local", "--out", str(tmp_path)]) == 0
    finally:
        ray.shutdown()
    _check_same_vo(tmp_path, serial_vo)


@pytest.mark.usefixtures("restore_threads")
def test_a_killed_eval_vo_resumes_at_its_unfinished_episodes(serial_vo, tmp_path):
    """A finished episode's row comes from its metrics.json (a marked one stays marked), a missing one is
    played again and equals the serial run's; another command's episodes are played again."""
    rows = _episodes(serial_vo)
    for agent in ("oracle", "klt"):
        for episode in ("office_000", "office_001"):
            source = serial_vo / agent / episode
            for name in ("gt.tum", "est.tum", "episode.npz", "recording.rrd", EPISODE_FILE):
                (tmp_path / agent / episode).mkdir(parents=True, exist_ok=True)
                (tmp_path / agent / episode / name).write_bytes((source / name).read_bytes())
    marked = tmp_path / "klt" / "office_000" / EPISODE_FILE
    record = json.loads(marked.read_text())
    record["metrics"]["steps"] = -1  # as no run computes it
    marked.write_text(json.dumps(record))
    (tmp_path / "oracle" / "office_001" / EPISODE_FILE).unlink()  # killed before it finished
    (tmp_path / "oracle" / "office_001" / "est.tum").write_text("half a file")
    assert main([*VO, "--workers", "2", "--out", str(tmp_path)]) == 0  # the same digest as serial at 1
    resumed = _episodes(tmp_path)
    assert resumed["klt"][0]["steps"] == -1 and resumed["klt"][1] == rows["klt"][1]
    assert _same(resumed["oracle"], rows["oracle"])
    est = "oracle/office_001/est.tum"
    assert (tmp_path / est).read_bytes() == (serial_vo / est).read_bytes()
    assert main([*VO, "--threads", "1", "--seed", "1", "--out", str(tmp_path)]) == 0  # another command
    again = _episodes(tmp_path)
    assert again["klt"][0]["steps"] == rows["klt"][0]["steps"] and again["klt"][0]["seed"] == 1
    first = {k: v for k, v in again["klt"][0].items() if k != "episode"}
    assert _same(first, {k: v for k, v in rows["klt"][1].items() if k != "episode"})  # seed 1 either way
    assert json.loads(marked.read_text())["metrics"]["seed"] == 1


def test_eval_vo_refuses_a_worker_count_below_one(tmp_path, capsys):
    with pytest.raises(SystemExit) as exited:  # argparse: usage and the error, status 2
        main([*VO, "--workers", "0", "--out", str(tmp_path / "out")])
    assert exited.value.code == 2
    assert "argument --workers: must be >= 1, got 0" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def serial_tracking(ci_dataset, tmp_path_factory):
    """The serial tracking run at one thread."""
    out = tmp_path_factory.mktemp("tracking_serial")
    assert main([*TRACKING, "--dataset", str(ci_dataset), "--threads", "1", "--out", str(out)]) == 0
    return out


def _check_same_tracking(out, serial) -> None:
    """``out`` holds the serial run's results.json, predictions and plots, sequence for sequence."""
    results = json.loads((serial / "results.json").read_text())
    assert _same(json.loads((out / "results.json").read_text()), results)
    sequences = results["methods"]["zero"]["sequences"]
    assert len(sequences) >= 2
    for method in ("zero", "klt+depth"):
        for seq in sequences:
            path = f"predictions/{method}/{seq}.txt"
            assert (out / path).read_bytes() == (serial / path).read_bytes()
            assert (out / "plots" / f"{seq}.png").is_file()


@pytest.mark.usefixtures("restore_threads")
def test_eval_tracking_in_two_workers_gives_the_serial_runs_results(ci_dataset, serial_tracking, tmp_path):
    assert main([*TRACKING, "--dataset", str(ci_dataset), "--workers", "2", "--out", str(tmp_path)]) == 0
    _check_same_tracking(tmp_path, serial_tracking)


@pytest.mark.usefixtures("restore_threads")
def test_eval_tracking_on_a_local_ray_cluster_gives_the_serial_runs_results(
    ci_dataset, serial_tracking, tmp_path
):
    ray = pytest.importorskip("ray")
    try:
        assert main([*TRACKING, "--dataset", str(ci_dataset), "--ray", "local", "--out", str(tmp_path)]) == 0
    finally:
        ray.shutdown()
    _check_same_tracking(tmp_path, serial_tracking)


@pytest.mark.usefixtures("restore_threads")
def test_a_killed_eval_tracking_resumes_at_its_unfinished_sequences(ci_dataset, serial_tracking, tmp_path):
    """A finished sequence's scores come from its file (a marked one stays marked), a missing one is run
    again and equals the serial run's; another method list runs every sequence again."""
    results = json.loads((serial_tracking / "results.json").read_text())
    first, second = list(results["methods"]["zero"]["sequences"])[:2]
    for seq in results["methods"]["zero"]["sequences"]:
        path = SEQUENCE_DIR + f"/{seq}.json"
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_bytes((serial_tracking / path).read_bytes())
    marked = tmp_path / SEQUENCE_DIR / f"{first}.json"
    record = json.loads(marked.read_text())
    record["scores"]["zero"]["RMSE_2D"] = -1.0
    marked.write_text(json.dumps(record))
    (tmp_path / SEQUENCE_DIR / f"{second}.json").unlink()
    args = [*TRACKING, "--dataset", str(ci_dataset), "--out", str(tmp_path)]
    assert main([*args, "--threads", "1"]) == 0
    resumed = json.loads((tmp_path / "results.json").read_text())["methods"]["zero"]["sequences"]
    assert resumed[first]["RMSE_2D"] == -1.0
    assert _same(resumed[second], results["methods"]["zero"]["sequences"][second])
    assert not (tmp_path / "predictions" / "zero" / f"{first}.txt").exists()  # not run again
    assert (tmp_path / "predictions" / "zero" / f"{second}.txt").is_file()
    assert main([*args[:3], "zero", *args[4:], "--threads", "1"]) == 0  # another method list
    again = json.loads((tmp_path / "results.json").read_text())["methods"]
    assert list(again) == ["zero"] and math.isclose(
        again["zero"]["sequences"][first]["RMSE_2D"],
        results["methods"]["zero"]["sequences"][first]["RMSE_2D"],
    )
