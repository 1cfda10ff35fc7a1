"""The training loop: one process or ``torchrun`` DDP, AdamW + cosine, validation each epoch, exact resume.

A run directory holds ``config.yaml`` (the training config), ``last.pt`` (the full training state, saved
every ``checkpoint_every`` steps and at each epoch's end), ``model.pt`` (the weights of the epoch with the
best validation error, with both configs) and ``metrics.csv`` (one row per epoch, rewritten from the
history stored in ``last.pt``, so a resumed run never duplicates rows). Window order and augmentations
are functions of (seed, epoch, index), so a run resumed from any saved step continues exactly as if it
had never stopped.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from tqdm import tqdm

from etsim.config import StrictModel, dump_yaml, validate
from etsim.data.manifest import load_manifest
from etsim.errors import EtsimError
from etsim.files import write_text_atomic
from etsim.models.config import load_model_config
from etsim.models.etramamba import ETraMamba, WindowInputs
from etsim.models.loss import PAPER_LOSS, LossWeights, Targets, track_loss
from etsim.models.mamba import param_groups
from etsim.train.card import model_card
from etsim.train.checkpoint import load_checkpoint, model_config_of, save_checkpoint
from etsim.train.config import TrainConfig
from etsim.train.transfer import stereo_from_mono
from etsim.train.unroll import batch_to, unrolled_step, validate_sequences
from etsim.train.windows import LengthBatches, TrainSequences, TrainWindows, WindowSpec, transpose_batch


@dataclass(frozen=True)
class _Dist:
    """This process's place in a (possibly one-process) run."""

    rank: int
    world: int
    local_rank: int

    @property
    def main(self) -> bool:
        """Whether this process writes files and shows progress."""
        return self.rank == 0


