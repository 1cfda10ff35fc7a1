"""``etsim eval tracking`` end to end on the ci dataset: files, schema, scores recomputed independently."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from etsim.cli.main import main
from etsim.data.scene_file import SceneFile


@pytest.fixture(scope="module")
def evaluated(ci_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    methods = "zero,klt,klt+depth,klt+stereo"
    assert (
        main(
            [
                "eval",
                "tracking",
                "--dataset",
                str(ci_dataset),
                "--methods",
                methods,
                "--compare-to",
                "klt+depth",
            ]
            + ["--out", str(out)]
        )
        == 0
    )
    return out, json.loads((out / "results.json").read_text())


def test_outputs_and_schema(ci_dataset, evaluated):
    out, results = evaluated
    manifest = json.loads((ci_dataset / "manifest.json").read_text())
    test_ids = [s["id"] for s in manifest["sequences"] if s["split"] == "test"]
    assert set(results["methods"]) == {"zero", "klt", "klt+depth", "klt+stereo"}
    for name, r in results["methods"].items():
        assert set(r["sequences"]) == set(test_ids)
        need = {"FA_2px", "FA_3px", "FA_5px", "TFR_2px", "TFR_3px", "TFR_5px", "RMSE_2D"}
        if "+" in name:
            need |= {"FA_0.10m", "FA_0.15m", "FA_0.20m", "TFR_0.10m", "TFR_0.15m", "TFR_0.20m", "RMSE_3D"}
        assert need <= set(r["mean"]) and all(need <= set(m) for m in r["sequences"].values())
        for seq_id in test_ids:
            rows = np.loadtxt(out / "predictions" / name / f"{seq_id}.txt")
            assert rows.shape[1] == 4 and (out / "plots" / f"{seq_id}.png").is_file()
    table = (out / "table.md").read_text()
    assert "| klt+stereo |" in table and "(paper, EvD-PointOdyssey)" in table


def test_zero_motion_scores_match_a_hand_computation(ci_dataset, evaluated):
    """Zero motion predicts the first position forever: its 5 px TFR is the share of later GT steps that
    stay within 5 px of the start, per track, averaged; and its RMSE the root of the mean squared drift."""
    _, results = evaluated
    manifest = json.loads((ci_dataset / "manifest.json").read_text())
    for s in (s for s in manifest["sequences"] if s["split"] == "test"):
        with SceneFile(ci_dataset / s["file"]) as f:
            xy = f.sequence(s["id"].split("/")[1])["trajs_2d"]
        drift = np.linalg.norm(xy[1:] - xy[0], axis=-1)  # (T-1, N)
        got = results["methods"]["zero"]["sequences"][s["id"]]
        assert got["TFR_5px"] == pytest.approx(np.mean((drift <= 5).mean(axis=0)))
        assert got["RMSE_2D"] == pytest.approx(np.sqrt(np.mean(drift**2)))


def test_sequences_are_split_in_thirds_by_their_image_motion(ci_dataset, evaluated):
    """Each sequence's motion is its points' median GT motion per step, recomputed here from its file;
    with 3 sequences each third of the table's block by motion is one sequence, with that one's scores."""
    out, results = evaluated
    manifest = json.loads((ci_dataset / "manifest.json").read_text())
    motion = results["motion_px_per_step"]
    for s in (s for s in manifest["sequences"] if s["split"] == "test"):
        with SceneFile(ci_dataset / s["file"]) as f:
            xy = f.sequence(s["id"].split("/")[1])["trajs_2d"]
        assert motion[s["id"]] == pytest.approx(np.median(np.linalg.norm(xy[1:] - xy[:-1], axis=-1)))
    assert len(motion) == 3 and len(set(motion.values())) == 3
    table = (out / "table.md").read_text()
    for third, seq_id in zip(("slow", "middle", "fast"), sorted(motion, key=motion.get), strict=True):
        got = results["methods"]["klt"]["sequences"][seq_id]
        row = next(line for line in table.splitlines() if line.startswith(f"| klt | {third} "))
        assert row.endswith(
            f"| 1 | {got['FA_2px']:.4f} | {got['FA_5px']:.4f} | {got['TFR_5px']:.4f} | {got['RMSE_2D']:.4f} |"
        )


def test_klt_beats_zero_motion_and_depth_lookup_3d(evaluated):
    _, results = evaluated
    m = results["methods"]
    assert m["klt"]["mean"]["TFR_5px"] > m["zero"]["mean"]["TFR_5px"] + 0.2
    assert m["klt+depth"]["mean"]["RMSE_3D"] < 1.0


def test_methods_are_paired_with_the_baseline_sequence_by_sequence(ci_dataset, evaluated):
    """klt's 2D is klt+depth's (the same tracker): every sequence a tie; zero motion loses to it wherever
    they differ; klt+stereo is paired on 3D too, klt (no 3D) is not. The ci split's sequences are of one
    scene, and the bootstrap draws scenes: one gives no interval."""
    out, results = evaluated
    n = len(results["methods"]["klt"]["sequences"])
    paired = results["comparisons"]["klt+depth"]
    assert set(paired) == {"zero", "klt", "klt+stereo"}
    same = paired["klt"]["FA_5px"]
    assert (same["mean_diff"], same["ties"], same["pairs"], same["groups"]) == (0.0, n, n, 1)
    assert {s.split("/")[0] for s in results["methods"]["klt"]["sequences"]} == {"ci_0001"}
    assert "TFR_0.10m" in paired["klt+stereo"] and "TFR_0.10m" not in paired["klt"]
    zero = paired["zero"]["TFR_5px"]
    assert zero["wins"] == 0 and zero["losses"] > 0 and zero["mean_diff"] < 0
    assert all(math.isnan(v) for v in zero["ci95"])
    table = (out / "table.md").read_text()
    assert f"### Paired against klt+depth (ci, split test, {n} sequences in 1 scenes)" in table


def test_unknown_and_untrained_methods_are_refused(ci_dataset, tmp_path, capsys):
    args = ["eval", "tracking", "--dataset", str(ci_dataset), "--out", str(tmp_path), "--methods"]
    assert main([*args, "kalman"]) == 2
    assert "unknown method 'kalman'" in capsys.readouterr().err
    assert main([*args, "transformer"]) == 2
    assert "needs --checkpoint with a trained transformer model" in capsys.readouterr().err
    assert main([*args, "zero", "--compare-to", "klt"]) == 2  # refused before any sequence runs
    assert "compare to 'klt': not among the methods run, ['zero']" in capsys.readouterr().err
    assert not (tmp_path / "results.json").exists()
