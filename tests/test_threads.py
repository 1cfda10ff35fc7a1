"""``etsim.threads``: torch's thread count survives numba's OpenMP layer starting once both are set."""

from __future__ import annotations

import subprocess
import sys

import numba
import pytest

from etsim.errors import EtsimError
from etsim.threads import set_cpu_threads

#: Run in a fresh process (numba's layer starts once per process): set threads, step the pixel model
#: twice (its second step is the first parallel region on numba's pool), print torch's and numba's
#: thread counts and the layer numba started.
PROBE = """
import sys
import numpy as np
import torch
from etsim.events.config import load_event_config
from etsim.events.pixel_model import EventSimulator
from etsim.threads import set_cpu_threads
if sys.argv[1] == "both":
    set_cpu_threads(1)
else:
    torch.set_num_threads(1)
torch.get_num_threads()  # torch's pool read before numba's layer starts, as an agent's model reads it
sim = EventSimulator(64, 64, load_event_config("default"), seed=0)
for i in range(2):
    sim.step(np.full((64, 64), 0.5 + 0.1 * i, np.float32), 0.001 * i)
import numba
print(torch.get_num_threads(), numba.get_num_threads(), numba.threading_layer())
"""


def _after_the_pixel_model(mode: str) -> tuple[int, int, str]:
    """(torch's threads, numba's threads, numba's layer) after the probe with ``mode`` "both" or "torch"."""
    done = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True, check=True)
    torch_threads, numba_threads, layer = done.stdout.split()[-3:]
    return int(torch_threads), int(numba_threads), layer


def test_one_thread_holds_through_the_pixel_model_only_when_numba_is_set_too():
    assert _after_the_pixel_model("both")[:2] == (1, 1)
    threads, _, layer = _after_the_pixel_model("torch")
    if layer != "omp" or numba.config.NUMBA_NUM_THREADS == 1:
        pytest.skip(f"numba's {layer} layer with {numba.config.NUMBA_NUM_THREADS} threads resets nothing")
    assert threads == numba.config.NUMBA_NUM_THREADS  # torch's count alone does not hold: why both are set


def test_a_count_above_numba_pool_is_the_pool_for_both(monkeypatch):
    calls = {}
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 2)
    monkeypatch.setattr(numba, "set_num_threads", lambda k: calls.setdefault("numba", k))
    monkeypatch.setattr("torch.set_num_threads", lambda k: calls.setdefault("torch", k))
    assert set_cpu_threads(16) == 2 and calls == {"numba": 2, "torch": 2}


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_a_bad_count_is_an_error_naming_it(bad):
    with pytest.raises(EtsimError, match="threads must be a positive integer"):
        set_cpu_threads(bad)
