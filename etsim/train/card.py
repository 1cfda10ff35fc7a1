"""The model card of a training run: how it was made (command, configs, data, machine) and what it reached."""

from __future__ import annotations

import os
import platform
import shlex
import sys
from pathlib import Path

import pydantic
import torch
import yaml

from etsim.data.manifest import MANIFEST, load_manifest
from etsim.data.scene_file import file_checksum
from etsim.models.config import ModelConfig
from etsim.models.etramamba import ETraMamba, count_parameters
from etsim.train.config import TrainConfig


def model_card(
    cfg: TrainConfig,
    model_cfg: ModelConfig,
    history: list[dict],
    best: dict,
    device: str,
    command: str | None = None,
) -> str:
    """Markdown: the command (default: this process's), data, configs, machine, time, validation metrics."""
    root = Path(cfg.dataset)
    manifest = load_manifest(root)
    last = history[-1]
    if command is None:
        argv = sys.argv[1:] if Path(sys.argv[0]).name == "etsim" else sys.argv
        command = ("etsim " if Path(sys.argv[0]).name == "etsim" else "") + shlex.join(argv)
    metrics = "\n".join(f"| {k} | {v:.4g} |" for k, v in best.items() if isinstance(v, float) and k != "lr")
    machine = f"{platform.machine()}, {os.cpu_count()} CPUs, torch {torch.__version__}, device {device}"
    return f"""# {Path(str(cfg.model)).stem}: E-TraMamba {model_cfg.mode}, {model_cfg.backbone} backbone

- **Command:** `{command}`
- **Data:** `{root}` ({manifest.get("name")}, split `{cfg.split}`, the last {cfg.val_scenes} scenes held
  out for validation; manifest SHA-256 `{file_checksum(root / MANIFEST)[:16]}`)
- **Parameters:** {count_parameters(ETraMamba(model_cfg)):,}
- **Training:** {last["epoch"]} epochs, {last["step"]} optimiser steps, {last["wall_s"] / 60:.1f} min wall
- **Machine:** {machine}
- **Kept weights:** epoch {best.get("epoch")} (the lowest validation 2D error)

Validation metrics of the kept epoch (the held-out scenes' whole sequences tracked through the
tracker's window schedule, every point, visible steps):

| metric | value |
|---|---|
{metrics}

Training config:

```yaml
{_block_yaml(cfg)}```

Model config:

```yaml
{_block_yaml(model_cfg)}```
"""


def _block_yaml(model: pydantic.BaseModel) -> str:
    """A config as block-style YAML, one key per line (for reading, not round trips)."""
    return yaml.safe_dump(model.model_dump(mode="json"), sort_keys=False, default_flow_style=False)
