"""The streaming E-TraMamba tracker: its window schedule, initialisation, outputs, and its use in the eval."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from etsim.cli.main import main
from etsim.errors import ConfigError, EtsimError
from etsim.eval.learned import BlockPool, LearnedTracker, StepBuffer
from etsim.eval.trackers import Sensor
from etsim.eval.tracking_eval import resolve_methods
from etsim.events.types import make_events
from etsim.models.config import ModelConfig
from etsim.models.etramamba import ETraMamba, Prediction, backproject
from etsim.train.checkpoint import save_checkpoint
from etsim.train.windows import extrapolate_half

H, W, N, T = 40, 50, 3, 27
K = np.array([[40.0, 0, (W - 1) / 2], [0, 40.0, (H - 1) / 2], [0, 0, 1]])


class _Oracle(torch.nn.Module):
    """A stand-in model: answers window ``i`` of the expected schedule with the truth, recording its inputs.

    If the tracker ran other windows than ``SCHEDULE`` (other lengths, or another order), the lengths
    would not match or the truth would land on the wrong steps, and the tracked output would be wrong.
    """

    def __init__(self, cfg: ModelConfig, truth: np.ndarray):
        super().__init__()
        self.cfg, self.truth, self.calls = cfg, truth, []
        self.anchor = torch.nn.Parameter(torch.zeros(()))

    def forward(self, inp, iterations=None):
        lo, hi = SCHEDULE[len(self.calls)]
        assert inp.xy.shape[1] == hi - lo
        self.calls.append(inp.xy[0].double().numpy().copy())
        xy = torch.as_tensor(self.truth[lo:hi], dtype=torch.float32)[None]
        depth = torch.full(xy.shape[:3], 2.0)
        return [Prediction(xy, depth, backproject(xy, depth, inp.intrinsics), torch.full(depth.shape, 3.0))]


#: The partial first window, full windows at stride 6, then the tail after the last full window (T = 27).
SCHEDULE = [(0, 6), (0, 12), (6, 18), (12, 24), (15, 27)]


def _inputs():
    rng = np.random.default_rng(0)
    t = np.arange(T) / 240.0
    truth = np.stack(
        [np.array([[10.0, 10.0], [25.0, 20.0], [40.0, 30.0]]) + [1.5 * k, 0.5 * k] for k in range(T)]
    )
    truth[..., 0] = np.clip(truth[..., 0], 0, W - 1)
    events = [
        make_events(
            rng.integers(0, W, 50),
            rng.integers(0, H, 50),
            np.full(50, int(t[k] * 1e6) - 1),
            rng.random(50) < 0.5,
        )
        for k in range(T)
    ]
    depths = np.full((T, H, W), 2.0, np.float32)
    return t, truth, events, depths


def test_windows_follow_the_sliding_schedule_and_start_from_the_spline():
    cfg = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7)
    t, truth, events, depths = _inputs()
    model = _Oracle(cfg, truth)
    out = LearnedTracker(model).track(
        truth[0], np.zeros((H, W), np.float32), t, events, Sensor(K, W, H), depths=depths
    )
    assert len(model.calls) == len(SCHEDULE)
    first, second = model.calls[:2]
    np.testing.assert_allclose(first, np.repeat(truth[:1], 6, axis=0))  # every step starts at the query
    np.testing.assert_allclose(second[:6], truth[:6], atol=1e-5)  # refined half from the first window
    np.testing.assert_allclose(second, extrapolate_half(truth[:6], 12), atol=1e-4)
    np.testing.assert_allclose(out["xy"], truth, atol=1e-5)  # every step holds the latest window's answer
    np.testing.assert_allclose(out["confidence"], 1 / (1 + np.exp(-3.0)), atol=1e-6)
    np.testing.assert_allclose(out["xyz_cam"][..., 2], 2.0, atol=1e-6)
    np.testing.assert_allclose(out["xyz_cam"][..., 0], (truth[..., 0] - K[0, 2]) / K[0, 0] * 2.0, atol=1e-4)


def test_streaming_steps_return_extrapolations_between_windows():
    cfg = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7)
    t, truth, events, depths = _inputs()
    tracker = LearnedTracker(_Oracle(cfg, truth))
    tracker.init(
        truth[0], np.zeros((H, W), np.float32), t[0], Sensor(K, W, H), depth=depths[0], events=events[0]
    )
    states = [tracker.step(events[k], t[k], depth=depths[k]) for k in range(1, 14)]
    np.testing.assert_allclose(states[4].xy, truth[5], atol=1e-5)  # step 5 ends the first window
    np.testing.assert_allclose(states[10].xy, truth[11], atol=1e-5)  # step 11 ends [0, 12)
    np.testing.assert_allclose(states[11].xy, extrapolate_half(truth[6:12], 7)[-1], atol=1e-4)  # step 12


def test_the_new_steps_are_extrapolated_in_time_when_the_step_length_changes():
    """Points moving at a constant speed in px per second, sampled every 8/240 s up to step 11 and every
    4/240 s after (an agent that shortened its stride): the line through the refined steps 6-11, at
    step 12's time, is step 12's truth. By step index it would move a long step, 12 px where they move 6."""
    cfg = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7)
    t = np.concatenate([np.arange(12) * 8.0, 88.0 + np.arange(1, T - 11) * 4.0]) / 240.0
    truth = np.array([[10.0, 10.0], [25.0, 20.0], [40.0, 5.0]])[None] + 360.0 * t[:, None, None] * [1.0, 0.25]
    events = [make_events([1], [1], [int(t[k] * 1e6) - 1], [True]) for k in range(T)]
    depths = np.full((T, H, W), 2.0, np.float32)
    tracker = LearnedTracker(_Oracle(cfg, truth))
    tracker.init(
        truth[0], np.zeros((H, W), np.float32), t[0], Sensor(K, W, H), depth=depths[0], events=events[0]
    )
    states = [tracker.step(events[k], t[k], depth=depths[k]) for k in range(1, 14)]
    np.testing.assert_allclose(states[11].xy, truth[12], atol=1e-6)
    np.testing.assert_allclose(states[12].xy, truth[13], atol=1e-6)
    assert np.abs(extrapolate_half(truth[6:12], 7)[-1] - truth[12]).max() > 5.0  # what index would give


def test_extrapolation_by_time_is_the_step_one_for_even_steps_and_exact_for_a_line():
    rng = np.random.default_rng(3)
    known = rng.normal(size=(6, 4, 2))
    even = 0.25 + np.arange(12) / 60.0
    assert np.array_equal(extrapolate_half(known, 12, even), extrapolate_half(known, 12))
    times = np.array([0.0, 2, 4, 6, 8, 10, 11, 12, 13, 14, 15, 16]) / 240.0
    line = 3.0 + 700.0 * times[:, None, None] * rng.normal(size=(1, 4, 2))
    np.testing.assert_allclose(extrapolate_half(line[:6], 12, times), line, atol=1e-9)
    np.testing.assert_allclose(extrapolate_half(line[:3], 12, times), line, atol=1e-9)  # the short-fit line
    with pytest.raises(EtsimError, match="12 steps need 12 times, got 11"):
        extrapolate_half(known, 12, times[:11])


def test_fresh_marks_the_windows_ends_and_map_depth_reads_each_steps_map_there():
    """The stand-in model answers depth 2 m; every step's map is a ramp (1 m + 0.05 m/px x + 0.01 m per
    step), which bilinear sampling reads exactly: at a window's end ``depth_from="model"`` gives 2 m, "map"
    the step's ramp at the true pixel, offline too; between window ends both read the map."""
    cfg = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7)
    t, truth, events, _ = _inputs()
    ramp = 1.0 + 0.05 * np.arange(W, dtype=np.float32)[None, :]
    depths = np.stack([np.repeat(ramp + 0.01 * k, H, axis=0) for k in range(T)]).astype(np.float32)
    on_ramp = 1.0 + 0.05 * truth[..., 0] + 0.01 * np.arange(T)[:, None]
    ends = {hi - 1 for _, hi in SCHEDULE[:-1]}  # the tail window runs offline only
    for depth_from in ("model", "map"):
        tracker = LearnedTracker(_Oracle(cfg, truth), depth_from=depth_from)
        tracker.init(
            truth[0], np.zeros((H, W), np.float32), t[0], Sensor(K, W, H), depth=depths[0], events=events[0]
        )
        assert not tracker.fresh
        for k in range(1, 24):
            state = tracker.step(events[k], t[k], depth=depths[k])
            assert tracker.fresh == (k in ends), k
            if k in ends:
                want = 2.0 if depth_from == "model" else on_ramp[k]
                np.testing.assert_allclose(state.depth, want, atol=1e-5)
            else:
                x = np.clip(state.xy[:, 0], 0, W - 1)  # the map is read at the nearest pixel inside
                np.testing.assert_allclose(state.depth, 1.0 + 0.05 * x + 0.01 * k, atol=1e-5)
        out = LearnedTracker(_Oracle(cfg, truth), depth_from=depth_from).track(
            truth[0], np.zeros((H, W), np.float32), t, events, Sensor(K, W, H), depths=depths
        )
        np.testing.assert_allclose(out["depth"], 2.0 if depth_from == "model" else on_ramp, atol=1e-5)
    with pytest.raises(EtsimError, match=r"must be one of \('model', 'match'\) for a stereo model"):
        LearnedTracker(_Oracle(cfg.model_copy(update={"mode": "stereo"}), truth), depth_from="map")
    with pytest.raises(EtsimError, match=r"one of \('model', 'map'\) for a mono_depth model, got 'match'"):
        LearnedTracker(_Oracle(cfg, truth), depth_from="match")


