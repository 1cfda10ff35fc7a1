"""Defaults the parsers show, held here so that building the parser imports no heavy module.

Each equals the constant of the module that uses it (``tests/test_cli_errors.py`` checks that they agree).
"""

from __future__ import annotations

from pathlib import Path

#: :data:`etsim.scene.library.DEFAULT_SCENE`.
DEFAULT_SCENE = "office"
#: :data:`agents.AGENT_NAMES`.
AGENT_NAMES = ("etramamba", "klt", "oracle")
#: :data:`etsim.envs.evaluation.IMAGE_RATE_HZ`.
IMAGE_RATE_HZ = 15.0
#: :data:`etsim.train.recipe.DEFAULT_OUT`: where training runs go.
TRAIN_OUT = Path("out/train")
