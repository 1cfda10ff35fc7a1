"""EvdDataset, collate and extract_patches against hand-built data and analytic values."""

from __future__ import annotations

import hashlib
import json
import pickle

import numba
import numpy as np
import pytest
import torch

import etsim.data.patches as patches_module
from etsim.data.patches import extract_patches
from etsim.data.scene_file import SequenceData, write_scene_file
from etsim.data.torch_dataset import EvdDataset, collate
from etsim.errors import EtsimError
from etsim.events.events_file import EventFileWriter
from etsim.events.representations import represent
from etsim.events.types import make_events

H, W = 12, 16
STEP_US = 10_000


def _events(seed: int, n: int, t_max: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.sort(rng.integers(0, t_max, n))
    return make_events(rng.integers(0, W, n), rng.integers(0, H, n), t, rng.random(n) < 0.5)


def _write_events(path, events: np.ndarray, duration_us: int):
    w = EventFileWriter(path, width=W, height=H, attrs={"config": "{}", "seed": 0}, job="test")
    w.append(events, t_until_us=duration_us)
    return w.close(duration_us)


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _sequence(seed: int, T: int, N: int, first_step: int, stereo: bool) -> SequenceData:
    rng = np.random.default_rng(seed)
    extrinsics = np.tile(np.eye(4), (T, 1, 1))
    for k in range(T):
        extrinsics[k, :3, :3] = _rot_z(0.1 * k + 0.3)
        extrinsics[k, :3, 3] = (0.1 * k, -0.2, 1.5 + 0.05 * k)
    K = np.array([[20.0, 0, (W - 1) / 2], [0, 20.0, (H - 1) / 2], [0, 0, 1]])
    depths = rng.uniform(0.1, 80.0, (T, H, W)).astype(np.float32)
    depths[:, 0, 0], depths[:, 0, 1], depths[:, 0, 2] = 0.5, 50.9, 25.45  # -> 0, 1, 0.5
    arrays = {
        "trajs_2d": rng.uniform(0, W - 1, (T, N, 2)),
        "trajs_3d": rng.normal(size=(T, N, 3)),
        "visibs": rng.random((T, N)) < 0.7,
        "intrinsics": np.tile(K, (T, 1, 1)),
        "extrinsics": extrinsics,
        "timestamps": (first_step + np.arange(T)) * STEP_US * 1e-6,
        "depths": depths,
        "ref_gray": rng.random((H, W)).astype(np.float32),
        "point_depth": rng.uniform(1, 5, (T, N)).astype(np.float32),
        "body_ids": np.arange(N, dtype=np.int32),
    }
    if stereo:
        arrays["disparity"] = rng.uniform(0, 5, (T, N)).astype(np.float32)
    return SequenceData(start=first_step, arrays=arrays)


def _sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory):
    """Stereo scene ``a`` (train: T=4 N=3 and T=3 N=2) and mono scene ``b`` (val: T=4 N=3)."""
    root = tmp_path_factory.mktemp("evd")
    duration = 8 * STEP_US
    # Known events of scene a's left camera: step 1 = [10000, 20000) us, step 2 = [20000, 30000) us.
    known = make_events(
        np.array([3, 5, 7]), np.array([4, 6, 2]), np.array([12_500, 20_000, 29_999]), [1, 0, 1]
    )
    noise = _events(1, 400, duration)
    noise = noise[~np.isin(noise["x"] * 100 + noise["y"], known["x"] * 100 + known["y"])]
    left = np.sort(np.concatenate([noise, known]), order="t", kind="stable")
    truth = {
        "a": {"left": left, "right": _events(2, 300, duration)},
        "b": {"left": _events(3, 300, duration)},
    }
    scenes, sequences = {}, []
    for name, stereo, split, shapes in (
        ("a", True, "train", [(4, 3), (3, 2)]),
        ("b", False, "val", [(4, 3)]),
    ):
        cams = ["left", "right"] if stereo else ["left"]
        files = [_write_events(root / f"ev_{name}_{c}.h5", truth[name][c], duration) for c in cams]
        seqs = [_sequence(10 * i + len(name), T, N, 1, stereo) for i, (T, N) in enumerate(shapes)]
        attrs = dict(scene=name, split=split, kind="test", scene_seed=0, stereo=stereo, tracking_rate=100.0)
        path = write_scene_file(root / "scenes" / f"{name}.h5", files, seqs, attrs, 0.1 if stereo else None)
        checksum = _sha256(path)
        rel = f"scenes/{name}.h5"
        scenes[name] = {
            "file": rel,
            "split": split,
            "checksum": checksum,
            "stereo": stereo,
            "n_sequences": len(seqs),
        }
        for k, seq in enumerate(seqs):
            sequences.append(
                {
                    "id": f"{name}/{k:04d}",
                    "scene": name,
                    "split": split,
                    "start": 1,
                    "length": seq.length,
                    "n_points": seq.n_points,
                    "file": rel,
                    "checksum": checksum,
                }
            )
        truth[name]["sequences"] = seqs
    scenes["c"] = {"file": "scenes/c.h5", "split": "test", "checksum": "0" * 64, "stereo": False}
    manifest = {"format": "etsim-evd/1", "name": "t", "config": {}, "code_version": "0", "scenes": scenes}
    (root / "manifest.json").write_text(json.dumps({**manifest, "sequences": sequences}))
    return root, truth


