"""Unrolled training: the tracker's window schedule, windows started as the tracker starts them, scoring."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from etsim.data.patches import extract_patches
from etsim.eval.learned import LearnedTracker
from etsim.eval.trackers import Sensor
from etsim.events.types import make_events
from etsim.models.config import ModelConfig
from etsim.models.etramamba import Prediction, backproject
from etsim.train.unroll import unroll, validate_sequences
from etsim.train.windows import (
    TrainSequences,
    TrainWindows,
    Window,
    WindowSpec,
    extrapolate_half,
    transpose_batch,
    window_schedule,
)

H, W, N, T = 40, 50, 3, 27
K = np.array([[40.0, 0, (W - 1) / 2], [0, 40.0, (H - 1) / 2], [0, 0, 1]])
CFG = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7)


def test_schedule_slides_by_half_a_window_after_the_partial_first_one():
    assert window_schedule(27, 12) == [
        Window(0, 0, 6),
        Window(0, 6, 12),
        Window(6, 12, 18),
        Window(12, 18, 24),
    ]
    assert window_schedule(27, 12, warmup=True) == [
        Window(0, 0, 2),
        Window(0, 2, 4),
        Window(0, 4, 6),
        Window(0, 6, 12),
        Window(6, 12, 18),
        Window(12, 18, 24),
    ]
    assert [(w.lo, w.known, w.hi) for w in window_schedule(17, 8, warmup=True)] == [
        (0, 0, 2),
        (0, 2, 4),
        (0, 4, 8),
        (4, 8, 12),
        (8, 12, 16),
    ]


class _Recorder(torch.nn.Module):
    """Answers the c-th window it is called on with the truth of those steps plus ``c`` x (0.3, -0.2) px
    (so the estimates carried on are not the truth) and confidence logit c; records the inputs."""

    def __init__(self, cfg: ModelConfig, truth: np.ndarray, windows: list[tuple[int, int]]):
        super().__init__()
        self.cfg, self.truth, self.windows = cfg, truth, windows
        self.inputs: list[tuple[np.ndarray, np.ndarray]] = []
        self.anchor = torch.nn.Parameter(torch.zeros(()))

    def forward(self, inp, iterations=None):
        c = len(self.inputs)
        lo, hi = self.windows[c]
        assert inp.xy.shape[1] == hi - lo, (c, inp.xy.shape)
        self.inputs.append((inp.xy[0].double().numpy().copy(), inp.confidence[0].double().numpy().copy()))
        xy = torch.as_tensor(self.truth[lo:hi] + c * np.array([0.3, -0.2]), dtype=torch.float32)[None]
        depth = torch.full(xy.shape[:3], 2.0) + self.anchor
        return [
            Prediction(xy, depth, backproject(xy, depth, inp.intrinsics), torch.full(depth.shape, float(c)))
        ]


def _truth() -> np.ndarray:
    start = np.array([[10.0, 10.0], [25.0, 20.0], [40.0, 30.0]])
    return np.stack([start + [1.5 * k + 0.02 * k * k, 0.5 * k] for k in range(T)])


def _batch(truth: np.ndarray) -> dict[str, torch.Tensor]:
    xy = torch.as_tensor(truth, dtype=torch.float32)
    depth = torch.full((T, N), 2.0)
    Kt = torch.as_tensor(K, dtype=torch.float32)
    return {
        "events": torch.zeros(1, T, 10, H, W),
        "depth": torch.zeros(1, T, 1, H, W),
        "ref_gray": torch.zeros(1, 1, H, W),
        "queries": xy[None, 0],
        "intrinsics": Kt[None],
        "trajs_2d": xy[None],
        "trajs_3d_cam": backproject(xy[None], depth[None], Kt[None]),
        "visibs": torch.ones(1, T, N, dtype=torch.bool),
    }


@pytest.mark.parametrize("warmup", [False, True])
def test_unroll_starts_every_window_as_the_streaming_tracker_does(warmup):
    truth = _truth()
    cfg = CFG.model_copy(update={"warmup": warmup})
    windows = [(w.lo, w.hi) for w in window_schedule(T, 12, warmup)] + [(T - 12, T)]  # and the offline tail
    tracked = _Recorder(cfg, truth, windows)
    rng = np.random.default_rng(0)
    events = [
        make_events(rng.integers(0, W, 20), rng.integers(0, H, 20), np.full(20, k * 4166), True)
        for k in range(T)
    ]
    LearnedTracker(tracked).track(
        truth[0],
        np.zeros((H, W), np.float32),
        np.arange(T) / 240.0,
        events,
        Sensor(K, W, H),
        depths=np.full((T, H, W), 2.0, np.float32),
    )
    unrolled = _Recorder(cfg, truth, windows)
    seen = []
    est = unroll(
        unrolled, _batch(truth), 12, lambda preds, tgt: seen.append(tgt.xy.shape[1]), warmup=warmup, tail=True
    )
    assert seen == [hi - lo for lo, hi in windows]
    assert len(tracked.inputs) == len(unrolled.inputs) == len(windows)
    for c, ((xy_a, conf_a), (xy_b, conf_b)) in enumerate(zip(tracked.inputs, unrolled.inputs, strict=True)):
        np.testing.assert_allclose(xy_b, xy_a, atol=1e-4, err_msg=f"window {c}")
        np.testing.assert_allclose(conf_b, conf_a, atol=1e-6, err_msg=f"window {c}")
    # the first window starts at the queries; later ones carry the previous answers (offset), not the truth
    first = windows[0][1]
    np.testing.assert_allclose(unrolled.inputs[0][0], np.repeat(truth[:1], first, axis=0), atol=1e-5)
    c = len(windows) - 4  # [0, 12): its known steps 1..5 carry the answer of the window before (c - 1)
    np.testing.assert_allclose(
        unrolled.inputs[c][0][1:6], truth[1:6] + (c - 1) * np.array([0.3, -0.2]), atol=1e-5
    )
    last = len(windows) - 1
    np.testing.assert_allclose(est.xy[0, -1].numpy(), truth[-1] + last * np.array([0.3, -0.2]), atol=1e-4)
    np.testing.assert_allclose(est.xy[0, 0].numpy(), truth[0], atol=1e-6)  # the queries' own step is pinned


class _Still(torch.nn.Module):
    """Answers every window with its initial estimates: a tracker that never moves its points."""

    def __init__(self):
        super().__init__()
        self.cfg = CFG
        self.anchor = torch.nn.Parameter(torch.zeros(()))

    def forward(self, inp, iterations=None):
        xy = inp.xy + self.anchor
        depth = torch.full(xy.shape[:3], 2.0)
        return [Prediction(xy, depth, backproject(xy, depth, inp.intrinsics), torch.zeros(xy.shape[:3]))]


def test_validation_scores_estimates_against_the_truth():
    truth = _truth()
    batch = _batch(truth)
    # every step stays at the query (the extrapolation of a constant is constant): errors by hand
    metrics = validate_sequences(_Still(), [batch], 12, False, torch.device("cpu"))
    err = np.linalg.norm(truth - truth[0], axis=-1)
    assert np.isclose(metrics["val_epe_px"], err.mean(), atol=1e-4)
    assert np.isclose(metrics["val_within_3px"], (err < 3.0).mean())
    assert np.isclose(metrics["val_z_err"], 0.0, atol=1e-6)


def test_single_windows_follow_the_same_schedule(ci_dataset):
    """Stage-1 windows (started from the truth) are the tracker's windows, warm-up included."""
    spec = WindowSpec(12, 4, init_noise_px=0.0, warmup=True)
    ds = TrainWindows(ci_dataset, "train", spec, stereo=False, augment=False, progress=False)
    T = ds.sequences[0]["timestamps"].shape[0]
    entries = [(lo, n, known) for s, lo, n, known in ds.index if s == 0]
    assert entries == [(w.lo, w.hi - w.lo, w.known - w.lo) for w in window_schedule(T, 12, warmup=True)]
    second = ds[1]  # [0, 4): steps 0, 1 known (noise 0), 2, 3 on the line through them
    truth = second["trajs_2d"].double().numpy()
    np.testing.assert_allclose(second["xy_init"].numpy(), extrapolate_half(truth[:2], 4), atol=1e-4)