class _StereoOracle(_Oracle):
    """The stand-in model in stereo: the truth's pixels, and a disparity of ``MODEL_DISPARITY`` px."""

    def forward(self, inp, iterations=None):
        (pred,) = super().forward(inp, iterations)
        pred.disparity = torch.full(pred.depth.shape, MODEL_DISPARITY)
        return [pred]


MODEL_DISPARITY, TRUE_DISPARITY, BLANK_STEP = 3.0, 4, 9


def _stereo_events(rng: np.random.Generator, t_us: int, blank: bool) -> tuple[np.ndarray, np.ndarray]:
    """Dense random events on the left and the same shifted ``TRUE_DISPARITY`` px left on the right.

    ``blank``: no left events, so that no left patch has texture to match.
    """
    n = 0 if blank else 900
    x, y, p = rng.integers(0, W, n), rng.integers(0, H, n), rng.random(n) < 0.5
    right = x >= TRUE_DISPARITY
    left = make_events(x, y, np.full(n, t_us), p)
    return left, make_events(x[right] - TRUE_DISPARITY, y[right], np.full(int(right.sum()), t_us), p[right])


def test_match_disparity_reads_each_steps_stereo_match_at_the_tracked_pixel():
    """Right events are the left ones shifted by 4 px and the stand-in model answers 3 px: with
    ``depth_from="match"`` every refined step (a window's end streamed, every step offline) gets 4 px
    (and its depth), except a step without left events, whose patches have nothing to match, which keeps
    the model's 3 px; the steps between window ends keep the extrapolation of the model's 3 px, and
    ``"model"`` gives 3 px at every window's end."""
    cfg = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7, mode="stereo")
    rng = np.random.default_rng(1)
    t = np.arange(T) / 240.0
    truth = np.repeat(np.array([[20.0, 15.0], [30.0, 20.0], [36.0, 25.0]])[None], T, axis=0)
    pairs = [_stereo_events(rng, int(t[k] * 1e6) - 1, k == BLANK_STEP) for k in range(T)]
    left, right = [p[0] for p in pairs], [p[1] for p in pairs]
    sensor = Sensor(K, W, H, baseline=0.1)
    ends = {hi - 1 for _, hi in SCHEDULE[:-1]}
    for depth_from in ("model", "match"):
        tracker = LearnedTracker(_StereoOracle(cfg, truth), depth_from=depth_from)
        first = tracker.init(
            truth[0], np.zeros((H, W), np.float32), t[0], sensor, events=left[0], events_right=right[0]
        )
        np.testing.assert_allclose(first.disparity, TRUE_DISPARITY, atol=0.1)  # the queries' own match
        for k in range(1, 24):
            state = tracker.step(left[k], t[k], events_right=right[k])
            if depth_from == "match" and k in ends:
                np.testing.assert_allclose(state.disparity, TRUE_DISPARITY, atol=0.1)
                np.testing.assert_allclose(state.depth, K[0, 0] * 0.1 / state.disparity)
            elif k in ends or k > 5:  # after the first window the extrapolation of a constant
                np.testing.assert_allclose(state.disparity, MODEL_DISPARITY, atol=1e-9)
    out = LearnedTracker(_StereoOracle(cfg, truth), depth_from="match").track(
        truth[0], np.zeros((H, W), np.float32), t, left, sensor, events_right=right
    )
    matched = np.delete(out["disparity"], BLANK_STEP, axis=0)
    np.testing.assert_allclose(matched, TRUE_DISPARITY, atol=0.1)
    np.testing.assert_allclose(out["disparity"][BLANK_STEP], MODEL_DISPARITY)  # refined offline: the model's


