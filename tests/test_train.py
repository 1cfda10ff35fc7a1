"""Training: exact resume after a kill, checkpoints with their config, metrics log, DDP over gloo."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import pytest
import torch
import yaml
from conftest import TINY_MODEL

from etsim.config import validate
from etsim.errors import EtsimError
from etsim.train.checkpoint import load_checkpoint, load_model, save_checkpoint
from etsim.train.config import TrainConfig
from etsim.train.trainer import train, transposed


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


def test_the_motion_loss_weight_reaches_the_optimiser(ci_dataset, tmp_path):
    """Two unrolled steps with ``motion_loss_weight`` leave other weights than the same steps without it."""
    base = {"unroll": True, "unroll_steps": 12, "warmup": True}
    train(_config(tmp_path, ci_dataset, **base), tmp_path / "paper", stop_after=2)
    train(_config(tmp_path, ci_dataset, motion_loss_weight=5.0, **base), tmp_path / "motion", stop_after=2)
    a, b = _weights(tmp_path / "paper" / "last.pt"), _weights(tmp_path / "motion" / "last.pt")
    assert any(not torch.equal(a[k], b[k]) for k in a)


def test_the_iterations_override_trains_and_ships_a_single_refinement(ci_dataset, tmp_path):
    """``iterations: 1`` reaches the model the run trains (other weights than K = 2 after the same steps)
    and the config its checkpoint stores, so a loaded model refines once per window."""
    train(_config(tmp_path, ci_dataset, iterations=1), tmp_path / "single", stop_after=2)
    train(_config(tmp_path, ci_dataset), tmp_path / "double", stop_after=2)
    a, b = _weights(tmp_path / "single" / "last.pt"), _weights(tmp_path / "double" / "last.pt")
    assert any(not torch.equal(a[k], b[k]) for k in a)
    model, _ = load_model(tmp_path / "single" / "last.pt")
    assert model.cfg.iterations == 1 and "iterations" not in TINY_MODEL  # the model config's default is 2


def test_unrolled_training_starts_from_init_from_and_resumes_exactly(ci_dataset, tmp_path):
    """Stage 2 (and 5): whole sequences through the tracker's schedule, from a stage-1 model's weights,
    with the model config's warmup and resample set by the training config."""
    train(_config(tmp_path, ci_dataset, epochs=1), tmp_path / "windows")
    start = _weights(tmp_path / "windows" / "model.pt")
    init = str(tmp_path / "windows" / "model.pt")
    cfg = _config(
        tmp_path, ci_dataset, unroll=True, unroll_steps=12, warmup=True, resample=True, init_from=init
    )
    one = tmp_path / "one"
    train(cfg, one, stop_after=1)  # one AdamW step moves no weight by more than about lr
    after = _weights(one / "last.pt")
    params = [k for k in start if "running_" not in k and "num_batches" not in k]  # not BatchNorm statistics
    assert max(float((after[k] - start[k]).abs().max()) for k in params) < 1.5 * cfg.lr
    full, killed = tmp_path / "full", tmp_path / "killed"
    train(cfg, full)
    train(cfg, killed, stop_after=3)
    train(cfg, killed, resume=True)
    a, b = _weights(full / "last.pt"), _weights(killed / "last.pt")
    assert all(torch.equal(a[k], b[k]) for k in a)
    run_model = load_checkpoint(full / "model.pt")["model_config"]
    assert run_model["warmup"] is True and run_model["resample"] is True  # the run's overrides
    other = {**TINY_MODEL, "d_model": 8}
    (tmp_path / "other.yaml").write_text(yaml.safe_dump(other))
    with pytest.raises(EtsimError, match="init_from weights do not fit this run's model"):
        train(cfg.model_copy(update={"model": str(tmp_path / "other.yaml")}), tmp_path / "bad")


