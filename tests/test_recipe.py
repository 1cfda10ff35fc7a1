"""Training recipes: stages in order, each from the one before, skipped when finished, resumed if stopped."""

from __future__ import annotations

import itertools
import shutil
from pathlib import Path

import pytest
import torch
import yaml
from conftest import TINY_MODEL

import etsim.train.recipe as recipe_mod
from etsim.cli.main import main
from etsim.config import preset_names, validate
from etsim.errors import ConfigError, EtsimError
from etsim.models.config import ModelConfig, load_model_config
from etsim.train.checkpoint import load_checkpoint
from etsim.train.config import TrainConfig, load_train_config
from etsim.train.recipe import load_recipe, run_recipe
from etsim.train.trainer import train

ROOT = Path(__file__).resolve().parents[1]

TINY_MONO_MODEL = {**TINY_MODEL, "mode": "mono_depth"}


def _write_recipe(folder, dataset) -> str:
    """Two tiny stages on the ``ci`` dataset: ``stage_a`` from scratch, ``stage_b`` from it."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tiny.yaml").write_text(yaml.safe_dump(TINY_MONO_MODEL))
    common = {"model": str(folder / "tiny.yaml"), "dataset": str(dataset), "val_scenes": 0, "batch_size": 2}
    common |= {"points": 4, "checkpoint_every": 1, "seed": 3}
    (folder / "stage_a.yaml").write_text(yaml.safe_dump({**common, "epochs": 1, "lr": 1e-3}))
    # its own init_from names a file that does not exist: the recipe points it at stage_a's model
    stage_b = {**common, "epochs": 1, "lr": 5e-4, "init_from": str(folder / "nowhere" / "model.pt")}
    (folder / "stage_b.yaml").write_text(yaml.safe_dump(stage_b))
    stages = [str(folder / "stage_a.yaml"), str(folder / "stage_b.yaml")]
    (folder / "recipe.yaml").write_text(yaml.safe_dump({"stages": stages}))
    return str(folder / "recipe.yaml")


def _weights(path) -> dict[str, torch.Tensor]:
    return load_checkpoint(path)["model"]


def _equal(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


@pytest.fixture(scope="module")
def finished(ci_dataset, tmp_path_factory):
    """The tiny recipe run once to its end: (recipe file, output folder)."""
    root = tmp_path_factory.mktemp("recipe")
    recipe = _write_recipe(root / "cfg", ci_dataset)
    assert run_recipe(recipe, root / "out") == root / "out" / "stage_b" / "model.pt"
    return recipe, root / "out"


def test_a_recipe_trains_each_stage_from_the_model_of_the_one_before(finished, tmp_path):
    recipe, out = finished
    for stage in ("stage_a", "stage_b"):
        assert {"model.pt", "card.md", "last.pt", "config.yaml"} <= {p.name for p in (out / stage).iterdir()}
    first = out / "stage_a" / "model.pt"
    saved = yaml.safe_load((out / "stage_b" / "config.yaml").read_text())
    assert saved["init_from"] == str(first) and saved["lr"] == 5e-4
    # the same stage trained on its own from stage_a's model ends at the same weights, bit for bit
    alone = load_train_config(recipe.replace("recipe.yaml", "stage_b.yaml"))
    train(alone.model_copy(update={"init_from": str(first)}), tmp_path / "alone")
    assert _equal(_weights(tmp_path / "alone" / "last.pt"), _weights(out / "stage_b" / "last.pt"))
    assert not _equal(_weights(first), _weights(out / "stage_b" / "model.pt"))  # stage_b did train


def test_a_rerun_skips_every_finished_stage(finished, monkeypatch, capsys):
    recipe, out = finished
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def no_training(*args, **kwargs):
        raise AssertionError("a finished stage was trained again")

    monkeypatch.setattr(recipe_mod, "train", no_training)
    main(["train", "--recipe", recipe, "--out", str(out)])
    log = capsys.readouterr()
    assert "stage 1/2 stage_a: finished, skipped" in log.out and "stage 2/2 stage_b: finished" in log.out
    assert f"model: {out / 'stage_b' / 'model.pt'}" in log.out
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_a_stage_killed_midway_resumes_to_the_uninterrupted_weights(finished, monkeypatch, tmp_path):
    recipe, done = finished
    out = tmp_path / "out"
    shutil.copytree(done / "stage_a", out / "stage_a")  # a finished first stage, found by its files
    real_train, calls = recipe_mod.train, []

    def killed(cfg, run, *, resume=False):
        calls.append((run.name, resume))
        real_train(cfg, run, resume=resume, stop_after=2)
        raise KeyboardInterrupt  # the process dies after 2 optimiser steps of stage_b

    monkeypatch.setattr(recipe_mod, "train", killed)
    with pytest.raises(KeyboardInterrupt):
        run_recipe(recipe, out)
    assert (out / "stage_b" / "last.pt").is_file() and not (out / "stage_b" / "card.md").exists()
    assert load_checkpoint(out / "stage_b" / "last.pt")["step"] == 2

    def spy(cfg, run, *, resume=False):
        calls.append((run.name, resume))
        return real_train(cfg, run, resume=resume)

    monkeypatch.setattr(recipe_mod, "train", spy)
    run_recipe(recipe, out)
    assert calls == [("stage_b", False), ("stage_b", True)]  # stage_a skipped both times
    assert _equal(_weights(out / "stage_b" / "last.pt"), _weights(done / "stage_b" / "last.pt"))
    assert (out / "stage_b" / "card.md").is_file()


def test_a_finished_stage_of_another_config_is_refused(finished, tmp_path):
    recipe, done = finished
    out = tmp_path / "out"
    shutil.copytree(done / "stage_a", out / "stage_a")
    text = (out / "stage_a" / "config.yaml").read_text()
    (out / "stage_a" / "config.yaml").write_text(text.replace("epochs: 1\n", "epochs: 3\n"))
    with pytest.raises(EtsimError, match=r"stage_a: holds a finished run of another config \(fields epochs"):
        run_recipe(recipe, out)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"stages": ["stage_a.yaml", "no_such_stage"]}, r"yaml: stages\.1: train config 'no_such_stage"),
        ({"stages": ["bad_field.yaml"]}, r"recipe\.yaml: stages\.0: .*bad_field\.yaml: epochs: .*greater"),
        ({"stages": []}, r"recipe\.yaml: stages: List should have at least 1 item"),
        ({"stages": ["stage_a.yaml"], "stage": 1}, r"recipe\.yaml: stage: unknown key 'stage'"),
        ({"stages": ["stage_a.yaml", "stage_a.yaml"]}, r"stages\.1: a second stage named 'stage_a'"),
        ({"stages": ["stage_a.yaml", "stage_a2.yaml"]}, r"stages\.1: .*stage_a2\.yaml has no init_from"),
    ],
    ids=["unknown-stage", "bad-field", "no-stage", "unknown-key", "twice", "no-init-from"],
)
def test_a_bad_recipe_names_its_file_and_field(tmp_path, change, message):
    (tmp_path / "stage_a.yaml").write_text(yaml.safe_dump({"dataset": "d", "epochs": 1}))
    (tmp_path / "stage_a2.yaml").write_text(yaml.safe_dump({"dataset": "d", "epochs": 2}))
    (tmp_path / "bad_field.yaml").write_text(yaml.safe_dump({"dataset": "d", "epochs": 0}))
    stages = [str(tmp_path / s) if s.endswith(".yaml") else s for s in change["stages"]]
    (tmp_path / "recipe.yaml").write_text(yaml.safe_dump({**change, "stages": stages}))
    with pytest.raises(ConfigError, match=message):
        load_recipe(tmp_path / "recipe.yaml")


def test_an_unknown_recipe_and_resume_with_a_recipe_are_cli_errors(capsys):
    assert main(["train", "--recipe", "no_such_recipe"]) == 2
    err = capsys.readouterr().err
    assert "recipe 'no_such_recipe': not a .yaml file nor a bundled recipe (small_mono" in err
    assert main(["train", "--recipe", "small_mono", "--resume"]) == 2
    assert "--resume applies to --config" in capsys.readouterr().err


@pytest.mark.parametrize("name", preset_names("recipes"))
def test_the_shipped_recipes_chain_the_default_run_folders(name):
    """Every stage exists and validates; each stage's own init_from is where ``etsim train --config`` puts
    the stage before by default, so the stages also chain when run one by one."""
    stages = load_recipe(name)
    assert stages and all(s.name in preset_names("train") for s in stages)
    for before, stage in itertools.pairwise(stages):
        assert stage.config.init_from == f"out/train/{before.name}/model.pt"


@pytest.mark.parametrize("name", preset_names("recipes"))
def test_a_shipped_recipe_ends_in_the_config_its_shipped_model_was_trained_with(name):
    """The shipped model.pt stores its training and model configs: the recipe's last stage gives both
    (all but init_from, which names where the stage before lay when it ran)."""
    last = load_recipe(name)[-1].config
    path = ROOT / "checkpoints" / name / "model.pt"
    payload = load_checkpoint(path)
    # fields added since the run validate to their defaults, which are the behaviour it had
    stored = validate(TrainConfig, payload["train_config"], str(path))
    assert stored.model_copy(update={"init_from": None}) == last.model_copy(update={"init_from": None})
    keys = ("warmup", "resample", "iterations")
    overrides = {k: getattr(last, k) for k in keys if getattr(last, k) is not None}
    model_cfg = load_model_config(last.model).model_copy(update=overrides)
    assert validate(ModelConfig, payload["model_config"], str(path)) == model_cfg