def _init_distributed(device: torch.device) -> _Dist:
    """Join the ``torchrun`` process group if one is set up (gloo on the CPU, nccl on CUDA)."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world == 1:
        return _Dist(0, 1, 0)
    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if device.type == "cuda" else "gloo")
    return _Dist(dist.get_rank(), world, int(os.environ.get("LOCAL_RANK", "0")))


def _device(cfg: TrainConfig, local_rank: int) -> torch.device:
    """The configured device; ``auto`` is this process's GPU under torchrun, else the CPU."""
    if cfg.device == "auto":
        return torch.device(f"cuda:{local_rank}" if torch.cuda.is_available() else "cpu")
    device = torch.device(cfg.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise EtsimError(f"device {cfg.device!r} requested, but CUDA is not available")
    return device


def split_scenes(root: Path, split: str, val_scenes: int) -> tuple[set[str], set[str]]:
    """(training scenes, validation scenes) of ``split``: the last ``val_scenes`` scene names validate."""
    manifest = load_manifest(root)
    names = sorted({s["id"].split("/")[0] for s in manifest["sequences"] if s["split"] == split})
    if val_scenes >= len(names):
        raise EtsimError(f"{root}: split {split!r} has {len(names)} scenes; cannot hold out {val_scenes}")
    cut = len(names) - val_scenes
    return set(names[:cut]), set(names[cut:])


def transposed(seed: int, step: int) -> bool:
    """Whether optimiser step ``step`` trains on its batch transposed (the ``transpose`` option).

    A coin drawn from ``(seed, step)``: the same in every process and after a resume.
    """
    return bool(np.random.default_rng((seed, step, 11)).random() < 0.5)


def window_inputs(batch: dict[str, torch.Tensor], device: torch.device) -> tuple[WindowInputs, Targets]:
    """Model inputs and loss targets of a collated batch of :class:`TrainWindows` items."""
    b = batch_to(batch, device)
    stereo = "events_right" in b
    inp = WindowInputs(
        events=b["events"],
        ref_gray=b["ref_gray"],
        queries=b["queries"],
        xy=b["xy_init"],
        intrinsics=b["intrinsics"],
        depth=b.get("depth"),
        events_right=b.get("events_right"),
        disparity=b.get("disparity_init"),
        baseline=b.get("baseline"),
    )
    z = b["disparity"] if stereo else b["trajs_3d_cam"][..., 2]
    return inp, Targets(b["trajs_2d"], z, b["trajs_3d_cam"], b["visibs"])


def optimizer_step(
    net: torch.nn.Module,
    inp: WindowInputs,
    tgt: Targets,
    optimizer: torch.optim.Optimizer,
    grad_clip: float,
    amp: bool,
    weights: LossWeights = PAPER_LOSS,
) -> dict[str, float]:
    """One training step on a batch: forward (bf16 autocast if ``amp``), loss, backward, clip, update.

    ``net`` may be the DDP wrapper; returns the loss terms for logs.
    """
    device_type = next(net.parameters()).device.type
    with torch.autocast(device_type=device_type, dtype=torch.bfloat16, enabled=amp):
        preds = net(inp)
    loss, terms = track_loss(preds, tgt, weights)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(net.parameters(), grad_clip)
    optimizer.step()
    return terms


def train(
    cfg: TrainConfig, out: str | os.PathLike, *, resume: bool = False, stop_after: int | None = None
) -> Path:
    """Train into the run directory ``out``; ``resume`` continues from its ``last.pt``.

    ``stop_after`` ends the run after that many optimiser steps in this call (a simulated kill, for tests).
    Returns the path of ``model.pt``.
    """
    out = Path(out)
    device = _device(cfg, int(os.environ.get("LOCAL_RANK", "0")))
    dd = _init_distributed(device)
    state = _load_state(out, cfg) if resume else None
    if not resume and (out / "last.pt").exists():
        raise EtsimError(
            f"{out}: holds a run already (last.pt); pass --resume to continue it, or choose --out"
        )
    torch.manual_seed(cfg.seed)
    model_cfg = load_model_config(cfg.model)
    overridable = ("warmup", "resample", "iterations")
    overrides = {key: getattr(cfg, key) for key in overridable if getattr(cfg, key) is not None}
    model_cfg = model_cfg.model_copy(update=overrides)
    if state is not None:  # the model YAML is a path in the train config: it may have changed since
        saved = model_config_of(state, str(out / "last.pt"))
        if saved != model_cfg:
            raise EtsimError(
                f"{out / 'last.pt'}: was trained with a different model config ({cfg.model}: fields "
                f"{', '.join(_changed_fields(saved, model_cfg))}); cannot resume"
            )
    root = Path(cfg.dataset)
    train_scenes, val_scenes = split_scenes(root, cfg.split, cfg.val_scenes)
    spec = WindowSpec(
        model_cfg.window,
        cfg.points,
        cfg.init_noise_px,
        cfg.disparity_noise_px,
        cfg.flip,
        model_cfg.warmup,
        cfg.flip_vertical,
        cfg.disparity_shift_px,
    )
    stereo = model_cfg.stereo
    common = {"stereo": stereo, "seed": cfg.seed, "progress": dd.main}
    if cfg.unroll:
        train_ds = TrainSequences(
            root,
            cfg.split,
            spec,
            steps=cfg.unroll_steps,
            scenes=train_scenes,
            strides=cfg.time_strides,
            **common,
        )
    else:
        train_ds = TrainWindows(root, cfg.split, spec, scenes=train_scenes, **common)
    val_loader = None
    if val_scenes:  # whole sequences, every point, one at a time: the tracker's own errors
        val_ds = TrainSequences(root, cfg.split, spec, scenes=val_scenes, augment=False, **common)
        val_loader = torch.utils.data.DataLoader(
            val_ds, batch_sampler=LengthBatches(val_ds, 1, cfg.seed, drop_last=False)
        )
    sampler = LengthBatches(train_ds, cfg.batch_size, cfg.seed, dd.rank, dd.world)
    unit = "sequences (unrolled)" if cfg.unroll else "windows"
    n_steps = len(sampler)
    if n_steps < 1:
        raise EtsimError(f"{root}: {len(train_ds)} training {unit}, fewer than one batch of {cfg.batch_size}")
    total_steps = n_steps * cfg.epochs

    model = ETraMamba(model_cfg).to(device)
    if cfg.init_from is not None and state is None:
        model.load_state_dict(_initial_weights(Path(cfg.init_from), model))
    optimizer = torch.optim.AdamW(param_groups(model, cfg.weight_decay), lr=cfg.lr)
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=total_steps, eta_min=cfg.lr_min)
    weights = LossWeights(motion=cfg.motion_loss_weight)
    step, history, best, epoch_losses = 0, [], math.inf, []
    if state is not None:
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        step, history, best = state["step"], list(state["history"]), state["best_val_epe_px"]
        epoch_losses = list(state["epoch_losses"])
    net = torch.nn.parallel.DistributedDataParallel(model) if dd.world > 1 else model
    loader = torch.utils.data.DataLoader(train_ds, batch_sampler=sampler, num_workers=cfg.workers)
    amp = cfg.amp == "bf16" or (cfg.amp == "auto" and device.type == "cuda")
    if dd.main:
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / "config.yaml", dump_yaml(cfg))
        tqdm.write(
            f"training {cfg.model} on {len(train_ds)} {unit} ({n_steps} steps per epoch) with {dd.world} "
            f"process{'es' if dd.world > 1 else ''} on {device}; run directory {out}"
        )

    def payload() -> dict:
        return {
            "model": model.state_dict(),
            "model_config": model_cfg.model_dump(mode="json"),
            "train_config": cfg.model_dump(mode="json"),
            "optimizer": optimizer.state_dict(),
            "scheduler": scheduler.state_dict(),
            "step": step,
            "history": history,
            "best_val_epe_px": best,
            "epoch_losses": epoch_losses,
        }

    done_here = 0
    t_start = time.monotonic() - (history[-1]["wall_s"] if history else 0.0)
    while step < total_steps:
        epoch, in_epoch = divmod(step, n_steps)
        train_ds.set_epoch(epoch)
        sampler.epoch, sampler.skip = epoch, in_epoch
        bar = tqdm(
            loader,
            total=n_steps,
            initial=in_epoch,
            desc=f"epoch {epoch + 1}/{cfg.epochs}",
            disable=not dd.main,
        )
        for batch in bar:
            if cfg.transpose and not model_cfg.stereo and transposed(cfg.seed, step):
                batch = transpose_batch(batch)
            if cfg.unroll:
                terms = unrolled_step(
                    net,
                    batch_to(batch, device),
                    model_cfg.window,
                    model_cfg.warmup,
                    optimizer,
                    cfg.grad_clip,
                    amp,
                    weights,
                )
            else:
                terms = optimizer_step(
                    net, *window_inputs(batch, device), optimizer, cfg.grad_clip, amp, weights
                )
            scheduler.step()
            step += 1
            done_here += 1
            epoch_losses.append(terms["loss"])
            bar.set_postfix(loss=f"{terms['loss']:.3f}", epe=f"{terms['epe_px']:.2f}px")
            if dd.main and step % cfg.checkpoint_every == 0 and step % n_steps:
                save_checkpoint(out / "last.pt", payload())
            if stop_after is not None and done_here >= stop_after:
                break
        stop = stop_after is not None and done_here >= stop_after
        if step % n_steps:  # stopped inside an epoch: a resume continues from the last saved step
            return out / "model.pt"
        row = {"epoch": epoch + 1, "step": step, "lr": scheduler.get_last_lr()[0]}
        row["train_loss"] = float(np.mean(epoch_losses))
        epoch_losses = []
        if val_loader is not None:
            row.update(validate_sequences(model, val_loader, model_cfg.window, model_cfg.warmup, device))
        row["wall_s"] = time.monotonic() - t_start
        history.append(row)
        if dd.main:
            score = row.get("val_epe_px", row["train_loss"])
            if score < best:
                best = score
                save_checkpoint(out / "model.pt", _model_payload(model, model_cfg, cfg, row))
            save_checkpoint(out / "last.pt", payload())
            write_text_atomic(out / "metrics.csv", _csv(history))
            tqdm.write(
                " ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items())
            )
        if stop:
            return out / "model.pt"
    if dd.main:
        kept = load_checkpoint(out / "model.pt")["metrics"]
        write_text_atomic(out / "card.md", model_card(cfg, model_cfg, history, kept, str(device)))
    if dd.world > 1:
        dist.barrier()
    return out / "model.pt"