def test_init_from_adds_shift_correlations_without_changing_the_outputs(tmp_path):
    """A checkpoint without ``extra_shifts`` starts a model with them: the widened correlation layer gives
    the checkpoint's outputs on any window; shift correlations that are not an extension are refused."""
    from etsim.models.config import ModelConfig
    from etsim.models.etramamba import ETraMamba, WindowInputs
    from etsim.train.checkpoint import save_checkpoint
    from etsim.train.trainer import _initial_weights

    torch.manual_seed(0)
    base_cfg = ModelConfig(**{**TINY_MODEL, "shift_radius": 2})
    base = ETraMamba(base_cfg).eval()
    path = save_checkpoint(
        tmp_path / "base.pt", {"model": base.state_dict(), "model_config": base_cfg.model_dump(mode="json")}
    )
    wide = ETraMamba(base_cfg.model_copy(update={"extra_shifts": ((1, 1), (2, 3))})).eval()
    wide.load_state_dict(_initial_weights(path, wide))
    g = torch.Generator().manual_seed(1)
    B, T, N, H, W = 1, 4, 3, 40, 48
    queries = torch.rand(B, N, 2, generator=g) * 20 + 10
    inp = WindowInputs(
        events=torch.rand(B, T, 10, H, W, generator=g),
        ref_gray=torch.rand(B, 1, H, W, generator=g),
        queries=queries,
        xy=queries[:, None] + torch.randn(B, T, N, 2, generator=g),
        intrinsics=torch.tensor([[[50.0, 0, 24], [0, 50.0, 20], [0, 0, 1]]]),
        events_right=torch.rand(B, T, 10, H, W, generator=g),
        disparity=torch.full((B, T, N), 3.0),
        baseline=torch.full((B,), 0.1),
    )
    with torch.no_grad():
        a, b = base(inp)[-1], wide(inp)[-1]
    assert wide.corr_mlp[0].weight.shape[1] == base.corr_mlp[0].weight.shape[1] + 9 + 25
    torch.testing.assert_close(b.xy, a.xy, rtol=0, atol=0)
    torch.testing.assert_close(b.disparity, a.disparity, rtol=0, atol=0)
    other = ETraMamba(base_cfg.model_copy(update={"shift_radius": 1, "extra_shifts": ((2, 2),)}))
    with pytest.raises(EtsimError, match=r"shift correlations \[\(2, 2\)\] are not the first"):
        _initial_weights(path, other)


def test_a_stereo_run_starts_from_a_mono_depth_checkpoints_shared_parts(tmp_path):
    """Mono+depth weights start a stereo model: its patch CNN on event patches equals the mono CNN on the
    same patches with a zero depth channel, its correlation MLP equals mono's with a zero depth motion, and
    what only stereo has keeps its own initialisation; a stereo checkpoint cannot start a mono model."""
    from etsim.models.config import ModelConfig
    from etsim.models.etramamba import ETraMamba
    from etsim.train.checkpoint import save_checkpoint
    from etsim.train.trainer import _initial_weights
    from etsim.train.transfer import CORRELATION_INPUT, PATCH_INPUT

    torch.manual_seed(0)
    mono_cfg = ModelConfig(**{**TINY_MODEL, "mode": "mono_depth"})
    mono = ETraMamba(mono_cfg).eval()
    path = save_checkpoint(
        tmp_path / "mono.pt", {"model": mono.state_dict(), "model_config": mono_cfg.model_dump(mode="json")}
    )
    stereo = ETraMamba(ModelConfig(**TINY_MODEL)).eval()
    own = {k: v.clone() for k, v in stereo.state_dict().items()}
    stereo.load_state_dict(_initial_weights(path, stereo))
    g = torch.Generator().manual_seed(1)
    patches = torch.rand(2, 3, 10, 15, 15, generator=g)
    corr = torch.rand(2, 3, stereo.corr_mlp[0].in_features, generator=g)
    with torch.no_grad():
        with_depth = torch.cat([patches, torch.zeros(2, 3, 1, 15, 15)], dim=2)
        torch.testing.assert_close(stereo.patch_cnn(patches), mono.patch_cnn(with_depth))
        no_motion = torch.cat([corr[..., :2], torch.zeros(2, 3, 1), corr[..., 2:]], dim=-1)
        torch.testing.assert_close(stereo.corr_mlp(corr), mono.corr_mlp(no_motion))
    now, theirs = stereo.state_dict(), mono.state_dict()
    stereo_only = [k for k in now if k.startswith(("fusion.", "disparity_head."))]
    shared = [k for k in now if k not in stereo_only and k not in (PATCH_INPUT, CORRELATION_INPUT)]
    assert len(shared) > 40 and all(k in theirs for k in shared)
    assert all(torch.equal(now[k], theirs[k]) for k in shared)
    assert all(torch.equal(now[k], own[k]) for k in stereo_only)
    stereo_path = save_checkpoint(
        tmp_path / "stereo.pt",
        {"model": stereo.state_dict(), "model_config": stereo.cfg.model_dump(mode="json")},
    )
    with pytest.raises(EtsimError, match="a mono_depth run starts only from a mono_depth one"):
        _initial_weights(stereo_path, ETraMamba(mono_cfg))


