"""The pixel model against answers known in advance: ramps, static scenes, noise rates, the reference."""

from __future__ import annotations

import math

import cv2
import numba
import numpy as np
import pytest
import torch

from etsim.errors import ConfigError, EtsimError
from etsim.events import cpu_kernels, pixel_model
from etsim.events.config import EventConfig, load_event_config
from etsim.events.noise import shot_noise_factor
from etsim.events.pixel_model import EventSimulator, intensity01
from etsim.events.reference import ReferenceSimulator

IDEAL = EventConfig(
    sigma_thres=0.0,
    cutoff_hz=0.0,
    leak_rate_hz=0.0,
    shot_noise_rate_hz=0.0,
    refractory_period_s=0.0,
    random_initial_reference=False,
)


def texture(h: int, w: int, seed: int = 0) -> np.ndarray:
    """A smooth random texture in [0.02, 0.82], wide enough to slide across the sensor."""
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.random((h, 8 * w)).astype(np.float32), (0, 0), 1.5)
    return ((tex - tex.min()) / (tex.max() - tex.min()) * 0.8 + 0.02).astype(np.float32)


def sliding(tex: np.ndarray, w: int, shift: float) -> np.ndarray:
    """The texture moved ``shift`` px to the left, linearly interpolated."""
    i, f = int(shift), shift - int(shift)
    return np.ascontiguousarray((1 - f) * tex[:, i : i + w] + f * tex[:, i + 1 : i + 1 + w])


def run(sim, frames, times) -> np.ndarray:
    return np.concatenate([sim.step(f, t) for f, t in zip(frames, times, strict=True)])


def by_pixel(e: np.ndarray) -> np.ndarray:
    """Events grouped by pixel, each pixel's in time order (a stable order to compare two models by)."""
    return e[np.lexsort((e["t"], e["x"], e["y"]))]


@pytest.mark.parametrize("model", [EventSimulator, ReferenceSimulator])
def test_log_ramp_of_one_gives_five_on_events_at_predicted_times(model):
    # log I rises linearly by exactly 1.0 over T; theta = 0.2 -> crossings at 0.2 k T, k = 1..5.
    T = 0.05
    times = np.array([0.0, 0.003, 0.011, 0.02, 0.021, 0.037, 0.05])
    frames = [np.full((2, 3), 0.3 * math.exp(t / T), np.float32) for t in times]
    events = run(model(2, 3, IDEAL, seed=0), frames, times)
    for x, y in np.ndindex(3, 2):
        mine = events[(events["x"] == x) & (events["y"] == y)]
        assert len(mine) == 5 and mine["p"].all()
        np.testing.assert_allclose(mine["t"], [0.2 * k * T * 1e6 for k in range(1, 6)], atol=1)


def test_polarity_follows_the_sign_of_the_change():
    up = [np.full((4, 4), v, np.float32) for v in (0.1, 0.2, 0.4)]
    sim = EventSimulator(4, 4, IDEAL, seed=0)
    on = run(sim, up, [0.0, 0.01, 0.02])
    off = run(sim, up[::-1][1:], [0.03, 0.04])
    assert len(on) == 16 * math.floor(math.log(4) / 0.2) and on["p"].all()
    assert len(off) == 16 * math.floor(math.log(4) / 0.2 + 1e-9) and not off["p"].any()


@pytest.mark.parametrize("preset", ["clean", "default", "noisy"])
def test_static_scene_with_noise_off_gives_no_events(preset):
    cfg = load_event_config(preset).model_copy(
        update={"leak_rate_hz": 0.0, "shot_noise_rate_hz": 0.0, "hot_pixel_fraction": 0.0}
    )
    img = texture(30, 40)[:, :40]
    sim = EventSimulator(30, 40, cfg, seed=1)
    assert len(run(sim, [img] * 50, np.arange(50) * 1e-3)) == 0


