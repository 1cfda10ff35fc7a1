"""Training: exact resume after a kill, checkpoints with their config, metrics log, DDP over gloo."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import pytest
import torch
import yaml

from etsim.config import validate
from etsim.errors import EtsimError
from etsim.train.checkpoint import load_checkpoint, load_model
from etsim.train.config import TrainConfig
from etsim.train.trainer import train

TINY_MODEL = {
    "mode": "stereo",
    "d_model": 16,
    "d_state": 4,
    "groups": 1,
    "cnn_channels": [8],
    "cnn_strides": [2],
    "cnn_pool": 2,
    "corr_hidden": 16,
    "pos_hidden": 16,
    "fusion_hidden": 32,
    "head_hidden": 16,
    "affine_hidden": 8,
    "patch_size": 15,
}


def _config(tmp_path, dataset, **overrides) -> TrainConfig:
    model = tmp_path / "tiny.yaml"
    model.write_text(yaml.safe_dump(TINY_MODEL))
    data = {
        "model": str(model),
        "dataset": str(dataset),
        "val_scenes": 0,
        "epochs": 2,
        "batch_size": 2,
        "points": 4,
        "lr": 1e-3,
        "checkpoint_every": 1,
        "seed": 3,
        **overrides,
    }
    return validate(TrainConfig, data, "test")


def _weights(path) -> dict[str, torch.Tensor]:
    return load_checkpoint(path)["model"]


def test_resume_after_a_kill_is_exact(ci_dataset, tmp_path):
    cfg = _config(tmp_path, ci_dataset)
    full = tmp_path / "full"
    train(cfg, full)
    killed = tmp_path / "killed"
    train(cfg, killed, stop_after=5)  # "killed" in the first epoch, after 5 steps
    assert not (killed / "metrics.csv").exists()
    with pytest.raises(EtsimError, match="holds a run already"):
        train(cfg, killed)
    train(cfg, killed, resume=True)
    a, b = _weights(full / "last.pt"), _weights(killed / "last.pt")
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    rows = list(csv.DictReader((killed / "metrics.csv").open()))
    assert [r["epoch"] for r in rows] == ["1", "2"]
    full_rows = list(csv.DictReader((full / "metrics.csv").open()))
    drop_wall = [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]
    assert drop_wall == [{k: v for k, v in r.items() if k != "wall_s"} for r in full_rows]
    model, extra = load_model(full / "model.pt")
    assert model.cfg.stereo and extra["train_config"]["seed"] == 3
    with pytest.raises(EtsimError, match="different config"):
        train(_config(tmp_path, ci_dataset, lr=2e-3), killed, resume=True)


def test_resume_needs_a_run(ci_dataset, tmp_path):
    with pytest.raises(EtsimError, match="nothing to resume"):
        train(_config(tmp_path, ci_dataset), tmp_path / "none", resume=True)


def test_ddp_two_gloo_processes(ci_dataset, tmp_path):
    """`torchrun --nproc_per_node 2 -m etsim.cli.main train` on the CPU: both ranks step, rank 0 writes."""
    cfg = _config(tmp_path, ci_dataset, epochs=1, checkpoint_every=100)
    path = tmp_path / "train.yaml"
    path.write_text(yaml.safe_dump(cfg.model_dump(mode="json")))
    out = tmp_path / "ddp"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2"]
    cmd += ["-m", "etsim.cli.main", "train", "--config", str(path), "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "2 processes" in proc.stdout + proc.stderr
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert len(rows) == 1 and float(rows[0]["train_loss"]) > 0
    load_model(out / "model.pt")