def test_a_concat_stereo_model_from_mono_depth_weights_starts_as_the_mono_depth_tracker(tmp_path):
    """With ``stereo_fusion: concat`` the whole fusion carries over, the right view's columns at zero, and
    the left/right correlations (``stereo_shifts``) start at zero weight: on a flat depth map at the near
    clip (normalised 0, no depth motion) the stereo model's first refinement of the left events equals
    the mono+depth model's, whatever the right view holds."""
    from etsim.models.config import ModelConfig
    from etsim.models.etramamba import ETraMamba, WindowInputs
    from etsim.train.checkpoint import save_checkpoint
    from etsim.train.trainer import _initial_weights

    torch.manual_seed(0)
    mono_cfg = ModelConfig(**{**TINY_MODEL, "mode": "mono_depth"})
    mono = ETraMamba(mono_cfg).eval()
    path = save_checkpoint(
        tmp_path / "mono.pt", {"model": mono.state_dict(), "model_config": mono_cfg.model_dump(mode="json")}
    )
    concat = {"stereo_fusion": "concat", "stereo_shifts": ((2, 1),)}
    stereo = ETraMamba(ModelConfig(**{**TINY_MODEL, **concat})).eval()
    stereo.load_state_dict(_initial_weights(path, stereo))
    g = torch.Generator().manual_seed(2)
    B, T, N, H, W = 1, 4, 3, 40, 48
    queries = torch.rand(B, N, 2, generator=g) * 20 + 10
    common = {
        "events": torch.rand(B, T, 10, H, W, generator=g),
        "ref_gray": torch.rand(B, 1, H, W, generator=g),
        "queries": queries,
        "xy": queries[:, None] + torch.randn(B, T, N, 2, generator=g),
        "intrinsics": torch.tensor([[[50.0, 0, 24], [0, 50.0, 20], [0, 0, 1]]]),
    }
    mono_in = WindowInputs(**common, depth=torch.zeros(B, T, 1, H, W))
    stereo_in = WindowInputs(
        **common,
        events_right=torch.rand(B, T, 10, H, W, generator=g),
        disparity=torch.full((B, T, N), 3.0),
        baseline=torch.full((B,), 0.1),
    )
    with torch.no_grad():
        a, b = mono(mono_in, iterations=1)[-1], stereo(stereo_in, iterations=1)[-1]
    torch.testing.assert_close(b.xy, a.xy)
    torch.testing.assert_close(b.confidence, a.confidence)
    torch.testing.assert_close(stereo.fusion[0].weight[:, :48], mono.fusion[0].weight, rtol=0, atol=0)
    assert torch.count_nonzero(stereo.fusion[0].weight[:, 48:]) == 0
    assert torch.count_nonzero(stereo.corr_mlp[0].weight[:, -5:]) == 0


def test_transposed_batches_train_deterministically_and_resume_exactly(ci_dataset, tmp_path):
    """Mono+depth with ``transpose``: about half the steps' coins come up, a killed run resumes to the
    same weights, and the weights differ from a run without it (so the batches really were transposed)."""
    assert 400 < sum(transposed(3, step) for step in range(1000)) < 600
    assert [transposed(3, step) for step in range(6)] == [False] * 5 + [True]  # seed 3's 6 steps (3 epochs)
    mono = {"model": _tiny_mono(tmp_path), "unroll": True, "unroll_steps": 8, "epochs": 3}
    cfg = _config(tmp_path, ci_dataset, transpose=True, **mono)
    full, killed, plain = tmp_path / "full", tmp_path / "killed", tmp_path / "plain"
    train(cfg, full)
    train(cfg, killed, stop_after=5)
    train(cfg, killed, resume=True)
    train(_config(tmp_path, ci_dataset, **mono), plain)
    a, b, c = (_weights(run / "last.pt") for run in (full, killed, plain))
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def _tiny_mono(tmp_path) -> str:
    path = tmp_path / "tiny_mono.yaml"
    path.write_text(yaml.safe_dump({**TINY_MODEL, "mode": "mono_depth"}))
    return str(path)