def test_tracker_errors_name_what_is_missing():
    cfg = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7)
    t, truth, events, depths = _inputs()
    tracker = LearnedTracker(_Oracle(cfg, truth))
    with pytest.raises(EtsimError, match="step\\(\\) called before init"):
        tracker.step(events[1], t[1], depth=depths[1])
    with pytest.raises(EtsimError, match="needs a depth map"):
        tracker.init(truth[0], np.zeros((H, W), np.float32), t[0], Sensor(K, W, H), events=events[0])
    tracker.init(
        truth[0], np.zeros((H, W), np.float32), t[0], Sensor(K, W, H), depth=depths[0], events=events[0]
    )
    with pytest.raises(EtsimError, match="needs the depth map"):
        tracker.step(events[1], t[1])
    with pytest.raises(EtsimError, match="must increase"):
        tracker.step(events[1], t[0], depth=depths[1])
    stereo = LearnedTracker(_Oracle(cfg.model_copy(update={"mode": "stereo"}), truth))
    with pytest.raises(EtsimError, match=r"needs Sensor\.baseline and events_right"):
        stereo.init(truth[0], np.zeros((H, W), np.float32), t[0], Sensor(K, W, H), events=events[0])


def test_eval_runs_trained_checkpoints(ci_dataset, tmp_path):
    """`etsim eval tracking` with a mono+depth and a stereo checkpoint scores both, with 3D metrics."""
    tiny = {
        "d_model": 16,
        "d_state": 4,
        "groups": 1,
        "cnn_channels": (8,),
        "cnn_strides": (2,),
        "cnn_pool": 2,
    }
    paths = []
    for mode in ("mono_depth", "stereo"):
        torch.manual_seed(0)
        cfg = ModelConfig(mode=mode, **tiny)
        paths.append(
            save_checkpoint(
                tmp_path / f"{mode}.pt",
                {"model": ETraMamba(cfg).state_dict(), "model_config": cfg.model_dump(mode="json")},
            )
        )
    out = tmp_path / "eval"
    methods = "etramamba,etramamba:match,klt"
    args = ["eval", "tracking", "--dataset", str(ci_dataset), "--out", str(out), "--methods", methods]
    assert main([*args, "--checkpoint", str(paths[0]), "--checkpoint", str(paths[1])]) == 0
    results = json.loads((out / "results.json").read_text())["methods"]
    assert set(results) == {"etramamba+depth", "etramamba+stereo", "etramamba+stereo:match", "klt"}
    with pytest.raises(ConfigError, match="'etramamba:map' needs --checkpoint with a trained mono_depth"):
        resolve_methods(["etramamba:map"], [paths[1]])
    with pytest.raises(ConfigError, match=r"stereo\.pt: no method runs it .*add etramamba to --methods"):
        resolve_methods(["klt"], [paths[1]])  # once scored klt alone without a word
    for name in ("etramamba+depth", "etramamba+stereo", "etramamba+stereo:match"):
        mean = results[name]["mean"]
        assert 0 <= mean["FA_5px"] <= 1 and np.isfinite(mean["RMSE_3D"])
    assert "etramamba+stereo" in (out / "table.md").read_text()