def _model_payload(model: ETraMamba, model_cfg, cfg: TrainConfig, row: dict) -> dict:
    """What ``model.pt`` holds: the weights, both configs and the epoch's metrics."""
    return {
        "model": model.state_dict(),
        "model_config": model_cfg.model_dump(mode="json"),
        "train_config": cfg.model_dump(mode="json"),
        "metrics": dict(row),
    }


#: The one weight a fine-tune may widen: the correlation MLP's first layer, when shift correlations are added.
WIDENABLE = "corr_mlp.0.weight"


def _initial_weights(path: Path, model: ETraMamba) -> dict:
    """The weights of checkpoint ``path`` to start ``model`` from: the same parameters, name for name.

    Configs may differ in what has no weights (``resample``, ``iterations``, ``warmup``): a fine-tune
    may change how the model runs. This run may also add shift correlations after the checkpoint's
    (``extra_shifts``): their columns of :data:`WIDENABLE` start at zero, so the run starts from exactly
    the checkpoint's outputs and learns what the new inputs add. A stereo run may start from a mono+depth
    checkpoint with the same shift correlations (:func:`~etsim.train.transfer.stereo_from_mono`).
    """
    payload = load_checkpoint(path)
    weights = payload.get("model")
    if not isinstance(weights, dict):
        raise EtsimError(f"{path}: init_from holds no model weights")
    their_cfg = model_config_of(payload, str(path))
    theirs, ours_scales = their_cfg.shift_scales, model.cfg.shift_scales
    if their_cfg.mode != model.cfg.mode:
        if their_cfg.mode != "mono_depth" or theirs != ours_scales:
            raise EtsimError(
                f"{path}: init_from is a {their_cfg.mode} model with shift correlations {theirs}; a "
                f"{model.cfg.mode} run starts only from a mono_depth one with this run's {ours_scales}"
            )
        return stereo_from_mono(weights, model, str(path))
    if ours_scales[: len(theirs)] != theirs:
        raise EtsimError(
            f"{path}: init_from's shift correlations {theirs} are not the first of this run's {ours_scales}"
        )
    ours = model.state_dict()
    wrong = sorted(set(ours) ^ set(weights)) or [k for k in ours if ours[k].shape != weights[k].shape]
    if wrong == [WIDENABLE] and len(ours_scales) > len(theirs):
        weights = dict(weights)
        old = weights[WIDENABLE]
        added = old.new_zeros(old.shape[0], ours[WIDENABLE].shape[1] - old.shape[1])
        weights[WIDENABLE] = torch.cat([old, added], dim=1)
    elif wrong:
        raise EtsimError(
            f"{path}: init_from weights do not fit this run's model ({len(wrong)} tensors differ, "
            f"e.g. {wrong[0]}): it was trained with another model config"
        )
    return weights


