"""Training recipes (``configs/recipes/*.yaml``): the stages of a shipped model, run in order, resumable.

A recipe lists training configs; stage ``i`` trains into ``OUT/<stage name>/`` and, from the second
stage on, starts from the model of the stage before (its config's ``init_from`` is replaced by
``OUT/<previous stage>/model.pt``). A stage whose folder holds ``model.pt`` and ``card.md`` (written
when a run ends) is finished and skipped; one with a ``last.pt`` only was stopped and resumes exactly.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pydantic
from tqdm import tqdm

from etsim.config import StrictModel, preset_names, read_yaml, validate
from etsim.errors import ConfigError, EtsimError
from etsim.resources import data_dir
from etsim.train.config import TrainConfig, load_train_config
from etsim.train.trainer import train

#: The default parent folder of a recipe's stage folders: each stage where ``etsim train --config``
#: puts it by default (``out/train/<config name>``), so stages run either way are found again.
DEFAULT_OUT = Path("out/train")


class Recipe(StrictModel):
    """A recipe file: the training configs of a model's stages, the first stage first."""

    stages: list[str] = pydantic.Field(
        min_length=1,
        description="training config presets or YAML paths; each stage after the first starts from the "
        "model of the one before",
    )


@dataclass(frozen=True)
class Stage:
    """One stage of a loaded recipe: its name (its folder under the recipe's output) and its config."""

    name: str
    config: TrainConfig


def recipe_path(ref: str | Path) -> Path:
    """``ref`` as a YAML path, or the file of a bundled recipe; an unknown name lists the bundled ones."""
    path = Path(ref)
    if path.suffix in (".yaml", ".yml"):
        return path
    path = data_dir("configs") / "recipes" / f"{ref}.yaml"
    if not path.is_file():
        names = ", ".join(preset_names("recipes"))
        raise ConfigError(f"recipe {str(ref)!r}: not a .yaml file nor a bundled recipe ({names})")
    return path


def load_recipe(ref: str | Path) -> tuple[Stage, ...]:
    """The stages of a recipe (a preset in ``configs/recipes/`` or a YAML path), every config validated.

    Errors name the recipe file and the stage field: an unknown or invalid stage config, two stages of
    one name (they would share a folder), a later stage without ``init_from``.
    """
    path = recipe_path(ref)
    recipe = validate(Recipe, read_yaml(path), str(path))
    stages: list[Stage] = []
    for i, stage_ref in enumerate(recipe.stages):
        where = f"{path}: stages.{i}"
        try:
            cfg = load_train_config(stage_ref)
        except ConfigError as err:
            raise ConfigError(f"{where}: {err}") from None
        name = Path(stage_ref).stem
        if any(s.name == name for s in stages):
            raise ConfigError(f"{where}: a second stage named {name!r} (each stage trains into OUT/<name>)")
        if stages and cfg.init_from is None:
            raise ConfigError(
                f"{where}: {stage_ref} has no init_from, so it would not start from stage {stages[-1].name!r}"
            )
        stages.append(Stage(name, cfg))
    return tuple(stages)


def stage_configs(stages: tuple[Stage, ...], out: str | os.PathLike) -> list[tuple[Path, TrainConfig]]:
    """Each stage's run folder under ``out`` and its config, ``init_from`` pointing at the stage before."""
    out = Path(out)
    runs: list[tuple[Path, TrainConfig]] = []
    for i, stage in enumerate(stages):
        cfg = stage.config
        if i:
            init = str(runs[-1][0] / "model.pt")
            cfg = validate(TrainConfig, {**cfg.model_dump(mode="json"), "init_from": init}, stage.name)
        runs.append((out / stage.name, cfg))
    return runs


def finished(run: Path, cfg: TrainConfig) -> bool:
    """Whether ``run`` holds the finished run of ``cfg``; a finished run of another config is an error."""
    if not ((run / "model.pt").is_file() and (run / "card.md").is_file()):
        return False
    saved = validate(TrainConfig, read_yaml(run / "config.yaml"), str(run / "config.yaml"))
    if saved != cfg:
        changed = [k for k in TrainConfig.model_fields if getattr(saved, k) != getattr(cfg, k)]
        raise EtsimError(
            f"{run}: holds a finished run of another config (fields {', '.join(changed)}); "
            "choose another --out or remove the folder"
        )
    return True


def run_recipe(ref: str | Path, out: str | os.PathLike = DEFAULT_OUT) -> Path:
    """Train every stage of recipe ``ref`` under ``out`` in order; returns the last stage's ``model.pt``.

    Finished stages are skipped, a stopped stage resumes from its ``last.pt``, so a rerun after a kill
    continues where the recipe stopped.
    """
    runs = stage_configs(load_recipe(ref), out)
    for i, (run, cfg) in enumerate(runs):
        label = f"stage {i + 1}/{len(runs)} {run.name}"
        if finished(run, cfg):
            tqdm.write(f"{label}: finished, skipped ({run / 'model.pt'})")
            continue
        resume = (run / "last.pt").is_file()
        tqdm.write(f"{label}: {'resuming' if resume else 'training'} in {run}")
        train(cfg, run, resume=resume)
    return runs[-1][0] / "model.pt"