def test_no_two_events_of_a_pixel_closer_than_the_refractory_period():
    cfg = load_event_config("default").model_copy(update={"refractory_period_s": 0.002})
    tex = texture(20, 30)
    frames = [sliding(tex, 30, 3.0 * k) for k in range(40)]  # fast: 3 px per ms, many events per pixel
    events = run(EventSimulator(20, 30, cfg, seed=2), frames, np.arange(40) * 1e-3)
    assert len(events) > 2000
    e = events[np.lexsort((events["t"], events["y"] * 30 + events["x"]))]
    same = np.diff(e["y"] * 30 + e["x"]) == 0
    assert np.diff(e["t"])[same].min() >= 2000


@pytest.mark.parametrize("preset", ["clean", "default", "noisy", "train"])
def test_torch_model_matches_the_per_pixel_reference(preset):
    tex = texture(16, 20, seed=3)
    times = np.arange(25) * 2e-3 + (np.arange(25) % 3) * 3e-4  # uneven intervals
    frames = [sliding(tex, 20, 0.7 * k) for k in range(25)]
    cfg = load_event_config(preset)
    a = by_pixel(run(EventSimulator(16, 20, cfg, seed=5), frames, times))
    b = by_pixel(run(ReferenceSimulator(16, 20, cfg, seed=5), frames, times))
    assert len(a) == len(b) > 500
    for k in ("x", "y", "p"):
        np.testing.assert_array_equal(a[k], b[k])
    # float32 state against float64: a crossing moves by (rounding of d) / slope, on slow slopes a few us
    dt = np.abs(a["t"] - b["t"])
    assert np.mean(dt <= 1) > 0.99 and dt.max() <= 5


def test_leak_rate_matches_its_setting():
    rate, cov = 2.0, 0.1
    cfg = IDEAL.model_copy(update={"leak_rate_hz": rate, "leak_rate_cov_decades": cov})
    cfg = cfg.model_copy(update={"random_initial_reference": True, "sigma_thres": 0.03})
    h, w, seconds = 50, 60, 20.0
    times = np.arange(0, seconds + 1e-9, 0.01)
    img = texture(h, w)[:, :w]
    events = run(EventSimulator(h, w, cfg, seed=7), [img] * len(times), times)
    assert events["p"].all()  # leak lowers the reference: ON events only
    late = events["t"] >= seconds / 2 * 1e6  # steady state: every pixel fires with its own period
    expected = rate * math.exp((cov * math.log(10)) ** 2 / 2)  # mean of the log-normal rate
    measured = late.sum() / (h * w * seconds / 2)
    assert measured == pytest.approx(expected, rel=0.03)


def test_shot_noise_rate_matches_its_setting_and_intensity_dependence():
    rate, h, w, seconds = 20.0, 40, 50, 5.0
    cfg = IDEAL.model_copy(update={"shot_noise_rate_hz": rate})
    times = np.arange(0, seconds + 1e-9, 0.005)
    for level in (0.0, 0.7):
        img = np.full((h, w), level, np.float32)
        events = run(EventSimulator(h, w, cfg, seed=11), [img] * len(times), times)
        inten = float(intensity01(torch.tensor(level), cfg.linlog_knee_dn))
        expected = rate * shot_noise_factor(np.array(inten)) * h * w * seconds
        assert abs(len(events) - expected) < 4 * math.sqrt(expected)
        assert abs(events["p"].mean() - 0.5) < 0.05


def test_hot_pixels_fire_on_events_at_their_rate_from_a_fixed_set():
    cfg = IDEAL.model_copy(update={"hot_pixel_fraction": 0.01, "hot_pixel_rate_hz": 50.0})
    h, w, seconds = 40, 50, 4.0
    times = np.arange(0, seconds + 1e-9, 0.005)
    img = np.full((h, w), 0.4, np.float32)
    events = run(EventSimulator(h, w, cfg, seed=3), [img] * len(times), times)
    pixels = np.unique(events["y"].astype(int) * w + events["x"])
    assert len(pixels) == 20 and events["p"].all()
    expected = 20 * 50.0 * seconds
    assert abs(len(events) - expected) < 4 * math.sqrt(expected)


