"""The README's examples run as printed: the Gymnasium example (spaces, the oracle's bound, a blind agent's
drift) and the Python API example (a scene rendered and streamed through the pixel model)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _readme_blocks(intro_marker: str) -> tuple[str, str]:
    """An example's code and the output the README shows for it (the two fences after its intro)."""
    text = (ROOT / "README.md").read_text()
    intro = text.index(intro_marker)
    code, output = re.findall(r"```(?:python)?\n(.*?)```", text[intro:], flags=re.S)[:2]
    return code, output


def _run(code: str, tmp_path: Path) -> str:
    """Run ``code`` as a script from the repository root; its stdout."""
    script = tmp_path / "example.py"
    script.write_text(code)
    env = {**os.environ, "MUJOCO_GL": "egl", "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    run = subprocess.run(
        [sys.executable, str(script)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    return run.stdout


def test_the_readme_example_runs_and_prints_what_the_readme_shows(tmp_path):
    code, shown = _readme_blocks("`tests/test_readme_example.py` (so it stays")
    printed = _run(code, tmp_path)
    assert printed.splitlines()[0] == shown.splitlines()[0]  # the observation's keys and shapes
    rows = re.finditer(r"^(\w+): 60 steps, drift (\S+) %", printed, flags=re.M)
    drift = {m.group(1): float(m.group(2)) for m in rows}
    assert drift["oracle"] < 0.1  # exact features: the VO backend's own bound
    assert drift["fixed_pixels"] > 50  # an agent that sees no motion loses the path


def test_the_readme_api_example_runs_and_prints_what_the_readme_shows(tmp_path):
    code, shown = _readme_blocks("`tests/test_readme_example.py` runs it too")
    printed = _run(code, tmp_path).splitlines()
    shown_lines = shown.splitlines()
    assert printed[1] == shown_lines[1] == "(10, 260, 346) float32"  # SBT-Max of the default sensor
    pattern = r"(\d+) events, (\S+) ON, depth (\S+)-(\S+) m"
    got, want = re.fullmatch(pattern, printed[0]), re.fullmatch(pattern, shown_lines[0])
    assert got and want
    # the same seed gives the same events; another CPU's float rounding may move a few threshold crossings
    assert abs(int(got.group(1)) - int(want.group(1))) <= 0.01 * int(want.group(1))
    assert got.groups()[1:] == want.groups()[1:]  # ON share and the rendered depth range, as printed
