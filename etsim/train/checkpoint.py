"""Checkpoints: a state dict plus the config that built it, written atomically, read with weights_only=True.

Two kinds share one format tag: a training state (model, optimizer, scheduler, counters, metric history;
``last.pt``) that resumes a run exactly, and a model file (weights, model config and a summary; what
``checkpoints/`` ships and what the tracker loads). Both hold only tensors and plain Python values.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import torch

from etsim.config import validate
from etsim.errors import EtsimError
from etsim.files import atomic_path
from etsim.models.config import ModelConfig
from etsim.models.etramamba import ETraMamba

#: The ``format`` entry of every checkpoint this version writes.
CHECKPOINT_FORMAT = "etsim-checkpoint/1"


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any]) -> Path:
    """Write ``payload`` (plus the format tag) to ``path`` atomically: a kill never leaves half a file."""
    path = Path(path)
    with atomic_path(path) as tmp:
        torch.save({"format": CHECKPOINT_FORMAT, **payload}, tmp)
    return path


def load_checkpoint(path: str | os.PathLike, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """The checkpoint at ``path``, loaded with ``weights_only=True``; a clear error if it is not one."""
    path = Path(path)
    if not path.is_file():
        raise EtsimError(f"{path}: no such checkpoint")
    try:
        with warnings.catch_warnings():  # torch warns about pickle protocols of files that are no checkpoint
            warnings.simplefilter("ignore", UserWarning)
            payload = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # torch raises pickle, zip and runtime errors for damaged files
        raise EtsimError(f"{path}: not a readable checkpoint ({_load_error(err)})") from None
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise EtsimError(f"{path}: format {found!r}, expected {CHECKPOINT_FORMAT!r}")
    for key in ("model", "model_config"):
        if key not in payload:
            raise EtsimError(f"{path}: checkpoint has no {key!r}")
    return payload


def _load_error(err: Exception) -> str:
    """What torch found wrong with a file, without its advice to load it unsafely (``weights_only=False``).

    A pickle of other objects than tensors and plain values may run code on loading: a checkpoint that
    needs that is refused, never worked around.
    """
    lines = [line.strip() for line in str(err).splitlines()]
    reasons = [line for line in lines if line and "weights_only" not in line and "Weights only" not in line]
    if len(reasons) == len([line for line in lines if line]):  # torch gave no advice: its message as is
        return f"{type(err).__name__}: {err}"
    # what is left of its advice: allowlisting the refused class (as unsafe for a file of unknown origin)
    reasons = [r.removeprefix("WeightsUnpickler error:").split(" Please use ")[0].strip() for r in reasons]
    found = " ".join(reasons)
    found = found or "an object that is no tensor or plain value"
    return f"torch's loader of tensors and plain values refused it: {found}"


def model_config_of(payload: dict[str, Any], source: str) -> ModelConfig:
    """The validated model config stored in a checkpoint."""
    return validate(ModelConfig, payload["model_config"], f"{source}: model_config")


def load_model(
    path: str | os.PathLike, device: str | torch.device = "cpu"
) -> tuple[ETraMamba, dict[str, Any]]:
    """The model of a checkpoint in eval mode on ``device``, and the checkpoint's other entries."""
    payload = load_checkpoint(path)
    model = ETraMamba(model_config_of(payload, str(path)))
    try:
        model.load_state_dict(payload["model"])
    except RuntimeError as err:
        raise EtsimError(f"{path}: weights do not fit the stored model config ({err})") from None
    model.to(device).eval()
    return model, {k: v for k, v in payload.items() if k != "model"}