def test_low_pass_delays_a_step_like_an_rc_filter():
    # A bright step (every pixel at inten01 = 1): tau = 1 / (2 pi f_c); lp = L1 - dL exp(-t / tau)
    # crosses k theta at t_k = -tau ln(1 - k theta / dL), whatever the frame interval.
    cfg = IDEAL.model_copy(update={"cutoff_hz": 100.0})
    tau = 1 / (2 * math.pi * 100.0)
    step = 0.9  # the log intensity steps up by 0.9: levels 0.2 .. 0.8 are crossed, 1.0 never
    lo, hi = math.exp(-step), 1.0
    ramp_end = 1e-5  # the step happens within 10 us
    times = np.concatenate([[0.0, ramp_end], ramp_end + np.arange(1, 40) * 4e-3])
    frames = [np.full((1, 1), lo, np.float32)] + [np.full((1, 1), hi, np.float32)] * (len(times) - 1)
    events = run(EventSimulator(1, 1, cfg, seed=0), frames, times)
    predicted = [ramp_end - tau * math.log(1 - 0.2 * k / step) for k in range(1, 5)]
    assert len(events) == 4 and events["p"].all()
    np.testing.assert_allclose(events["t"] * 1e-6, predicted, rtol=0.01, atol=5e-6)


def test_same_seed_same_events_and_seed_matters():
    tex = texture(20, 24)
    frames = [sliding(tex, 24, 0.5 * k) for k in range(20)]
    times = np.arange(20) * 1e-3
    cfg = load_event_config("noisy")
    a, b, c = (run(EventSimulator(20, 24, cfg, seed=s), frames, times) for s in (1, 1, 2))
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


def test_state_dict_resumes_the_stream_exactly():
    tex = texture(20, 24)
    frames = [sliding(tex, 24, 0.5 * k) for k in range(30)]
    times = np.arange(30) * 1e-3
    cfg = load_event_config("noisy")
    full = EventSimulator(20, 24, cfg, seed=4)
    run(full, frames[:15], times[:15])
    state = full.state_dict()
    rest = run(full, frames[15:], times[15:])
    again = EventSimulator(20, 24, cfg, seed=4)
    again.load_state_dict(state)
    assert run(again, frames[15:], times[15:]).tobytes() == rest.tobytes()


def test_threshold_randomisation_is_per_sequence_and_in_range():
    cfg = load_event_config("train")
    drawn = {EventSimulator(2, 2, cfg, seed=s).config.pos_thres for s in range(20)}
    assert len(drawn) == 20 and all(0.15 <= v <= 0.3 for v in drawn)
    assert EventSimulator(2, 2, cfg, seed=3).config == EventSimulator(2, 2, cfg, seed=3).config


@pytest.mark.parametrize(
    ("frame", "t", "match"),
    [
        (np.full((4, 5), np.nan, np.float32), 0.001, "finite and >= 0"),
        (np.full((4, 5), -0.1, np.float32), 0.001, "finite and >= 0"),
        (np.full((5, 4), 0.5, np.float32), 0.001, r"shape \(5, 4\)"),
        (np.full((4, 5), 0.5, np.float32), 0.0, "must increase"),
        (np.full((4, 5), 0.5, np.float32), float("nan"), "finite"),
    ],
)
@pytest.mark.parametrize("passes", ["fused", "torch"])
def test_bad_frames_fail_clearly_and_leave_the_state_as_it_was(frame, t, match, passes):
    sim, clean = (EventSimulator(4, 5, IDEAL, seed=0, passes=passes) for _ in range(2))
    for s in (sim, clean):
        s.step(np.full((4, 5), 0.5, np.float32), 0.0)
    with pytest.raises(EtsimError, match=match):
        sim.step(frame, t)
    brighter = np.full((4, 5), 0.9, np.float32)  # log rises by ln 1.8 = 0.59: 2 ON events per pixel at 0.2
    events = sim.step(brighter, 0.002)
    assert len(events) == 2 * 20 and events["p"].all()
    assert events.tobytes() == clean.step(brighter, 0.002).tobytes()