def test_ablation_mode_makes_a_row_per_checkpoint(ci_dataset, tmp_path):
    tiny = {"d_model": 16, "d_state": 4, "cnn_channels": (8,), "cnn_strides": (2,), "cnn_pool": 2}
    args = ["eval", "tracking", "--dataset", str(ci_dataset), "--out", str(tmp_path / "abl"), "--ablation"]
    args += ["--methods", "etramamba,transformer"]
    for run, extra in (
        ("w8", {"window": 8}),
        ("groups1", {"groups": 1, "backbone": "transformer", "attention_heads": 2}),
    ):
        cfg = ModelConfig(**tiny, **extra)
        path = save_checkpoint(
            tmp_path / run / "model.pt",
            {"model": ETraMamba(cfg).state_dict(), "model_config": cfg.model_dump(mode="json")},
        )
        args += ["--checkpoint", str(path)]
    assert main(args) == 0
    table = (tmp_path / "abl" / "ablation.md").read_text()
    assert "| etramamba+depth@w8 | mamba | 8 | 2 |" in table
    assert "| transformer+depth@groups1 | transformer | 12 | 1 |" in table
    results = json.loads((tmp_path / "abl" / "results.json").read_text())
    assert set(results["models"]) == {"etramamba+depth@w8", "transformer+depth@groups1"}


