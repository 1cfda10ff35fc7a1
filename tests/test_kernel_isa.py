"""``etsim.setup_process()`` caps torch's and OpenCV's x86 kernels at AVX2; ``import etsim`` alone does not.

Each case runs in a fresh process: each library chooses its kernels once.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import subprocess
import sys

import pytest

from etsim import kernel_isa

pytestmark = pytest.mark.skipif(
    platform.machine().lower() not in ("x86_64", "amd64"), reason="the cap is for x86-64 kernels"
)

#: Prints torch's kernel choice and the capped variables as the process sees them ({setup}: how it starts).
PROBE = (
    "import json, os, warnings\n"
    "warnings.simplefilter('error')\n"
    "import etsim\n"
    "{setup}\n"
    "import torch, cv2\n"
    "print(json.dumps({{'cpu': torch.backends.cpu.get_cpu_capability(), 'ipp': cv2.ipp.getIppVersion(),"
    " 'env': {{k: os.environ.get(k) for k in {names!r}}}}}))\n"
)


def clean_env() -> dict[str, str]:
    """This process's environment without the capped variables or the opt-out (``import etsim`` set them)."""
    return {k: v for k, v in os.environ.items() if k not in kernel_isa.CAPS and k != kernel_isa.ENV}


def probe(setup: str = "etsim.setup_process()", **env: str) -> dict:
    """Run :data:`PROBE` in a new interpreter with ``env`` added (none of the capped variables set)."""
    code = PROBE.format(names=list(kernel_isa.CAPS), setup=setup)
    out = subprocess.run(
        [sys.executable, "-c", code], env=clean_env() | env, capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@functools.cache
def native() -> str:
    """torch's own choice on this CPU (one probe for every test that asks)."""
    return probe(**{kernel_isa.ENV: "1"})["cpu"]


def test_import_alone_changes_no_kernel_choice():
    seen = probe(setup="pass")
    assert seen["env"] == dict.fromkeys(kernel_isa.CAPS)
    assert seen["cpu"] == native()


def test_the_command_line_sets_the_process_up_before_parsing():
    code = (
        "import json, os, sys\n"
        "from etsim.cli.main import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        f"print(json.dumps({{k: os.environ.get(k) for k in {list(kernel_isa.CAPS)!r}}}), file=sys.stderr)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=clean_env(), capture_output=True, text=True)
    assert json.loads(out.stderr.strip().splitlines()[-1]) == kernel_isa.CAPS


def test_setup_caps_every_library_at_avx2():
    if native() == "DEFAULT":
        pytest.skip("this CPU has no AVX2")
    seen = probe()
    assert seen["cpu"] == "AVX2"
    assert "AVX2 (l9)" in seen["ipp"]  # IPP's AVX2 build, whatever this CPU has beyond it
    assert seen["env"] == kernel_isa.CAPS


def test_opt_out_and_a_users_own_setting_are_kept():
    opted = probe(**{kernel_isa.ENV: "1"})
    assert opted["env"] == dict.fromkeys(kernel_isa.CAPS)  # nothing set
    own = probe(ATEN_CPU_CAPABILITY="default")
    assert own["cpu"] == "DEFAULT"
    assert own["env"] == kernel_isa.CAPS | {"ATEN_CPU_CAPABILITY": "default"}


def test_torch_run_before_the_import_is_warned_about():
    if native() in ("AVX2", "DEFAULT"):
        pytest.skip("torch's own choice is AVX2 or less here, so nothing differs")
    code = "import torch\ntorch.ones(3).sum()\nimport etsim\netsim.setup_process()\n"
    out = subprocess.run(
        [sys.executable, "-W", "error", "-c", code], env=clean_env(), capture_output=True, text=True
    )
    assert out.returncode != 0
    assert "torch ran CPU kernels before `etsim.setup_process()`" in out.stderr


def test_opencv_run_before_the_import_is_warned_about():
    if "AVX-512" not in probe(**{kernel_isa.ENV: "1"})["ipp"]:
        pytest.skip("OpenCV's IPP chooses AVX2 or less here, so nothing differs")
    code = (
        "import cv2, numpy as np\n"
        "image = np.zeros((9, 9), np.float32)\n"
        "cv2.matchTemplate(image, image[:3, :3], cv2.TM_CCOEFF_NORMED)\n"
        "import etsim\n"
        "etsim.setup_process()\n"
    )
    out = subprocess.run(
        [sys.executable, "-W", "error", "-c", code], env=clean_env(), capture_output=True, text=True
    )
    assert out.returncode != 0
    assert "cv2 ran IPP kernels before `etsim.setup_process()` and chose AVX-512" in out.stderr