def test_bad_configs_fail_clearly(tmp_path):
    with pytest.raises(ConfigError, match=r"not a \.yaml file nor a preset"):
        load_event_config("loud")
    bad = tmp_path / "bad.yaml"
    bad.write_text("pos_thres: -0.2\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: pos_thres: .*greater than 0 \(got -0.2\)"):
        load_event_config(bad)
    bad.write_text("refractory_period_s: 0.00000025\n")
    with pytest.raises(ConfigError, match="whole number of microseconds"):
        load_event_config(bad)


@pytest.mark.parametrize("preset", ["default", "clean", "noisy"])
def test_compiled_walk_matches_torch_walk(monkeypatch, preset):
    """The torch passes' compiled walk gives the events of the torch walk that CUDA runs (both on the CPU)."""
    tex = texture(30, 40)
    frames = [sliding(tex, 40, 0.6 * k) for k in range(20)]
    times = np.arange(20) * 1e-3
    cfg = load_event_config(preset)
    a = by_pixel(run(EventSimulator(30, 40, cfg, seed=1, passes="torch"), frames, times))
    monkeypatch.setattr(pixel_model, "compiled_walk", lambda device: False)
    b = by_pixel(run(EventSimulator(30, 40, cfg, seed=1, passes="torch"), frames, times))
    assert len(a) > 200 and len(a) == len(b)
    assert np.array_equal(a[["x", "y", "p"]], b[["x", "y", "p"]])
    assert np.abs(a["t"] - b["t"]).max() <= 1


def test_a_frame_of_more_events_than_the_kernel_buffer_holds_loses_none():
    """A log step of 2.0 at threshold 0.2 fires exactly 10 ON events in every pixel: ten times what the
    kernel's first buffer holds (one event per pixel of a block), so it must retry with larger ones."""
    h, w = 40, 64
    sim = EventSimulator(h, w, IDEAL, seed=0)
    sim.step(np.full((h, w), 0.1, np.float32), 0.0)
    e = sim.step(np.full((h, w), 0.1 * math.exp(2.0), np.float32), 1e-3)
    assert len(e) == 10 * h * w and e["p"].all()
    assert (np.bincount(e["y"].astype(int) * w + e["x"], minlength=h * w) == 10).all()
    # a linear ramp of log by 2.0 over 1 ms crosses k * 0.2 at k * 100 us
    assert set(np.unique(e["t"]).tolist()) == set(range(100, 1001, 100))


def test_events_do_not_depend_on_the_thread_count():
    """The kernel's blocks write to their own slices, so 1 or 2 threads give the same bytes."""
    tex = texture(60, 80)
    frames = [sliding(tex, 80, 0.6 * k) for k in range(12)]
    times = np.arange(12) * 1e-3
    cfg = load_event_config("noisy")
    before = numba.get_num_threads()
    try:
        runs = []
        for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(threads)
            runs.append(run(EventSimulator(60, 80, cfg, seed=4), frames, times))
    finally:
        numba.set_num_threads(before)
    assert len(runs[0]) > 500 and runs[0].tobytes() == runs[1].tobytes()


@pytest.mark.parametrize("preset", ["clean", "default", "noisy", "train"])
def test_fused_pass_gives_the_events_of_the_torch_passes(preset):
    """Same count, pixels and polarities; timestamps to 1 us (the fused pass has its own log and exp)."""
    tex = texture(30, 40, seed=6)
    times = np.arange(30) * 1e-3 + (np.arange(30) % 4) * 2e-4  # uneven intervals
    frames = [sliding(tex, 40, 0.8 * k) for k in range(30)]
    cfg = load_event_config(preset)
    fused, torch_passes = (EventSimulator(30, 40, cfg, seed=2, passes=p) for p in ("fused", "torch"))
    a, b = (by_pixel(run(sim, frames, times)) for sim in (fused, torch_passes))
    assert len(a) == len(b) > 1000
    assert np.array_equal(a[["x", "y", "p"]], b[["x", "y", "p"]])
    assert np.abs(a["t"] - b["t"]).max() <= 1
    sa, sb = fused.state_dict(), torch_passes.state_dict()
    for k in ("lp", "log_prev", "diff"):  # to a few float32 ulps of values up to ln 255
        np.testing.assert_allclose(sa[k], sb[k], rtol=0, atol=4e-6)
    np.testing.assert_allclose(sa["ready"], sb["ready"], rtol=0, atol=0.5)  # dead-time ends, us
    assert sa["rng"].tobytes() == sb["rng"].tobytes()  # the same random draws