def test_representation_input_equals_raw_events():
    """Steps given as SBT-Max tensors (the env's observation) track exactly as the raw events do."""
    from etsim.events.representations import DEFAULT_REPRESENTATION, represent
    from etsim.events.types import to_us

    torch.manual_seed(0)
    cfg = ModelConfig(d_model=16, d_state=4, groups=1, cnn_channels=(8,), cnn_strides=(2,), cnn_pool=2)
    t, truth, events, depths = _inputs()
    edges = np.concatenate([[2 * to_us(t[0]) - to_us(t[1])], to_us(t)])
    frames = [
        represent(DEFAULT_REPRESENTATION, e, int(a), int(b), H, W, 5)
        for e, a, b in zip(events, edges[:-1], edges[1:], strict=True)
    ]
    model = ETraMamba(cfg)
    sensor, gray = Sensor(K, W, H), np.zeros((H, W), np.float32)
    raw = LearnedTracker(model).track(truth[0], gray, t, events, sensor, depths=depths)
    given = LearnedTracker(model).track(truth[0], gray, t, frames, sensor, depths=depths)
    np.testing.assert_array_equal(raw["xy"], given["xy"])
    with pytest.raises(EtsimError, match=r"must be \(10, 40, 50\)"):
        LearnedTracker(model).track(truth[0], gray, t, [f[:5] for f in frames], sensor, depths=depths)


def test_step_buffer_windows_are_the_appended_steps():
    buffer = StepBuffer(keep=4, capacity=8)
    steps = [torch.full((2, 3), float(k)) for k in range(30)]
    for k, x in enumerate(steps):
        buffer.append(x)
        lo = max(0, k + 1 - 4)
        torch.testing.assert_close(buffer.window(lo, k + 1), torch.stack(steps[lo : k + 1]))
    assert len(buffer) == 30
    with pytest.raises(EtsimError, match=r"steps \[20, 24\) are not held"):
        buffer.window(20, 24)
    with pytest.raises(EtsimError, match="at least twice keep"):
        StepBuffer(keep=4, capacity=7)


def test_a_released_buffers_block_serves_the_next_buffer_of_its_shape():
    pool = BlockPool()
    first = StepBuffer(keep=2, capacity=4, pool=pool)
    first.append(torch.ones(3))
    block = first.window(0, 1).data_ptr()
    first.release()
    assert len(first) == 0
    second = StepBuffer(keep=2, capacity=4, pool=pool)
    second.append(torch.full((3,), 2.0))
    assert second.window(0, 1).data_ptr() == block
    torch.testing.assert_close(second.window(0, 1), torch.full((1, 3), 2.0))  # the new step, not the old
    third = StepBuffer(keep=2, capacity=4, pool=pool)  # the block is taken: a new one
    third.append(torch.zeros(3))
    other = StepBuffer(keep=2, capacity=4, pool=pool)  # another shape: its own block
    other.append(torch.zeros(5))
    assert third.window(0, 1).data_ptr() != block and pool.allocated == 3


