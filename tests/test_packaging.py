"""The wheel's package list covers every package in the source tree (etsim, the agents, the bundled data)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_is_listed():
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    inits = [*(ROOT / "etsim").rglob("__init__.py"), *(ROOT / "agents").rglob("__init__.py")]
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in inits}
    # every configs/ subfolder is a data package of its own (else setuptools warns at each install)
    configs = {f"etsim.bundled_configs.{d.name}" for d in (ROOT / "configs").iterdir() if d.is_dir()}
    assert found | {"etsim.bundled_scenes", "etsim.bundled_configs"} | configs == listed
    assert set(setuptools["package-data"]) == configs | {"etsim.bundled_scenes"}