def _window(events: np.ndarray, t0: int, t1: int) -> np.ndarray:
    return events[(events["t"] >= t0) & (events["t"] < t1)]


@pytest.mark.parametrize("representation", ["sbt_max", "count", "voxel"])
def test_events_match_represent_per_window(dataset_dir, representation):
    root, truth = dataset_dir
    item = EvdDataset(root, "train", representation=representation, bins=5)[0]
    assert item["id"] == "a/0000"
    assert item["events"].shape == (4, 10, H, W) and item["events"].dtype == torch.float32
    # timestamps 0.01 .. 0.04 s: the windows are [0, 10000), [10000, 20000), ... (step 0 extends backwards)
    for k in range(4):
        t0, t1 = k * STEP_US, (k + 1) * STEP_US
        for key, cam in (("events", "left"), ("events_right", "right")):
            expected = represent(representation, _window(truth["a"][cam], t0, t1), t0, t1, H, W, 5)
            np.testing.assert_array_equal(item[key][k].numpy(), expected)


def test_known_events_land_in_their_step_bin_and_channel(dataset_dir):
    root, _ = dataset_dir
    ev = EvdDataset(root, "train")[0]["events"]
    # t=12500 ON at (3,4): step 1, rel 0.25 -> bin 1, channel 2*1+1, sbt value 0.25
    assert ev[1, 3, 4, 3] == pytest.approx(0.25)
    # t=29999 ON at (7,2): step 2, rel 0.9999 -> bin 4, channel 9
    assert ev[2, 9, 2, 7] == pytest.approx(0.9999)
    counts = EvdDataset(root, "train", representation="count")[0]["events"]
    assert counts[2, 0, 6, 5] >= 1  # t=20000 OFF at (5,6): on step 2's opening edge, bin 0 of step 2
    # bins=2: t=12500 is in the first half of step 1 -> channel 2*0+1
    assert EvdDataset(root, "train", bins=2)[0]["events"][1, 1, 4, 3] == pytest.approx(0.25)


