"""The wheel's package list covers every package in the source tree (etsim and the agents)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_is_listed():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    inits = [*(ROOT / "etsim").rglob("__init__.py"), *(ROOT / "agents").rglob("__init__.py")]
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in inits}
    assert found | {"etsim.bundled_scenes", "etsim.bundled_configs"} == listed
