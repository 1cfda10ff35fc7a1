#!/usr/bin/env bash
# etsim's GPU check, for a GPU machine without network (Python 3.12 with PyTorch at python3): installs the
# wheels carried in .whl/ and, where the image lacks them, the EGL/OpenGL loaders carried in .gl/ (both
# made here by benchmarks/gpu_wheels.sh), runs the CUDA tests (those with a skip mark naming cuda), then
# benchmarks/gpu_check.py. stdout carries its JSON record alone (also written to results/gpu_check.json,
# or --json PATH); the rest goes to stderr. Takes at most ~8 minutes.
#
# Usage: bash benchmarks/gpu_check.sh [gpu_check.py options, e.g. --commit SHA --json PATH]
# Exit status: 2 when the environment is not ready, else gpu_check.py's (1: a figure not measured or a
# CUDA test failed).
set -uo pipefail
cd "$(dirname "$0")/.." || exit 2
log() { echo "gpu_check.sh: $*" >&2; }
export ETSIM_GPU_CHECK_COMMAND="bash benchmarks/gpu_check.sh${*:+ $*}"

site=/tmp/site
if compgen -G ".whl/*.whl" >/dev/null; then
    python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target "$site" \
        .whl/*.whl >&2 || { log "installing .whl/*.whl failed"; exit 2; }
else
    log "no .whl/*.whl (run benchmarks/gpu_wheels.sh where pip reaches PyPI and carry .whl)"
fi
export PYTHONPATH="$site:$PWD${PYTHONPATH:+:$PYTHONPATH}"

if ! ldconfig -p | grep -q 'libEGL\.so\.1 ' || ! ldconfig -p | grep -q 'libOpenGL\.so\.0 '; then
    if compgen -G ".gl/*.deb" >/dev/null; then
        for deb in .gl/*.deb; do dpkg -x "$deb" / || { log "unpacking $deb failed"; exit 2; }; done
        ldconfig
        log "unpacked the EGL/OpenGL loaders of .gl/"
    else
        log "no libEGL.so.1 or libOpenGL.so.0 and no .gl/*.deb: EGL rendering will fail"
    fi
fi
vendor=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
if [ -f "$vendor" ] && [ -z "${__EGL_VENDOR_LIBRARY_FILENAMES:-}" ]; then
    export __EGL_VENDOR_LIBRARY_FILENAMES="$vendor"
fi
export MUJOCO_GL=egl PYTHONUNBUFFERED=1

missing=$(python3 -c '
import importlib.util
names = "torch numpy scipy numba cv2 mujoco OpenGL gymnasium trimesh h5py hdf5plugin pydantic yaml tqdm"
print(" ".join(n for n in names.split() if importlib.util.find_spec(n) is None))
')
if [ -n "$missing" ]; then
    log "missing Python modules: $missing (add their wheels to benchmarks/gpu_wheels.sh)"
    exit 2
fi

junit=/tmp/etsim_cuda_tests.xml
rm -f "$junit"
if python3 -c 'import pytest' 2>/dev/null; then
    # The CUDA tests: test functions with a decorator that names cuda (a skip mark without a CUDA device).
    mapfile -t ids < <(python3 -c '
import ast, pathlib
for path in sorted(pathlib.Path("tests").glob("test_*.py")):
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
            if any("cuda" in ast.unparse(d) for d in node.decorator_list):
                print(f"{path}::{node.name}")
')
    log "CUDA tests: ${ids[*]}"
    timeout 240 python3 -m pytest -q -p no:cacheprovider --junitxml="$junit" "${ids[@]}" >&2
    log "CUDA tests: pytest exit status $?"
else
    log "no pytest in the image: the CUDA tests do not run"
fi
tests=()
[ -f "$junit" ] && tests=(--tests-junit "$junit")
# No part starts past 420 s from here on (the last, ~1 min, then ends within the 8 minutes); an explicit
# --budget-s in "$@" comes later and wins.
python3 benchmarks/gpu_check.py --budget-s $((420 - SECONDS)) "${tests[@]}" "$@"
