"""The README's Gymnasium example runs as printed: the spaces, the oracle's bound, a blind agent's drift."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _readme_blocks() -> tuple[str, str]:
    """The example's code and the output the README shows for it (the two fences after its intro)."""
    text = (ROOT / "README.md").read_text()
    intro = text.index("`tests/test_readme_example.py` (so it stays true)")
    code, output = re.findall(r"```(?:python)?\n(.*?)```", text[intro:], flags=re.S)[:2]
    return code, output


def test_the_readme_example_runs_and_prints_what_the_readme_shows(tmp_path):
    code, shown = _readme_blocks()
    script = tmp_path / "example.py"
    script.write_text(code)
    env = {**os.environ, "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    run = subprocess.run(
        [sys.executable, str(script)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    printed = run.stdout.splitlines()
    assert printed[0] == shown.splitlines()[0]  # the observation's keys and shapes
    rows = re.finditer(r"^(\w+): 60 steps, drift (\S+) %", run.stdout, flags=re.M)
    drift = {m.group(1): float(m.group(2)) for m in rows}
    assert drift["oracle"] < 0.1  # exact features: the VO backend's own bound
    assert drift["fixed_pixels"] > 50  # an agent that sees no motion loses the path
