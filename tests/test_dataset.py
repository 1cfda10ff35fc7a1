"""The generated EvD-style dataset: geometry that must reproject, Algorithm 1's rules, resume, checks."""

from __future__ import annotations

import itertools
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import map_coordinates

from etsim.cli.main import main
from etsim.data import generate as gen
from etsim.data.config import load_dataset_config
from etsim.data.generate import generate_dataset
from etsim.data.inspect import check_dataset, dataset_stats
from etsim.data.scene_file import SceneFile
from etsim.errors import EtsimError
from etsim.geometry import project, transform_points

ROOT = Path(__file__).resolve().parents[1]
CI = load_dataset_config("ci")


@pytest.fixture
def dataset(ci_dataset):
    return ci_dataset


def sequences(root):
    manifest = json.loads((root / "manifest.json").read_text())
    for s in manifest["sequences"]:
        with SceneFile(root / s["file"]) as f:
            yield s, f.sequence(s["id"].split("/", 1)[1]), f


def test_manifest_lists_every_sequence_split_by_scene(dataset):
    manifest = json.loads((dataset / "manifest.json").read_text())
    assert manifest["complete"] and manifest["format"] == "etsim-evd/1"
    assert manifest["config"] == CI.model_dump(mode="json") and manifest["code_version"]
    assert len(manifest["sequences"]) >= 4
    assert {s["split"] for s in manifest["sequences"]} == {"train", "test"}
    for scene, entry in manifest["scenes"].items():  # a scene's sequences all share its split
        assert {s["split"] for s in manifest["sequences"] if s["scene"] == scene} <= {entry["split"]}
    assert not (dataset / "work").exists()


def test_trajs_3d_reprojects_onto_trajs_2d_and_depth(dataset):
    errors = []
    for _, a, f in sequences(dataset):
        T = a["visibs"].shape[0]
        assert a["visibs"].all()  # Algorithm 1 keeps only points visible at every step
        for k in range(T):
            cam = transform_points(a["extrinsics"][k], a["trajs_3d"][k])
            xy, z = project(a["intrinsics"][k], cam)
            np.testing.assert_allclose(xy, a["trajs_2d"][k], atol=1e-3)
            np.testing.assert_allclose(z, a["point_depth"][k], atol=1e-4)
            rendered = map_coordinates(a["depths"][k].astype(float), [xy[:, 1], xy[:, 0]], order=1)
            errors.append(np.abs(rendered - z))
        if f.stereo:  # rectified: disparity is fx b / z
            fx = a["intrinsics"][0, 0, 0]
            np.testing.assert_allclose(a["disparity"], fx * a["baseline"] / a["point_depth"], rtol=1e-5)
    errors = np.concatenate(errors)
    assert np.median(errors) < 1e-3 and np.mean(errors < 0.01) > 0.95


def test_sequences_follow_algorithm_1(dataset):
    manifest = json.loads((dataset / "manifest.json").read_text())
    sel = CI.selection
    by_scene = {}
    for s, a, _ in sequences(dataset):
        assert s["length"] in sel.lengths and 1 <= s["n_points"] <= sel.max_points
        steps = np.linalg.norm(np.diff(a["trajs_2d"], axis=0), axis=-1)
        assert steps.max() <= sel.max_step_px
        mean = steps.mean(axis=0)
        assert (mean >= sel.mean_step_px[0]).all() and (mean <= sel.mean_step_px[1]).all()
        assert (a["point_depth"] >= sel.depth_m[0]).all() and (a["point_depth"] <= sel.depth_m[1]).all()
        np.testing.assert_allclose(np.diff(a["timestamps"]), 1 / CI.tracking_rate, atol=1e-9)
        by_scene.setdefault(s["scene"], []).append((s["start"], s["start"] + s["length"]))
    for windows in by_scene.values():  # accepted greedily: no two overlap
        windows.sort()
        assert all(a1 <= b0 for (_, a1), (b0, _) in itertools.pairwise(windows))
    assert len(manifest["sequences"]) == sum(len(w) for w in by_scene.values())


