"""Each resumable writer, SIGKILLed at file operations all through its run, resumes to the same file.

``kill_driver.py`` runs each job once cleanly, then for each kill point kills a run just before that
file operation (mid-chunk, inside a checkpoint, inside the final merge) and resumes it in a fresh
process. Each resumed output must hold the same values, dataset by dataset and attribute by attribute,
as the clean run's, and nothing may be left beside it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

DRIVER = Path(__file__).with_name("kill_driver.py")


def _scan(writer: str, work: Path, n_points: int) -> dict:
    out = subprocess.run(
        [sys.executable, str(DRIVER), writer, str(work), str(n_points)],
        capture_output=True,
        text=True,
        timeout=900,
        check=True,
    )
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.parametrize(("writer", "n_points"), [("events", 40), ("frames", 20), ("simulate", 16)])
def test_a_kill_at_any_file_operation_resumes_to_the_same_values(tmp_path, writer, n_points):
    report = _scan(writer, tmp_path, n_points)
    assert len(report["kills"]) == n_points and report["ops"] > 2 * n_points
    for kill in report["kills"]:
        assert kill["killed"], kill["at"]
        assert kill["resumed"] == 0, kill["at"]
        assert kill["digests"] == report["clean"], kill["at"]
        assert kill["leftovers"] == [], kill["at"]
    # most kills come after a checkpoint, so these resumes continued from one rather than starting over
    resumed = [k["at"] for k in report["kills"] if k["checkpoints_found"]]
    assert len(resumed) >= n_points // 2