def test_resume_needs_a_run(ci_dataset, tmp_path):
    with pytest.raises(EtsimError, match="nothing to resume"):
        train(_config(tmp_path, ci_dataset), tmp_path / "none", resume=True)


def test_resume_refuses_a_changed_model_yaml_and_a_model_file(ci_dataset, tmp_path):
    """The train config names the model YAML by path: an edit there since the kill is refused by field, not
    a size mismatch deep in torch (or, for a field without weights, a run silently mixing two models)."""
    cfg, out = _config(tmp_path, ci_dataset), tmp_path / "run"
    train(cfg, out, stop_after=1)
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump({**TINY_MODEL, "iterations": 1}))
    with pytest.raises(EtsimError, match=r"different model config \(.*tiny.yaml: fields iterations\)"):
        train(cfg, out, resume=True)
    state = load_checkpoint(out / "last.pt")
    save_checkpoint(out / "last.pt", {"model": state["model"], "model_config": state["model_config"]})
    with pytest.raises(EtsimError, match=r"last\.pt: not a training state .*a model\.pt"):
        train(cfg, out, resume=True)


@pytest.mark.parametrize(
    "mode", [{}, {"unroll": True, "unroll_steps": 12, "warmup": True}], ids=["windows", "unrolled"]
)
def test_ddp_two_gloo_processes(ci_dataset, tmp_path, mode):
    """`torchrun --nproc_per_node 2 -m etsim.cli.main train` on the CPU: both ranks step, rank 0 writes.

    Unrolled, every window backpropagates on its own (several all-reduces per step): the ranks must
    agree on the number of windows, which the batches of one length ensure.
    """
    cfg = _config(tmp_path, ci_dataset, epochs=1, checkpoint_every=100, **mode)
    path = tmp_path / "train.yaml"
    path.write_text(yaml.safe_dump(cfg.model_dump(mode="json")))
    out = tmp_path / "ddp"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2"]
    cmd += ["-m", "etsim.cli.main", "train", "--config", str(path), "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    log = proc.stdout + proc.stderr
    assert "2 processes" in log and ("sequences (unrolled)" in log) == bool(mode)
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert len(rows) == 1 and float(rows[0]["train_loss"]) > 0
    load_model(out / "model.pt")


def test_model_overfits_two_sequences(ci_dataset):
    """A tiny model trained on the windows of the two longest training sequences cuts their 2D error."""
    from etsim.models.config import ModelConfig
    from etsim.models.etramamba import ETraMamba
    from etsim.models.loss import track_loss
    from etsim.train.trainer import window_inputs
    from etsim.train.windows import TrainWindows, WindowSpec

    torch.manual_seed(0)
    tiny = {
        k: v for k, v in TINY_MODEL.items() if k not in ("mode", "patch_size", "cnn_channels", "cnn_strides")
    }
    cfg = ModelConfig(
        mode="mono_depth", **{**tiny, "d_model": 32, "cnn_channels": (8, 16), "cnn_strides": (2, 2)}
    )
    ds = TrainWindows(ci_dataset, "train", WindowSpec(12, 8), stereo=False, progress=False)
    longest = sorted(range(len(ds.sequences)), key=lambda s: -ds.sequences[s]["timestamps"].shape[0])[:2]
    batches = []
    for length in (6, 12):  # the first partial windows and the full ones, one batch each
        idx = [i for i, (s, _, n, _) in enumerate(ds.index) if s in longest and n == length]
        batch = torch.utils.data.default_collate([ds[i] for i in idx])
        batches.append(window_inputs(batch, torch.device("cpu")))

    def error(model=None) -> float:
        errs = []
        for inp, tgt in batches:
            xy = inp.xy if model is None else model(inp)[-1].xy
            errs.append(float((xy - tgt.xy).norm(dim=-1)[tgt.visible].mean()))
        return sum(errs) / len(errs)

    model = ETraMamba(cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=5e-3)
    for it in range(150):
        inp, tgt = batches[it % 2]
        loss, _ = track_loss(model(inp), tgt)
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    with torch.no_grad():
        start, end = error(), error(model)
    assert start > 3.0
    assert end < 0.4 * start, (start, end)