def test_interrupted_generation_resumes_to_the_same_manifest(dataset, tmp_path, monkeypatch):
    original = gen.generate_one

    def dying(cfg_json, index, out_dir):
        if index == 1:
            raise KeyboardInterrupt
        return original(cfg_json, index, out_dir)

    monkeypatch.setattr(gen, "generate_one", dying)
    with pytest.raises(KeyboardInterrupt):
        generate_dataset(CI, tmp_path, progress=False)
    partial = json.loads((tmp_path / "manifest.json").read_text())
    assert not partial["complete"] and list(partial["scenes"]) == ["ci_0000"]  # lists finished scenes only
    assert check_dataset(tmp_path) == [
        f"{tmp_path / 'manifest.json'}: incomplete: 1 of 2 scenes; rerun `etsim dataset generate` with the "
        "same --config and --out to finish it"
    ]
    monkeypatch.setattr(gen, "generate_one", original)
    (tmp_path / "manifest.json").unlink()  # as a SIGKILL leaves it: the finished scene's sidecar alone
    with pytest.raises(EtsimError, match=r"ci_0000\.json: written by another dataset config"):
        generate_dataset(CI.model_copy(update={"seed": CI.seed + 1}), tmp_path, progress=False)
    (tmp_path / "manifest.json").write_text('{"format": ')
    with pytest.raises(EtsimError, match=r"manifest\.json: not valid JSON"):
        generate_dataset(CI, tmp_path, progress=False)
    (tmp_path / "manifest.json").unlink()
    generate_dataset(CI, tmp_path, progress=False)
    a = json.loads((tmp_path / "manifest.json").read_text())
    b = json.loads((dataset / "manifest.json").read_text())
    assert a["scenes"] == b["scenes"] and a["sequences"] == b["sequences"]  # checksums included