def _changed_fields(saved: StrictModel, now: StrictModel) -> list[str]:
    """The fields in which two configs of one model class differ, in declaration order."""
    return [k for k in type(now).model_fields if getattr(saved, k) != getattr(now, k)]


#: What ``last.pt`` holds beside the model and its config (``payload()`` in :func:`train`).
_STATE_KEYS = ("train_config", "optimizer", "scheduler", "step", "history", "best_val_epe_px", "epoch_losses")


def _load_state(out: Path, cfg: TrainConfig) -> dict:
    """The training state of ``out/last.pt``, which must come from the same training config."""
    path = out / "last.pt"
    if not path.exists():
        raise EtsimError(f"{out}: nothing to resume (no last.pt)")
    state = load_checkpoint(path)
    missing = [k for k in _STATE_KEYS if k not in state]
    if missing:
        raise EtsimError(
            f"{path}: not a training state (no {', '.join(missing)}); a model.pt? a run's state is last.pt"
        )
    saved = validate(TrainConfig, state.get("train_config"), f"{path}: train_config")
    if saved != cfg:
        raise EtsimError(
            f"{path}: was trained with a different config (fields {', '.join(_changed_fields(saved, cfg))}); "
            "cannot resume"
        )
    return state


def _csv(history: list[dict]) -> str:
    """The metric history as CSV text, one row per epoch."""
    keys = list(dict.fromkeys(k for row in history for k in row))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys)
    writer.writeheader()
    writer.writerows(history)
    return buf.getvalue()