def test_geometry_depth_and_stereo_fields(dataset_dir):
    root, truth = dataset_dir
    item = EvdDataset(root, "train")[0]
    seq = truth["a"]["sequences"][0].arrays
    d = item["depth"]
    assert d.shape == (4, 1, H, W)
    np.testing.assert_allclose(d[:, 0, 0, :3].numpy(), np.tile([0.0, 1.0, 0.5], (4, 1)), atol=1e-6)
    assert float(d.min()) >= 0 and float(d.max()) <= 1
    np.testing.assert_allclose(
        d[1, 0, 5, 7], (min(max(seq["depths"][1, 5, 7], 0.9), 50) - 0.9) / 49.1, rtol=1e-6
    )
    cam = np.empty((4, 3, 3))
    for k in range(4):
        for n in range(3):
            cam[k, n] = (seq["extrinsics"][k] @ np.append(seq["trajs_3d"][k, n], 1.0))[:3]
    np.testing.assert_allclose(item["trajs_3d_cam"].numpy(), cam, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(item["trajs_2d"].numpy(), seq["trajs_2d"], rtol=1e-6)
    np.testing.assert_array_equal(item["visibs"].numpy(), seq["visibs"])
    np.testing.assert_array_equal(item["ref_gray"].numpy(), seq["ref_gray"][None])
    np.testing.assert_array_equal(item["timestamps"].numpy(), seq["timestamps"])
    assert item["intrinsics"].shape == (4, 3, 3) and item["extrinsics"].shape == (4, 4, 4)
    np.testing.assert_array_equal(item["disparity"].numpy(), seq["disparity"])
    assert item["baseline"].shape == () and float(item["baseline"]) == pytest.approx(0.1)
    left_only = EvdDataset(root, "train", cameras="left")[0]
    assert not {"events_right", "disparity", "baseline"} & set(left_only)
    mono = EvdDataset(root, "val")[0]
    assert mono["id"] == "b/0000" and "events_right" not in mono


def test_collate_pads_steps_and_points(dataset_dir):
    root, _ = dataset_dir
    ds = EvdDataset(root, "train")
    assert len(ds) == 2 and ds.ids == ["a/0000", "a/0001"]
    a, b = ds[0], ds[1]  # T=4 N=3, T=3 N=2
    batch = collate([a, b])
    assert batch["id"] == ["a/0000", "a/0001"]
    assert batch["events"].shape == (2, 4, 10, H, W) and batch["trajs_2d"].shape == (2, 4, 3, 2)
    np.testing.assert_array_equal(batch["step_valid"].numpy(), [[1, 1, 1, 1], [1, 1, 1, 0]])
    np.testing.assert_array_equal(batch["valid"].numpy(), [[1, 1, 1], [1, 1, 0]])
    assert torch.equal(batch["trajs_2d"][1, :3, :2], b["trajs_2d"])
    assert torch.equal(batch["extrinsics"][1, 3], b["extrinsics"][2])  # edge padding keeps poses valid
    assert torch.equal(batch["trajs_3d_cam"][1, :3, 2], b["trajs_3d_cam"][:, 1])
    assert not batch["visibs"][1, 3].any() and not batch["visibs"][1, :, 2].any()
    assert torch.equal(batch["visibs"][1, :3, :2], b["visibs"])
    assert batch["baseline"].shape == (2,)
    with pytest.raises(EtsimError, match="stereo and mono"):
        collate([a, EvdDataset(root, "val")[0]])


def test_dataloader_workers_match_direct_indexing(dataset_dir):
    root, _ = dataset_dir
    ds = EvdDataset(root, "train")
    direct = [ds[0], ds[1]]  # opens the scene file in this process before the workers fork
    loader = torch.utils.data.DataLoader(ds, batch_size=2, num_workers=2, collate_fn=collate)
    (batch,) = list(loader)
    expected = collate(direct)
    assert batch["id"] == expected["id"] and set(batch) == set(expected)
    for key in set(expected) - {"id"}:
        assert torch.equal(batch[key], expected[key]), key
    clone = pickle.loads(pickle.dumps(ds))  # no HDF5 handle travels
    assert torch.equal(clone[1]["events"], direct[1]["events"])
    ds.close()
    assert torch.equal(ds[0]["events_right"], direct[0]["events_right"])


def _copy_dataset(src, dst):
    dst.mkdir()
    (dst / "scenes").mkdir()
    (dst / "manifest.json").write_bytes((src / "manifest.json").read_bytes())
    for name in ("a", "b"):
        (dst / "scenes" / f"{name}.h5").write_bytes((src / "scenes" / f"{name}.h5").read_bytes())
    return dst


@pytest.mark.parametrize("damage", ["flip", "truncate"])
def test_corrupted_scene_file_is_refused(dataset_dir, tmp_path, damage):
    root = _copy_dataset(dataset_dir[0], tmp_path / "d")
    path = root / "scenes" / "a.h5"
    data = bytearray(path.read_bytes())
    if damage == "flip":
        mid = len(data) // 2
        data[mid : mid + 16] = bytes(b ^ 0xFF for b in data[mid : mid + 16])
    else:
        data = data[: len(data) // 2]
    path.write_bytes(bytes(data))
    ds = EvdDataset(root, "train")
    with pytest.raises(EtsimError, match=r"a\.h5: checksum mismatch.*etsim dataset check"):
        ds[0]
    assert EvdDataset(root, "val")[0]["id"] == "b/0000"  # the intact scene still reads
    if damage == "truncate":
        with pytest.raises(EtsimError, match=r"a\.h5"):
            EvdDataset(root, "train", verify=False)[0]


def test_changed_file_after_verification_is_refused(dataset_dir, tmp_path):
    root = _copy_dataset(dataset_dir[0], tmp_path / "d")
    ds = EvdDataset(root, "train")
    ds[0]
    ds.close()
    path = root / "scenes" / "a.h5"
    path.write_bytes(path.read_bytes() + b"\0")
    with pytest.raises(EtsimError, match="checksum mismatch"):
        ds[0]


def _manifest(root) -> dict:
    return json.loads((root / "manifest.json").read_text())


@pytest.mark.parametrize(
    ("edit", "split", "message"),
    [
        (None, "train", "no dataset manifest"),
        ("{not json", "train", "not valid JSON"),
        (lambda m: {**m, "format": "etsim-evd/9"}, "train", "unknown format 'etsim-evd/9'"),
        (lambda m: m, "nope", "unknown split 'nope'; the manifest has test, train, val"),
        (lambda m: m, "test", "split 'test' has no sequences"),
        (
            lambda m: {**m, "sequences": [{"id": "a/0000", "split": "train"}]},
            "train",
            r"sequences\[0\].*'file'",
        ),
        (
            lambda m: {**m, "sequences": [{**s, "file": "scenes/x.h5"} for s in m["sequences"]]},
            "train",
            "x.h5",
        ),
        (
            lambda m: {
                **m,
                "scenes": {},
                "sequences": [{k: v for k, v in s.items() if k != "checksum"} for s in m["sequences"]],
            },
            "train",
            "has no checksum",
        ),
    ],
)
def test_bad_manifest_is_refused(dataset_dir, tmp_path, edit, split, message):
    root = _copy_dataset(dataset_dir[0], tmp_path / "d")
    manifest = root / "manifest.json"
    if edit is None:
        manifest.unlink()
    elif isinstance(edit, str):
        manifest.write_text(edit)
    else:
        manifest.write_text(json.dumps(edit(_manifest(root))))
    with pytest.raises(EtsimError, match=message) as err:
        EvdDataset(root, split)
    assert str(root) in str(err.value)


def test_bad_arguments_and_mono_as_stereo(dataset_dir):
    root, _ = dataset_dir
    with pytest.raises(EtsimError, match="cameras"):
        EvdDataset(root, "train", cameras="right")
    with pytest.raises(EtsimError, match="unknown event representation"):
        EvdDataset(root, "train", representation="frames")
    with pytest.raises(EtsimError, match="mono scene"):
        EvdDataset(root, "val", cameras="stereo")


# extract_patches ----------------------------------------------------------------------------------------


@pytest.fixture(params=["compiled", "grid_sample"])
def sampler(request, monkeypatch):
    """Run a patch test through the compiled sampler (the CPU default without gradients) and grid_sample."""
    if request.param == "grid_sample":
        monkeypatch.setattr(patches_module, "compiled_sampling", lambda *args: False)
    return request.param


def _ramp(B=2, C=2, h=20, w=24, dtype=torch.float64):
    coef = torch.tensor(
        [[[0.5, -1.25, 3.0], [2.0, 0.75, -1.0]], [[-0.3, 0.2, 0.1], [1.5, 1.5, 0.0]]], dtype=dtype
    )
    y, x = torch.meshgrid(torch.arange(h, dtype=dtype), torch.arange(w, dtype=dtype), indexing="ij")
    images = coef[..., 0, None, None] * x + coef[..., 1, None, None] * y + coef[..., 2, None, None]
    return images[:B, :C], coef[:B, :C]


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_patches_of_a_plane_are_exact(dtype, sampler):
    images, coef = _ramp(dtype=dtype)
    centers = torch.tensor([[[7.3, 9.6], [12.25, 5.5]], [[3.0, 4.75], [20.1, 16.9]]], dtype=dtype)
    size = 5
    patches = extract_patches(images, centers, size)
    assert patches.shape == (2, 2, 2, size, size) and patches.dtype == dtype
    o = torch.arange(size, dtype=torch.float64) - size // 2
    for b in range(2):
        for n in range(2):
            cx, cy = centers[b, n].double()
            for c in range(2):
                a, bb, k = coef[b, c].double()
                expected = a * (cx + o[None, :]) + bb * (cy + o[:, None]) + k
                tol = 1e-10 if dtype == torch.float64 else 1e-4
                torch.testing.assert_close(patches[b, n, c].double(), expected, atol=tol, rtol=0)


def test_patch_at_integer_center_is_raw_pixels_and_default_size(sampler):
    images = torch.rand(1, 3, 40, 50, dtype=torch.float64)
    patches = extract_patches(images, torch.tensor([[[10.0, 8.0], [25.0, 20.0]]], dtype=torch.float64), 5)
    torch.testing.assert_close(patches[0, 0], images[0, :, 6:11, 8:13], atol=1e-12, rtol=0)
    full = extract_patches(images, torch.tensor([[[25.0, 20.0]]], dtype=torch.float64))
    assert full.shape == (1, 1, 3, 31, 31)
    torch.testing.assert_close(full[0, 0], images[0, :, 5:36, 10:41], atol=1e-12, rtol=0)


def test_patch_outside_the_image_reads_zero(sampler):
    images = torch.ones(1, 1, 10, 10, dtype=torch.float64)
    p = extract_patches(images, torch.tensor([[[0.0, 0.0], [-0.5, 4.0]]], dtype=torch.float64), 5)[0, :, 0]
    expected = torch.zeros(5, 5, dtype=torch.float64)
    expected[2:, 2:] = 1
    torch.testing.assert_close(p[0], expected)
    # centre x=-0.5: columns at x=-2.5, -1.5 are off the image, x=-0.5 half on it, the rest inside
    torch.testing.assert_close(p[1], torch.tensor([0, 0, 0.5, 1, 1], dtype=torch.float64).expand(5, 5))


def test_patch_gradients_flow_to_centers_and_images():
    images, coef = _ramp()
    images.requires_grad_(True)
    centers = torch.tensor([[[7.3, 9.6]], [[11.4, 8.2]]], dtype=torch.float64, requires_grad=True)
    extract_patches(images, centers, 3).sum().backward()
    # d/dcx of the sum over a 3x3 patch of a x + b y + c, summed over channels: 9 * sum_c a_c
    expected = 9 * coef[..., :2].sum(dim=1)[:, None, :]
    torch.testing.assert_close(centers.grad, expected)
    assert images.grad.abs().sum() > 0
    im = torch.rand(1, 1, 6, 7, dtype=torch.float64, requires_grad=True)
    c = torch.tensor([[[2.3, 3.6]]], dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda im, c: extract_patches(im, c, 3), (im, c))


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_compiled_sampler_matches_grid_sample(dtype, monkeypatch):
    g = torch.Generator().manual_seed(0)
    images = torch.rand(3, 4, 30, 37, generator=g, dtype=torch.float64).to(dtype)
    # inside, straddling every edge, wholly outside, on exact pixel centres
    centers = torch.rand(3, 40, 2, generator=g, dtype=torch.float64) * torch.tensor([60.0, 50.0]) - 10
    centers[:, :4] = torch.tensor([[0.0, 0.0], [36.0, 29.0], [18.0, 14.0], [-40.0, 5.5]], dtype=torch.float64)
    centers = centers.to(dtype)
    for size in (1, 5, 31):
        assert patches_module.compiled_sampling([images], centers)
        compiled = extract_patches(images, centers, size)
        assert compiled.is_contiguous()
        with monkeypatch.context() as m:
            m.setattr(patches_module, "compiled_sampling", lambda *args: False)
            grid = extract_patches(images, centers, size)
        tol = 1e-12 if dtype == torch.float64 else 1e-5
        torch.testing.assert_close(compiled, grid, atol=tol, rtol=0)


def test_nan_and_far_centres_read_as_grid_sample_reads_them(sampler):
    images = torch.rand(1, 2, 20, 30, generator=torch.Generator().manual_seed(3))
    centers = torch.tensor([[[float("nan"), 5.0], [1e30, 3.0], [float("inf"), 4.0], [5.0, 5.0]]])
    p = extract_patches(images, centers, 5)[0]
    assert torch.isnan(p[0]).all() and torch.isnan(p[2]).all()
    assert torch.equal(p[1], torch.zeros(2, 5, 5))
    torch.testing.assert_close(p[3], images[0, :, 3:8, 3:8])


def test_stacked_images_sample_as_their_concatenation(sampler):
    g = torch.Generator().manual_seed(1)
    events, depth = torch.rand(2, 3, 20, 24, generator=g), torch.rand(2, 1, 20, 24, generator=g)
    centers = torch.rand(2, 6, 2, generator=g) * 24 - 2
    stacked = extract_patches([events, depth], centers, 7)
    assert stacked.shape == (2, 6, 4, 7, 7)
    torch.testing.assert_close(stacked, extract_patches(torch.cat([events, depth], 1), centers, 7))
    with pytest.raises(EtsimError, match="images to stack must share B, H, W, dtype and device"):
        extract_patches([events, depth.double()], centers, 7)
    with pytest.raises(EtsimError, match="empty sequence"):
        extract_patches([], centers, 7)


def test_compiled_sampler_does_not_depend_on_threads():
    g = torch.Generator().manual_seed(2)
    images, centers = torch.rand(4, 10, 50, 60, generator=g), torch.rand(4, 30, 2, generator=g) * 60
    before, outs = numba.get_num_threads(), []
    try:
        for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(threads)
            outs.append(extract_patches(images, centers, 31))
    finally:
        numba.set_num_threads(before)
    assert torch.equal(*outs)


@pytest.mark.parametrize(
    ("images", "centers", "size", "message"),
    [
        (torch.zeros(2, 10, 10), torch.zeros(2, 1, 2), 5, r"images must be .*\(B, C, H, W\)"),
        (torch.zeros(1, 1, 10, 10, dtype=torch.int64), torch.zeros(1, 1, 2), 5, "floating-point"),
        (torch.zeros(1, 1, 10, 10), torch.zeros(1, 1, 3), 5, r"centers must be a \(B, N, 2\)"),
        (torch.zeros(2, 1, 10, 10), torch.zeros(1, 1, 2), 5, "centers batch 1 differs from images batch 2"),
        (torch.zeros(1, 1, 10, 10), torch.zeros(1, 1, 2), 0, "patch size"),
        (torch.zeros(1, 1, 1, 10), torch.zeros(1, 1, 2), 5, "at least 2 x 2"),
    ],
)
def test_patch_shape_errors(images, centers, size, message):
    with pytest.raises(EtsimError, match=message):
        extract_patches(images, centers, size)