def test_strided_sequences_are_a_faster_camera_of_the_same_recording(ci_dataset):
    """At stride 2 an item is every 2nd step, its events the SBT-Max of the raw events over both steps."""
    import json

    from etsim.eval.tracking_eval import load_sequence
    from etsim.events.representations import sbt_max
    from etsim.events.types import to_us

    spec = WindowSpec(12, 4, init_noise_px=0.0, warmup=True)
    ds = TrainSequences(
        ci_dataset, "train", spec, stereo=False, augment=False, progress=False, strides=(1, 2)
    )
    n = len(ds.sequences)
    T = ds.sequences[0]["timestamps"].shape[0]
    assert [entry[2:] for entry in ds.index if entry[0] == 0] == [(T, 1), (-(-T // 2), 2)]
    plain, fast = ds[0], ds[n]
    np.testing.assert_array_equal(fast["trajs_2d"].numpy(), plain["trajs_2d"].numpy()[::2])
    np.testing.assert_array_equal(fast["depth"].numpy(), plain["depth"].numpy()[::2])
    np.testing.assert_array_equal(fast["events"][0].numpy(), plain["events"][0].numpy())  # its own window
    entry = next(
        e
        for e in json.loads((ci_dataset / "manifest.json").read_text())["sequences"]
        if e["id"] == ds.sequences[0]["id"]
    )
    seq = load_sequence(ci_dataset, entry)
    t = to_us(seq.timestamps)
    H, W = seq.sensor.height, seq.sensor.width
    for k in (1, 3):
        raw = np.concatenate([seq.events[2 * k - 1], seq.events[2 * k]])
        truth = sbt_max(raw, int(t[2 * k - 2]), int(t[2 * k]), H, W)
        merged = fast["events"][k].numpy()
        assert (truth > 0).sum() > 1000  # the steps have events
        assert np.isclose(merged, truth, atol=1e-3).mean() > 0.999  # float16 cache; boundary events


def test_a_transposed_batch_is_the_same_scene_with_x_and_y_swapped(ci_dataset):
    """Every visible 3D point still projects onto its 2D track through the swapped intrinsics, the images
    are transposed (an event at (x, y) lies at (y, x)), and transposing twice gives the batch back."""
    spec = WindowSpec(12, 6, init_noise_px=0.0)
    ds = TrainSequences(ci_dataset, "train", spec, stereo=False, progress=False, steps=8)  # 6 points each
    batch = torch.utils.data.default_collate([ds[0], ds[1]])
    out = transpose_batch(batch)
    for b in (batch, out):  # the original satisfies the projection too: the check is not vacuous
        X, K, visible = b["trajs_3d_cam"], b["intrinsics"], b["visibs"]
        u = K[:, None, None, 0, 0] * X[..., 0] / X[..., 2] + K[:, None, None, 0, 2]
        v = K[:, None, None, 1, 1] * X[..., 1] / X[..., 2] + K[:, None, None, 1, 2]
        uv = torch.stack([u, v], -1)
        torch.testing.assert_close(uv[visible], b["trajs_2d"][visible], atol=1e-3, rtol=0)
    H, W = batch["events"].shape[-2:]
    assert out["events"].shape[-2:] == (W, H) and out["events"].is_contiguous()
    b, t, c, y, x = (batch["events"] > 0).nonzero()[0].tolist()
    assert out["events"][b, t, c, x, y] == batch["events"][b, t, c, y, x]
    torch.testing.assert_close(out["queries"], batch["queries"].flip(-1), atol=0, rtol=0)
    back = transpose_batch(out)
    assert all(torch.equal(back[k], batch[k]) for k in batch if isinstance(batch[k], torch.Tensor))


@pytest.mark.parametrize("cls", [TrainSequences, TrainWindows])
def test_a_disparity_shifted_item_shows_each_point_in_the_right_view_at_its_new_disparity(ci_dataset, cls):
    """With ``disparity_shift_px`` 3 the right view moves by a whole s in [-3, 3] (both signs drawn): a
    point's right patch at ``x - d'`` is the unshifted view's at ``x - d``, d' = d + s >= 1 px where
    visible, and each visible 3D point projects onto its track at the depth ``fx b / d'``."""
    spec = WindowSpec(12, 6, init_noise_px=0.0, disparity_noise_px=0.0)
    extra = {"steps": 8} if cls is TrainSequences else {}
    plain = cls(ci_dataset, "train", spec, stereo=True, progress=False, **extra)
    moved = cls(
        ci_dataset, "train", replace(spec, disparity_shift_px=3), stereo=True, progress=False, **extra
    )
    shifts, compared = set(), 0.0
    for i in range(len(plain)):
        a, b = plain[i], moved[i]
        s = (b["disparity"] - a["disparity"])[a["disparity"].isfinite()]
        shift = round(float(s[0]))
        torch.testing.assert_close(s, torch.full_like(s, shift), atol=1e-5, rtol=0)
        assert -3 <= shift <= 3
        shifts.add(shift)
        visible = a["visibs"].bool()
        assert bool((b["disparity"][visible] >= 1.0).all())
        assert torch.equal(b["events"], a["events"])
        torch.testing.assert_close(
            b["disparity_init"], (a["disparity_init"] + shift).clamp(min=0), atol=0, rtol=0
        )
        xy = a["trajs_2d"][visible]
        x_a, x_b = xy[:, 0] - a["disparity"][visible], xy[:, 0] - b["disparity"][visible]  # right views' x
        inside = (x_a > 6) & (x_b < a["events"].shape[-1] - 7)
        t, y = visible.nonzero()[:, 0][inside], xy[inside, 1]
        before, after = (
            extract_patches(item["events_right"][t], torch.stack([x[inside], y], -1)[:, None], 5)
            for item, x in ((a, x_a), (b, x_b))
        )
        torch.testing.assert_close(after, before, atol=1e-5, rtol=0)
        compared += float(before.abs().sum())
        X, K = b["trajs_3d_cam"][visible], b["intrinsics"]
        torch.testing.assert_close(
            X[:, 2], K[0, 0] * b["baseline"] / b["disparity"][visible], rtol=1e-4, atol=0
        )
        uv = torch.stack([K[0, 0] * X[:, 0] / X[:, 2] + K[0, 2], K[1, 1] * X[:, 1] / X[:, 2] + K[1, 2]], -1)
        torch.testing.assert_close(uv, xy, atol=1e-3, rtol=0)
    assert min(shifts) < 0 < max(shifts) and compared > 0  # both signs, and patches with events in them


@pytest.mark.parametrize("stereo", [False, True])
def test_an_upside_down_item_is_the_same_scene_mirrored_in_y(ci_dataset, stereo):
    """With ``flip_vertical`` about half the items come upside down: their visible 3D points still project
    onto their 2D tracks (a flipped y, cy and Y), both cameras' events are flipped, and the disparities
    stay those of the upright item (the rows of a rectified pair stay rows)."""
    spec = WindowSpec(12, 6, init_noise_px=0.0, flip=False, flip_vertical=True)
    flipped = TrainSequences(ci_dataset, "train", spec, stereo=stereo, progress=False, steps=8)
    upright = TrainSequences(
        ci_dataset, "train", replace(spec, flip_vertical=False), stereo=stereo, progress=False, steps=8
    )
    H = upright[0]["events"].shape[-2]
    seen = 0
    for i in range(len(upright)):
        a, b = upright[i], flipped[i]
        if torch.equal(a["events"], b["events"]):
            continue
        seen += 1
        X, K, visible = b["trajs_3d_cam"], b["intrinsics"], b["visibs"]
        uv = torch.stack(
            [K[0, 0] * X[..., 0] / X[..., 2] + K[0, 2], K[1, 1] * X[..., 1] / X[..., 2] + K[1, 2]], -1
        )
        torch.testing.assert_close(uv[visible], b["trajs_2d"][visible], atol=1e-3, rtol=0)
        torch.testing.assert_close(b["trajs_2d"][..., 1], (H - 1) - a["trajs_2d"][..., 1], atol=1e-5, rtol=0)
        for key in ("events", "events_right") if stereo else ("events", "depth"):
            assert torch.equal(b[key], a[key].flip(-2))
        if stereo:
            assert torch.equal(b["disparity"], a["disparity"])
    assert 0 < seen < len(upright)