def test_fused_pass_resumes_from_a_state_dict_of_the_torch_passes():
    tex = texture(20, 24)
    frames = [sliding(tex, 24, 0.5 * k) for k in range(30)]
    times = np.arange(30) * 1e-3
    cfg = load_event_config("noisy")
    a, b = (EventSimulator(20, 24, cfg, seed=4, passes=p) for p in ("torch", "fused"))
    run(a, frames[:15], times[:15])
    b.load_state_dict(a.state_dict())
    rest_a, rest_b = (by_pixel(run(s, frames[15:], times[15:])) for s in (a, b))
    assert len(rest_a) == len(rest_b) > 100
    assert np.array_equal(rest_a[["x", "y", "p"]], rest_b[["x", "y", "p"]])
    assert np.abs(rest_a["t"] - rest_b["t"]).max() <= 1


def test_fused_log_and_exp_are_within_about_an_ulp_of_float64():
    rng = np.random.default_rng(0)
    x = np.exp(rng.uniform(0, 88, 20000)).astype(np.float32)
    y = -np.concatenate([rng.uniform(0, 1e-3, 5000), rng.uniform(0, 20, 10000), rng.uniform(0, 87, 5000)])
    y = y.astype(np.float32)
    log, exp, expm1 = (np.empty_like(a) for a in (x, y, y))
    _elementwise(x, y, log, exp, expm1)

    def ulps(got: np.ndarray, want: np.ndarray) -> float:
        return float(np.max(np.abs(got - want) / np.spacing(np.abs(want).astype(np.float32))))

    assert ulps(log, np.log(x.astype(np.float64))) <= 1.0
    assert ulps(exp, np.exp(y.astype(np.float64))) <= 1.5
    assert ulps(expm1, np.expm1(y.astype(np.float64))) <= 1.5


@numba.njit
def _elementwise(x, y, log, exp, expm1):
    for i in range(x.shape[0]):
        log[i] = cpu_kernels._log(x[i])
    for i in range(y.shape[0]):
        exp[i], expm1[i] = cpu_kernels._exp_expm1(y[i])


def test_passes_default_to_fused_on_the_cpu_and_follow_the_variable(monkeypatch):
    monkeypatch.delenv(pixel_model.PASSES_ENV, raising=False)
    assert EventSimulator(2, 2, IDEAL, seed=0).passes == "fused"
    monkeypatch.setenv(pixel_model.PASSES_ENV, "torch")
    assert EventSimulator(2, 2, IDEAL, seed=0).passes == "torch"
    assert EventSimulator(2, 2, IDEAL, seed=0, passes="fused").passes == "fused"
    monkeypatch.setenv(pixel_model.PASSES_ENV, "fast")
    with pytest.raises(EtsimError, match=r"ETSIM_PIXEL_PASSES must be one of fused, torch, got 'fast'"):
        EventSimulator(2, 2, IDEAL, seed=0)
    with pytest.raises(EtsimError, match="passes must be one of"):
        EventSimulator(2, 2, IDEAL, seed=0, passes="numba")
    with pytest.raises(EtsimError, match="CPU only, not on cuda"):
        EventSimulator(2, 2, IDEAL, seed=0, device="cuda", passes="fused")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_matches_cpu():
    tex = texture(30, 40)
    frames = [sliding(tex, 40, 0.6 * k) for k in range(20)]
    times = np.arange(20) * 1e-3
    cfg = load_event_config("default")
    a = by_pixel(run(EventSimulator(30, 40, cfg, seed=1), frames, times))
    b = by_pixel(run(EventSimulator(30, 40, cfg, seed=1, device="cuda"), frames, times))
    assert len(a) == len(b)
    assert np.abs(a["t"] - b["t"]).max() <= 1
