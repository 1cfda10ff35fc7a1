#!/usr/bin/env bash
# Downloads what benchmarks/gpu_check.sh installs on a GPU machine that has no network: the wheels
# (cp312, manylinux x86-64) of the project's dependencies that the GPU image lacks, into .whl/, and
# the EGL/OpenGL loader packages (Debian amd64) into .gl/. Both folders are git-ignored; the run tool
# carries them (".whl", ".gl"), and with the repository they must stay under its 64 MiB.
#
# The GPU image ('cuda': Python 3.12, PyTorch 2.11+cu130) already holds numpy, scipy, numba, llvmlite,
# opencv-python-headless, h5py, pyyaml, tqdm, cloudpickle, pytest and hypothesis, so they are not
# carried: a carried copy would shadow the image's build (PYTHONPATH comes first). Left out on purpose:
#   rerun-sdk (~70 MB): only etsim.viz.recording imports it, and the check does not;
#   mujoco-studio, mujoco-studio-wasm, websockets: `import mujoco` does not load the studio viewer.
# The versions are those the project's tests pass with.
#
# Usage: bash benchmarks/gpu_wheels.sh   (in the repository root; prints the folders' sizes)
set -euo pipefail
cd "$(dirname "$0")/.."

WHEELS=(
    mujoco==4.2.0
    mujoco-core==4.2.0
    glfw==2.11.1
    pyopengl==4.0.0
    gymnasium==1.4.0
    farama-notifications==0.0.6
    trimesh==5.2.5
    hdf5plugin==7.1.0
    pydantic==2.14.4
    pydantic-core==2.50.5
    annotated-types==0.8.0
    typing-inspection==0.4.5
    typing-extensions==4.16.0
)
GL_DEBS=(libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2)

mkdir -p .whl
for spec in "${WHEELS[@]}"; do
    python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
        --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
        --platform manylinux2014_x86_64 --platform manylinux1_x86_64 -d .whl "$spec"
done

# hdf5plugin's wheel (46 MB) holds a dozen filters; etsim writes and reads Blosc alone (etsim.events.events_file,
# etsim.render.frames_file, etsim.data.scene_file), so the wheel is repacked with that filter only (3 MB):
# its other plugins dropped, its build config listing blosc alone (so import registers no missing filter),
# RECORD rewritten. Repacking an already repacked wheel gives the same wheel.
python3 - <<'PY'
import base64
import hashlib
import pathlib
import re
import zipfile

src = next(pathlib.Path(".whl").glob("hdf5plugin-*.whl"))
keep = "hdf5plugin/plugins/libh5blosc.so"
tmp = src.with_name(src.name + ".tmp")
with zipfile.ZipFile(src) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
    record = next(n for n in zin.namelist() if n.endswith(".dist-info/RECORD"))
    if keep not in zin.namelist():
        raise SystemExit(f"{src}: no {keep}")
    rows = []
    for info in zin.infolist():
        name = info.filename
        if name == record or (name.startswith("hdf5plugin/plugins/") and name != keep):
            continue
        data = zin.read(name)
        if name == "hdf5plugin/_config.py":
            data, n = re.subn(rb"'embedded_filters': \([^)]*\)", b"'embedded_filters': ('blosc',)", data)
            if n != 1:
                raise SystemExit(f"{src}: {name} names no embedded_filters")
        zout.writestr(info, data)
        digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
        rows.append(f"{name},sha256={digest},{len(data)}")
    zout.writestr(record, "\n".join([*rows, f"{record},,"]) + "\n")
tmp.replace(src)
PY

mkdir -p .gl /tmp/etsim-apt-amd64/partial
apt_opts=(-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=/tmp/etsim-apt-amd64)
apt-get "${apt_opts[@]}" -qq update
(cd .gl && apt-get "${apt_opts[@]}" -qq download "${GL_DEBS[@]}")

du -sh .whl .gl
echo "with the tracked files: $(( ($(git ls-files -z | xargs -0 cat | wc -c) + $(cat .whl/* .gl/* | wc -c)) / 1048576 )) MiB (limit 64)"
