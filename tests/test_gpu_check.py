"""benchmarks/gpu_check.py's CPU dry run: one JSON record, every figure measured, the targets stated."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "gpu_check.py"
FIGURES = {
    "egl_render_fps",
    "pixel_model_Mev_s",
    "paper_ms_per_step_fp32",
    "paper_ms_per_step_bf16",
    "paper_training_windows_per_s",
    "loop_sim_s_per_wall_s",
    "loop_paper_sim_s_per_wall_s",
}
#: A CUDA test run's JUnit XML as pytest writes it: 4 tests, 1 passed, 1 failed, 1 error, 1 skipped.
JUNIT = """<?xml version="1.0" encoding="utf-8"?>
<testsuites><testsuite name="pytest" errors="1" failures="1" skipped="1" tests="4" time="1.0">
<testcase classname="tests.test_a" name="test_cuda_ok" time="1"/>
<testcase classname="tests.test_a" name="test_cuda_bad" time="1"><failure message="x">x</failure></testcase>
<testcase classname="tests.test_b" name="test_cuda_broken" time="1"><error message="y">y</error></testcase>
<testcase classname="tests.test_b" name="test_cuda_skip" time="1"><skipped message="z">z</skipped></testcase>
</testsuite></testsuites>
"""


def run(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}
    env.pop("ETSIM_GPU_CHECK_COMMAND", None)
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
    )


@pytest.fixture(scope="module")
def dry(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gpu_check")
    junit = folder / "cuda_tests.xml"
    junit.write_text(JUNIT)
    out = folder / "out" / "gpu_check.json"
    proc = run("--dry-run", "--json", str(out), "--tests-junit", str(junit), "--commit", "abc123")
    return proc, out


@pytest.mark.slow
def test_dry_run_prints_one_record_and_writes_it(dry):
    proc, out = dry
    record = json.loads(proc.stdout)  # stdout holds the record alone
    assert json.loads(out.read_text()) == record
    assert sorted(p.name for p in out.parent.iterdir()) == ["gpu_check.json"]  # no temporary file left
    assert record["dry_run"] is True and record["device"] == "cpu"
    assert record["git_commit"] == "abc123"
    assert "--dry-run" in record["command"] and "gpu_check.py" in record["command"]
    assert record["size"] == {"width": 64, "height": 48, "model": "tiny_mono"}
    for key in ("cpu", "cores", "torch", "mujoco", "numba"):
        assert key in record["machine"]
    assert set(record["seconds"]) == {"render", "events", "latency", "training", "loop", "total"}


@pytest.mark.slow
def test_dry_run_measures_every_figure_against_its_target(dry):
    proc, _ = dry
    record = json.loads(proc.stdout)
    figures = record["figures"]
    assert set(figures) == FIGURES
    for name, fig in figures.items():
        value = fig["value"]
        assert isinstance(value, int | float) and math.isfinite(value) and value > 0, (name, fig)
        assert fig["verdict"] == "not judged: dry run", name
        assert fig["unit"]
    for name in ("paper_ms_per_step_fp32", "paper_ms_per_step_bf16"):
        target = figures[name]["target"]
        assert target["at_most"] == 1.0 and target["paper"] == 2.11 and "at_least" not in target
    for name in ("loop_sim_s_per_wall_s", "loop_paper_sim_s_per_wall_s"):
        assert figures[name]["target"]["at_least"] == 5.0 and "at_most" not in figures[name]["target"]
    assert figures["egl_render_fps"]["target"]["at_least"] == 100.0
    assert figures["pixel_model_Mev_s"]["target"]["at_least"] == 5.0
    assert figures["paper_training_windows_per_s"]["target"] is None


@pytest.mark.slow
def test_dry_run_figures_agree_with_their_details(dry):
    proc, _ = dry
    record = json.loads(proc.stdout)
    figures, details = record["figures"], record["details"]
    events = details["events"]["cpu"]  # events/s = events per frame x frames/s
    frames = details["events"]["frames"]
    assert frames == 7 and events["events"] > 0
    assert figures["pixel_model_Mev_s"]["value"] == pytest.approx(
        events["events"] / frames * events["fps"] / 1e6, rel=2e-3
    )
    for precision in ("fp32", "bf16"):  # per step = per window / stride (w / 2 = 6)
        row = details["latency"][precision]
        assert row["points"] == 20 and row["window"] == 12 and row["stride"] == 6
        assert figures[f"paper_ms_per_step_{precision}"]["value"] == row["mamba_ms_per_step"]
        assert row["mamba_ms_per_step"] == pytest.approx(row["mamba_ms_per_window"] / 6, abs=1e-3)
    mamba = next(r for r in details["training"]["rows"] if r["backbone"] == "mamba")
    assert mamba["batch"] == 2 and mamba["window"] == 12
    windows_per_s = figures["paper_training_windows_per_s"]["value"]
    s_per_step = mamba["s_per_step"]  # rounded to 1 ms: windows/s lies within what that rounding allows
    assert 2 / (s_per_step + 5e-4) - 0.005 <= windows_per_s <= 2 / (s_per_step - 5e-4) + 0.005
    for name, key in (
        ("loop_sim_s_per_wall_s", "shipped_small_mono_closed_loop"),
        ("loop_paper_sim_s_per_wall_s", "random_model_open_loop"),
    ):
        row = details["loop"][key]
        assert row["agent"] == "etramamba" and row["sim_s"] > 0
        assert figures[name]["value"] == pytest.approx(row["sim_s"] / row["wall_s"], rel=1e-3)
    assert details["loop"]["random_model_open_loop"]["steps"] == 24  # 0.1 s at 240 Hz, open loop: whole


@pytest.mark.slow
def test_dry_run_records_the_cuda_tests_and_fails_on_theirs(dry):
    proc, _ = dry
    record = json.loads(proc.stdout)
    assert record["cuda_tests"] == {
        "passed": 1,
        "tests": 4,
        "failures": 1,
        "errors": 1,
        "skipped": 1,
        "failed_tests": ["tests.test_a.test_cuda_bad", "tests.test_b.test_cuda_broken"],
        "tests_run": [
            "tests.test_a.test_cuda_ok",
            "tests.test_a.test_cuda_bad",
            "tests.test_b.test_cuda_broken",
            "tests.test_b.test_cuda_skip",
        ],
    }
    assert proc.returncode == 1  # every figure measured: the failed CUDA tests alone fail the check


def test_missing_junit_file_is_an_error_naming_it(tmp_path):
    missing = tmp_path / "none.xml"
    proc = run("--dry-run", "--tests-junit", str(missing))
    assert proc.returncode == 2 and proc.stdout == ""
    assert f"--tests-junit {missing}: no such file" in proc.stderr