def test_check_names_a_corrupted_file_and_the_dataset_refuses_it(dataset, tmp_path, capsys):
    copy = tmp_path / "ds"
    shutil.copytree(dataset, copy)
    assert check_dataset(copy) == []
    assert main(["dataset", "check", str(copy)]) == 0
    victim = copy / "scenes" / "ci_0001.h5"
    data = bytearray(victim.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = bytes(64)
    victim.write_bytes(bytes(data))
    assert main(["dataset", "check", str(copy)]) == 2
    err = capsys.readouterr().err
    assert "ci_0001.h5: checksum mismatch" in err and "ci_0000" not in err
    from etsim.data.torch_dataset import EvdDataset

    test_split = EvdDataset(copy, "test")
    with pytest.raises(EtsimError, match=r"ci_0001\.h5"):
        test_split[0]
    victim.write_bytes(bytes(data[: len(data) // 3]))  # truncated
    assert any("ci_0001.h5" in p for p in check_dataset(copy))


def test_stats_and_export(dataset, tmp_path, capsys):
    stats = dataset_stats(dataset)
    assert stats["train"].sequences + stats["test"].sequences >= 4
    assert 2 <= stats["train"].displacement_px <= 12
    assert main(["dataset", "stats", str(dataset)]) == 0
    assert "| sequences |" in capsys.readouterr().out
    first = json.loads((dataset / "manifest.json").read_text())["sequences"][0]["id"]
    out = tmp_path / "anno.npz"
    assert main(["dataset", "export", str(dataset), first, "--out", str(out)]) == 0
    anno = np.load(out)
    assert set(anno.files) == {"trajs_2d", "trajs_3d", "valids", "visibs", "intrinsics", "extrinsics"}


def test_stats_table_shows_a_dash_for_a_split_without_sequences():
    from collections import Counter

    from etsim.data.inspect import SplitStats, format_stats

    train = SplitStats(2, 4, Counter({30: 3, 12: 1}), 16.25, 3.5, (2.0, 4.5))
    empty = SplitStats(0, 0, Counter(), float("nan"), float("nan"), (float("nan"), float("nan")))
    rows = {
        row.split(" | ")[0].strip("| "): row
        for row in format_stats({"train": train, "test": empty}).split("\n")
    }
    assert "nan" not in "".join(rows.values())
    assert rows["30-step sequences"].startswith("| 30-step sequences | 75 % | - |")
    assert rows["12-step sequences"].startswith("| 12-step sequences | 25 % | - |")
    assert rows["points per sequence"].startswith("| points per sequence | 16.2 | - |")
    assert rows["depth range (m)"].startswith("| depth range (m) | 2.00-4.50 | - |")


def test_ray_runs_the_same_task(dataset, tmp_path):
    pytest.importorskip("ray")
    import ray

    try:
        generate_dataset(CI, tmp_path, ray_address="local", progress=False)
    finally:
        ray.shutdown()
    a = json.loads((tmp_path / "manifest.json").read_text())
    b = json.loads((dataset / "manifest.json").read_text())
    assert a["sequences"] == b["sequences"] and a["scenes"] == b["scenes"]


def test_bad_dataset_inputs(tmp_path, capsys):
    assert main(["dataset", "stats", str(tmp_path)]) == 2
    assert "no dataset manifest" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\ntrain_scenes: 1\ntest_scenes: 0\nseconds: 1\nselection: {lengths: [12, 16]}\n")
    assert main(["dataset", "generate", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "selection.lengths" in capsys.readouterr().err


def test_no_bundled_test_scene_is_a_training_scene_of_another_config():
    """A scene's seed is (config seed, index): a test scene of one bundled config whose seed is a training
    scene's of another (seed 2's first scenes are medium's training scenes) would leak into evaluation."""
    configs = [load_dataset_config(p.stem) for p in sorted((ROOT / "configs" / "dataset").glob("*.yaml"))]
    assert {c.name for c in configs} >= {"ci", "small", "medium", "evd", "small_test"}
    seeds = {"train": {}, "test": {}}
    for c in configs:
        for i in range(c.n_scenes):
            seeds[c.split_of(i)].setdefault(gen._scene_seed(c, i), []).append(c.scene_id(i))
    leaked = {s: (seeds["test"][s], seeds["train"][s]) for s in seeds["test"].keys() & seeds["train"].keys()}
    assert not leaked
    assert len(seeds["test"]) == sum(c.test_scenes for c in configs)  # no two test scenes alike either


# ------------------------------------------------------------------ kill -9, the folder's lock, repairs


def _proc_stat(pid: int) -> tuple[str, int] | None:
    """A process's state letter and parent PID from /proc, or None once it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    state, ppid = stat[stat.rindex(")") + 2 :].split()[:2]
    return state, int(ppid)


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting for its reaper has ended)."""
    stat = _proc_stat(pid)
    return stat is not None and stat[0] not in "ZX"


def _children(pid: int) -> dict[int, str]:
    """The live children of ``pid`` and their command lines."""
    out = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (stat := _proc_stat(int(entry.name))) and stat[1] == pid:
            try:
                out[int(entry.name)] = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except (FileNotFoundError, ProcessLookupError):
                continue
    return {p: cmd for p, cmd in out.items() if _alive(p)}


def _tree(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` but the lock (it holds the last run's PID), by relative path."""
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != gen.LOCK
    }


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "etsim.cli.main", *args]


ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_killed_parallel_generation_leaves_no_workers_and_reruns_to_the_same_bytes(dataset, tmp_path):
    out = tmp_path / "ds"
    cmd = _cli("dataset", "generate", "--config", "ci", "--out", str(out), "--workers", "2")
    with open(tmp_path / "first.log", "wb") as log:
        parent = subprocess.Popen(cmd, env=ENV, stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 240
        while len({p.parent for p in (out / "work").glob("*/.*.partial")}) < 2:  # both scenes under way
            assert parent.poll() is None and time.monotonic() < deadline, (tmp_path / "first.log").read_text()
            time.sleep(0.2)
        time.sleep(1)  # into the simulation
        children = _children(parent.pid)
        workers = [p for p, cmd in children.items() if "spawn_main" in cmd]
        assert len(workers) == 2, children
        assert not list((out / "scenes").glob("*.json"))  # killed mid-run: no scene finished
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 5
    while any(_alive(p) for p in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in children if _alive(p)], children  # the workers and the resource tracker
    assert (out / gen.LOCK).read_text() == f"{parent.pid}\n"  # left behind, taken over below
    rerun = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert (out / gen.LOCK).read_text().strip() not in ("", str(parent.pid))
    assert json.loads((out / "manifest.json").read_text()) == json.loads(
        (dataset / "manifest.json").read_text()
    )
    a, b = _tree(out), _tree(dataset)
    assert sorted(a) == sorted(b) and "scenes/ci_0001.h5" in a  # no work folder, no temporary files
    assert [name for name in a if a[name] != b[name]] == []
    assert check_dataset(out) == []


HOLD = """
import fcntl, os, sys, time
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT)
fcntl.flock(fd, fcntl.LOCK_EX if sys.argv[2] == "run" else fcntl.LOCK_SH)
if sys.argv[2] == "run":
    os.ftruncate(fd, 0)
    os.write(fd, str(os.getpid()).encode())
print("held", flush=True)
time.sleep(120)
"""


def _hold(lock: Path, mode: str) -> subprocess.Popen:
    """A process that holds ``lock``: ``run`` exclusively, its PID written there; ``worker`` shared."""
    p = subprocess.Popen([sys.executable, "-c", HOLD, str(lock), mode], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline() == "held\n"
    return p


def test_a_live_lock_refuses_a_second_run_and_a_dead_runs_lock_is_taken_over(tmp_path, capsys):
    out = tmp_path / "ds"
    out.mkdir()
    lock = out / gen.LOCK
    args = ["dataset", "generate", "--config", "ci", "--out", str(out)]
    holder = _hold(lock, "run")
    try:
        holder_pid = str(holder.pid)
        assert main(args) == 2
        assert capsys.readouterr().err == (
            f"etsim: error: {lock}: locked by PID {holder_pid}, another run writing into {out}; "
            "wait for it or stop it\n"
        )
    finally:
        holder.kill()
        holder.wait()
    # A run that has ended, whose worker still lives: the lock file names the dead run's PID.
    worker = _hold(lock, "worker")
    try:
        assert main(args) == 2
        assert capsys.readouterr().err == (
            f"etsim: error: {lock}: locked by the worker processes of PID {holder_pid}, a run that has "
            "ended; wait for them to exit, then run again\n"
        )
    finally:
        worker.kill()
        worker.wait()
    assert not (out / "manifest.json").exists() and not (out / "work").exists()  # refused before any work
    from etsim.files import run_lock

    with run_lock(lock):  # the stale lock of the dead PID is taken over
        assert lock.read_text() == f"{os.getpid()}\n"
        probe = "import fcntl, os, sys; fd = os.open(sys.argv[1], os.O_RDWR); fcntl.flock(fd, {})"
        for mode, rc in (("fcntl.LOCK_EX | fcntl.LOCK_NB", 1), ("fcntl.LOCK_SH | fcntl.LOCK_NB", 0)):
            run = subprocess.run([sys.executable, "-c", probe.format(mode), str(lock)], capture_output=True)
            assert run.returncode == rc, run.stderr  # another run is kept out, this run's workers let in
        with pytest.raises(EtsimError, match=rf"locked by PID {os.getpid()}, another run"):
            with run_lock(lock):
                pass


def _recompute_checksum(root: Path, scene: str) -> None:
    """Write the damaged scene file's checksum into its sidecar and the manifest, as a raced run left them."""
    from etsim.data.scene_file import file_checksum

    checksum = file_checksum(root / "scenes" / f"{scene}.h5")
    for path in (root / "scenes" / f"{scene}.json", root / "manifest.json"):
        entry = json.loads(path.read_text())
        for e in [entry, *entry.get("scenes", {}).values(), *entry.get("sequences", [])]:
            if e.get("file") == f"scenes/{scene}.h5":
                e["checksum"] = checksum
        path.write_text(json.dumps(entry, indent=1))


def _damage(f, kind: str) -> None:
    """Damage a scene file's events in place, as a raced or killed writer could."""
    if kind == "truncated":
        n = f["events/t"].shape[0]
        for c in "xytp":
            f[f"events/{c}"].resize((n // 2,))
    elif kind == "no_duration":
        del f.attrs["duration_us"]
    elif kind == "x_outside":
        f["events/x"][10] = f.attrs["width"]
    else:  # two events of the right camera swapped in time
        t = f["right/events/t"]
        k = int(np.flatnonzero(np.diff(t[()]) > 0)[0])
        t[k : k + 2] = t[k : k + 2][::-1]


DAMAGES = {
    "truncated": r"left events: ms_to_idx\[\d+\] = \d+, but \d+ of the \d+ events come before",
    "no_duration": r"attribute 'duration_us' is missing",
    "x_outside": r"left events: x, y or p outside the 128x96 image",
    "t_disordered": r"right events: t is not in time order",
}


@pytest.mark.parametrize("damage", list(DAMAGES))
def test_check_rejects_damaged_events_whose_checksum_matches(dataset, tmp_path, damage):
    import h5py

    copy = tmp_path / "ds"
    shutil.copytree(dataset, copy)
    with h5py.File(copy / "scenes" / "ci_0001.h5", "r+") as f:
        _damage(f, damage)
    _recompute_checksum(copy, "ci_0001")
    (problem,) = check_dataset(copy)
    assert problem.startswith(str(copy / "scenes" / "ci_0001.h5")), problem
    assert re.search(DAMAGES[damage], problem), problem


def test_generate_remakes_a_scene_that_check_rejects_though_its_checksum_matches(dataset, tmp_path, capsys):
    import h5py

    copy = tmp_path / "ds"
    shutil.copytree(dataset, copy)
    victim, kept = copy / "scenes" / "ci_0001.h5", copy / "scenes" / "ci_0000.h5"
    with h5py.File(victim, "r+") as f:
        _damage(f, "truncated")
    _recompute_checksum(copy, "ci_0001")
    kept_mtime = kept.stat().st_mtime_ns
    (copy / "scenes" / ".ci_0001.h5.k9x2m1.tmp.h5").write_bytes(b"\x89HDF")  # a killed write's debris
    assert main(["dataset", "check", str(copy)]) == 2
    capsys.readouterr()
    generate_dataset(CI, copy, progress=False)
    err = capsys.readouterr().err
    assert re.fullmatch(
        rf"etsim: ci_0001: generating it again: {re.escape(str(victim))}: left events: .*\n", err
    )
    assert kept.stat().st_mtime_ns == kept_mtime  # the sound scene is kept as it was
    a, b = _tree(copy), _tree(dataset)
    assert sorted(a) == sorted(b) and [name for name in a if a[name] != b[name]] == []
    assert check_dataset(copy) == []