def test_a_closed_tracker_gives_its_buffers_back_and_steps_no_more():
    cfg = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7, window=4)
    sensor, gray, depth = Sensor(K, W, H), np.zeros((H, W), np.float32), np.ones((H, W), np.float32)
    frame = np.zeros((10, H, W), np.float32)
    pool = BlockPool()
    model = ETraMamba(cfg)
    for _ in range(3):  # each stream runs a window, then ends: one event and one depth block in all
        tracker = LearnedTracker(model, depth_from="map", pool=pool)
        tracker.init(np.array([[20.0, 20.0]]), gray, 0.0, sensor, depth=depth, events=frame)
        for k in range(1, 4):  # window 4: its first whole window ends at step 3
            tracker.step(frame, k / 240, depth=depth)
        assert tracker.fresh
        tracker.close()
    assert pool.allocated == 2
    with pytest.raises(EtsimError, match=r"step\(\) called before init\(\)"):
        tracker.step(frame, 1.0, depth=depth)


def test_long_stream_windows_get_each_steps_own_inputs():
    """Past the buffer's capacity (3 windows), every window still sees its own steps' events and depth."""
    from etsim.data.torch_dataset import normalize_depth
    from etsim.events.representations import DEFAULT_REPRESENTATION, represent
    from etsim.events.types import to_us

    cfg = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7)
    steps = 60
    rng = np.random.default_rng(1)
    t = np.arange(steps) / 240.0
    events = [
        make_events(rng.integers(0, W, 40), rng.integers(0, H, 40), np.full(40, int(t[k] * 1e6) - 1), True)
        for k in range(steps)
    ]
    depths = rng.uniform(1, 5, (steps, H, W)).astype(np.float32)
    edges = np.concatenate([[2 * to_us(t[0]) - to_us(t[1])], to_us(t)])
    frames = [
        represent(DEFAULT_REPRESENTATION, e, int(a), int(b), H, W, 5)
        for e, a, b in zip(events, edges[:-1], edges[1:], strict=True)
    ]
    seen = []

    class Recorder(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.cfg = cfg

        def forward(self, inp, iterations=None):
            seen.append((inp.events[0].clone(), inp.depth[0].clone()))
            xy = inp.xy
            depth = torch.full(xy.shape[:3], 2.0)
            return [Prediction(xy, depth, backproject(xy, depth, inp.intrinsics), torch.zeros(depth.shape))]

    queries = np.array([[10.0, 10.0], [30.0, 20.0]])
    LearnedTracker(Recorder()).track(
        queries, np.zeros((H, W), np.float32), t, events, Sensor(K, W, H), depths=depths
    )
    ends = [6] + list(range(12, steps + 1, 6))  # the schedule: [0, 6), then [n - 12, n) every 6 steps
    assert len(seen) == len(ends)
    for (ev, dep), hi in zip(seen, ends, strict=True):
        lo = max(0, hi - 12) if hi > 6 else 0
        np.testing.assert_array_equal(ev.numpy(), np.stack(frames[lo:hi]))
        np.testing.assert_array_equal(dep.numpy()[:, 0], normalize_depth(depths[lo:hi]))


def test_streaming_scoring_takes_what_step_returns():
    """run_method(streaming=True) scores step()'s output: extrapolations between windows, not refinements."""
    from etsim.eval.tracking_eval import SequenceInputs, run_method

    cfg = ModelConfig(d_model=8, d_state=2, cnn_channels=(4,), cnn_strides=(2,), patch_size=7)
    t, truth, events, depths = _inputs()
    truth = truth + 0.05 * np.arange(T)[:, None, None] ** 2  # curved: an extrapolation misses it
    seq = SequenceInputs(
        id="s/0",
        timestamps=t,
        ref_gray=np.zeros((H, W), np.float32),
        depths=depths,
        events=events,
        events_right=None,
        sensor=Sensor(K, W, H),
        gt_xy=truth,
        gt_xyz_cam=np.zeros((T, N, 3)),
    )
    offline = run_method(LearnedTracker(_Oracle(cfg, truth)), seq, "etramamba+depth")
    streamed = run_method(LearnedTracker(_Oracle(cfg, truth)), seq, "etramamba+depth", streaming=True)
    np.testing.assert_allclose(offline["xy"], truth, atol=1e-5)
    np.testing.assert_allclose(streamed["xy"][11], truth[11], atol=1e-5)  # a window ends at step 11
    np.testing.assert_allclose(streamed["xy"][12], extrapolate_half(truth[6:12], 7)[-1], atol=1e-4)
    assert np.abs(streamed["xy"][12] - truth[12]).max() > 1e-3
