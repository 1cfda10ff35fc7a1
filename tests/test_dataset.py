"""The generated EvD-style dataset: geometry that must reproject, Algorithm 1's rules, resume, checks."""

from __future__ import annotations

import itertools
import json
import shutil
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
