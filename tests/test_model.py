"""E-TraMamba: parameter counts of the paper's sizes, scan-direction equivariance, learning, checkpoints."""

from __future__ import annotations

import itertools

import pytest
import torch

import etsim.data.patches as patches_module
from etsim.errors import ConfigError, EtsimError
from etsim.models.config import ModelConfig, load_model_config
from etsim.models.etramamba import ETraMamba, Prediction, WindowInputs, count_parameters
from etsim.models.loss import LossWeights, Targets, track_loss
from etsim.models.mamba import Mamba, bidirectional
from etsim.models.refinement import MambaGroup
from etsim.train.checkpoint import load_model, save_checkpoint

#: Parameters of one Mamba block at d_model 256, d_state 32, d_conv 4, expand 2 (notes/mamba.md §1).
MAMBA_BLOCK_PARAMS = 462_336

TINY = {
    "d_model": 16,
    "d_state": 4,
    "groups": 1,
    "cnn_channels": (8, 16),
    "cnn_strides": (2, 2),
    "corr_hidden": 16,
    "pos_hidden": 16,
    "fusion_hidden": 32,
    "head_hidden": 16,
    "affine_hidden": 8,
    "patch_size": 15,
}


def _conv_cnn(c_in: int) -> int:
    """Parameters of the paper's patch CNN with ``c_in`` input channels: three bias-free 3x3 convs + BN."""
    widths = [c_in, 64, 128, 256]
    return sum(9 * a * b + 2 * b for a, b in itertools.pairwise(widths))


def _mlp(*sizes: int) -> int:
    return sum(a * b + b for a, b in itertools.pairwise(sizes))


@pytest.mark.parametrize("name", ["paper_mono", "paper_stereo"])
def test_paper_parameter_count(name):
    cfg = load_model_config(name)
    model = ETraMamba(cfg)
    stereo = cfg.stereo
    expected = (
        8 * MAMBA_BLOCK_PARAMS  # 2 groups x 4 directions
        + 2 * 256  # one RMSNorm per group
        + _conv_cnn(10 if stereo else 11)
        + _conv_cnn(1)  # reference template CNN
        + _mlp(256, 64, 4)  # affine predictor
        + _mlp(3 if stereo else 4, 128, 256)  # correlation
        + _mlp(2, 128, 256)  # position
        + (_mlp(512, 256, 256) if stereo else _mlp(768, 512, 256))  # fusion
        + 2 * _mlp(256, 128, 31)  # x, y
        + (_mlp(256, 128, 193) if stereo else _mlp(256, 128, 1))  # disparity or depth
        + _mlp(256, 128, 1)  # confidence
    )
    n = count_parameters(model)
    print(f"{name}: {n:,} parameters")
    assert n == expected
    assert n == {"paper_mono": 5_193_860, "paper_stereo": 4_889_988}[name]  # pinned
    mamba = sum(count_parameters(m) for m in model.modules() if isinstance(m, Mamba))
    assert mamba == 8 * MAMBA_BLOCK_PARAMS


def _group(d: int = 8, seed: int = 0) -> MambaGroup:
    torch.manual_seed(seed)
    cfg = ModelConfig(d_model=d, d_state=4, d_conv=3)
    group = MambaGroup(cfg).double()
    with torch.no_grad():  # a non-trivial norm weight, so the test sees it
        group.norm.weight.uniform_(0.5, 1.5)
    return group


def _swapped(group: MambaGroup, a: str, b: str) -> MambaGroup:
    """A copy of ``group`` with the parameters of directions ``a`` and ``b`` exchanged."""
    other = _group()
    state = group.state_dict()
    swapped = {}
    for key, value in state.items():
        if key.startswith(f"scans.{a}."):
            key = key.replace(f"scans.{a}.", f"scans.{b}.")
        elif key.startswith(f"scans.{b}."):
            key = key.replace(f"scans.{b}.", f"scans.{a}.")
        swapped[key] = value
    other.load_state_dict(swapped)
    return other


@pytest.mark.parametrize(
    ("axis", "a", "b"), [(1, "time_forward", "time_backward"), (2, "points_forward", "points_backward")]
)
def test_group_is_equivariant_to_flips(axis, a, b):
    """Flipping time (or points) and swapping that axis's forward and backward modules flips the output."""
    group = _group()
    x = torch.randn(2, 5, 7, 8, dtype=torch.float64)
    y = group(x)
    y_flipped = _swapped(group, a, b)(x.flip(axis))
    torch.testing.assert_close(y_flipped, y.flip(axis), atol=1e-12, rtol=0)
    # without the swap the output is not equivariant: the directions are really different modules
    assert not torch.allclose(group(x.flip(axis)), y.flip(axis), atol=1e-6)


def test_bidirectional_equals_two_separate_scans():
    torch.manual_seed(1)
    f, b = Mamba(8, d_state=4).double(), Mamba(8, d_state=4).double()
    x = torch.randn(3, 6, 8, dtype=torch.float64)
    y_f, y_b = bidirectional(f, b, x)
    torch.testing.assert_close(y_f, f(x), atol=1e-12, rtol=0)
    torch.testing.assert_close(y_b, b(x.flip(1)).flip(1), atol=1e-12, rtol=0)


def _window(cfg: ModelConfig, B=2, T=6, N=5, H=40, W=48, seed=0) -> tuple[WindowInputs, Targets]:
    """A synthetic window: blobs of events move by a known shift per step; targets are the true positions."""
    g = torch.Generator().manual_seed(seed)
    start = torch.rand(B, N, 2, generator=g) * torch.tensor([W - 20.0, H - 20.0]) + 10
    velocity = torch.tensor([1.0, 0.5])
    steps = torch.arange(T, dtype=torch.float32)[None, :, None, None]
    xy = start[:, None] + steps * velocity
    rows, cols = torch.arange(H, dtype=torch.float32), torch.arange(W, dtype=torch.float32)
    yy, xx = torch.meshgrid(rows, cols, indexing="ij")
    dx = xx[None, None, None] - xy[..., 0, None, None]
    d2 = dx**2 + (yy[None, None, None] - xy[..., 1, None, None]) ** 2
    blobs = torch.exp(-d2 / 8).amax(dim=2)  # (B, T, H, W)
    events = blobs[:, :, None].expand(B, T, cfg.event_channels, H, W).contiguous()
    K = torch.tensor([[50.0, 0, (W - 1) / 2], [0, 50.0, (H - 1) / 2], [0, 0, 1]]).expand(B, 3, 3)
    depth_m = torch.full((B, T, N), 2.0)
    disparity = 50.0 * 0.1 / depth_m
    inp = WindowInputs(
        events=events,
        ref_gray=blobs[:, :1],
        queries=xy[:, 0],
        xy=xy[:, :1].expand(B, T, N, 2).contiguous(),
        intrinsics=K,
        depth=torch.full((B, T, 1, H, W), (2.0 - 0.9) / (50 - 0.9)),
        events_right=events,
        disparity=disparity + 0.5,
        baseline=torch.full((B,), 0.1),
    )
    u = (xy[..., 0] - K[0, 0, 2]) / 50.0 * 2.0
    v = (xy[..., 1] - K[0, 1, 2]) / 50.0 * 2.0
    xyz = torch.stack([u, v, depth_m], dim=-1)
    z = disparity if cfg.stereo else depth_m
    return inp, Targets(xy, z, xyz, torch.ones(B, T, N, dtype=torch.bool))


@pytest.mark.parametrize("mode", ["mono_depth", "stereo"])
@pytest.mark.parametrize("backbone", ["mamba", "transformer"])
def test_one_step_lowers_the_loss(mode, backbone):
    torch.manual_seed(0)
    cfg = ModelConfig(mode=mode, backbone=backbone, attention_heads=2, **TINY)
    model = ETraMamba(cfg)
    inp, tgt = _window(cfg)
    opt = torch.optim.SGD(model.parameters(), lr=1e-3)
    loss0, _ = track_loss(model(inp), tgt)
    opt.zero_grad()
    loss0.backward()
    opt.step()
    loss1, _ = track_loss(model(inp), tgt)
    assert float(loss1.detach()) < float(loss0.detach())


@pytest.mark.parametrize("mode", ["mono_depth", "stereo"])
def test_inference_fast_paths_equal_the_training_paths(mode, monkeypatch):
    """Eval without gradients (compiled patch sampler and scan, BatchNorm folded) gives training-path values.

    The reference is the same eval model forced onto grid_sample, the pure-torch scan (grouped
    bidirectional calls) and its unfolded Conv-BatchNorm-ReLU stages.
    """
    torch.manual_seed(0)
    cfg = ModelConfig(mode=mode, **TINY).model_copy(update={"iterations": 2})
    model = ETraMamba(cfg).double()
    with torch.no_grad():  # non-trivial BatchNorm statistics, so folding them is tested
        for bn in (m for m in model.modules() if isinstance(m, torch.nn.BatchNorm2d)):
            bn.running_mean.uniform_(-0.2, 0.2)
            bn.running_var.uniform_(0.5, 1.5)
    model.eval()
    inp, _ = _window(cfg)
    inp = WindowInputs(**{k: v.double() if torch.is_tensor(v) else v for k, v in vars(inp).items()})
    with torch.inference_mode():
        fast = model(inp)
    monkeypatch.setattr(patches_module, "compiled_sampling", lambda *args: False)
    monkeypatch.setenv("ETSIM_SCAN_BACKEND", "fast")
    for cnn in (model.patch_cnn, model.ref_cnn):  # the unfolded Conv-BN-ReLU stages
        monkeypatch.setattr(cnn, "_folded", cnn.net)
    slow = model(inp)
    for a, b in zip(fast, slow, strict=True):
        for key in ("xy", "depth", "confidence"):
            torch.testing.assert_close(getattr(a, key), getattr(b, key).detach(), atol=1e-9, rtol=0)


def test_overfits_two_windows():
    """Trained on two fixed windows, the 2D error falls far below the zero-motion start."""
    torch.manual_seed(0)
    cfg = ModelConfig(mode="mono_depth", **TINY)
    model = ETraMamba(cfg)
    inp, tgt = _window(cfg, B=2, T=6, N=4)
    start = float((inp.xy - tgt.xy).norm(dim=-1).mean())
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    for _ in range(60):
        loss, terms = track_loss(model(inp), tgt)
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    with torch.no_grad():
        epe = float((model(inp)[-1].xy - tgt.xy).norm(dim=-1).mean())
    assert start > 2.0
    assert epe < 0.25 * start, (start, epe, terms)


def test_the_motion_term_is_the_l1_error_of_each_visible_steps_motion():
    """A track offset by a constant costs no motion term; one following each 1 px step 0.8 px costs 0.2.

    Truth x = 0, 1, 2, 3 px; the 4th step is not visible, so only the steps 0-1 and 1-2 count.
    """
    truth = torch.tensor([0.0, 1.0, 2.0, 3.0]).reshape(1, 4, 1, 1) * torch.tensor([1.0, 0.0])
    visible = torch.tensor([True, True, True, False]).reshape(1, 4, 1)
    tgt = Targets(truth, torch.ones(1, 4, 1), torch.ones(1, 4, 1, 3), visible)

    def motion_term(xy: torch.Tensor) -> float:
        pred = Prediction(xy, torch.ones(1, 4, 1), torch.ones(1, 4, 1, 3), torch.zeros(1, 4, 1))
        with_term, terms = track_loss([pred], tgt, LossWeights(motion=1.0))
        without, _ = track_loss([pred], tgt)
        assert float(with_term - without) == pytest.approx(terms["loss_motion"], abs=1e-6)
        return terms["loss_motion"]

    assert motion_term(truth + torch.tensor([5.0, -2.0])) == pytest.approx(0.0, abs=1e-6)
    assert motion_term(truth * 0.8) == pytest.approx(0.2, abs=1e-6)
    lagging = truth.clone()
    lagging[:, 3] = 100.0  # the invisible step's motion is not scored
    assert motion_term(lagging * 0.8) == pytest.approx(0.2, abs=1e-6)


def test_checkpoint_round_trip(tmp_path):
    torch.manual_seed(0)
    cfg = ModelConfig(mode="stereo", **TINY)
    model = ETraMamba(cfg).eval()
    inp, _ = _window(cfg)
    path = save_checkpoint(
        tmp_path / "m.pt", {"model": model.state_dict(), "model_config": cfg.model_dump(mode="json")}
    )
    loaded, _ = load_model(path)
    assert loaded.cfg == cfg
    with torch.no_grad():
        a, b = model(inp)[-1], loaded(inp)[-1]
    torch.testing.assert_close(a.xy, b.xy, atol=0, rtol=0)
    torch.testing.assert_close(a.disparity, b.disparity, atol=0, rtol=0)
    torch.load(path, weights_only=True)  # loadable without pickled code


def test_checkpoint_errors(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(EtsimError, match="not a readable checkpoint"):
        load_model(bad)
    with pytest.raises(EtsimError, match="no such checkpoint"):
        load_model(tmp_path / "missing.pt")
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(EtsimError, match=r"format 'other'"):
        load_model(tmp_path / "other.pt")
    cfg = ModelConfig(**TINY)
    wrong = ModelConfig(**{**TINY, "d_model": 24})
    save_checkpoint(
        tmp_path / "w.pt",
        {"model": ETraMamba(wrong).state_dict(), "model_config": cfg.model_dump(mode="json")},
    )
    with pytest.raises(EtsimError, match="do not fit"):
        load_model(tmp_path / "w.pt")


def test_config_errors():
    with pytest.raises(ConfigError, match="window must be even"):
        _validate({"window": 11})
    with pytest.raises(ConfigError, match="cnn_strides has 2 entries"):
        _validate({"cnn_strides": [1, 1]})
    with pytest.raises(ConfigError, match="unknown key 'hidden'"):
        _validate({"hidden": 3})
    with pytest.raises(ConfigError, match=r"not a \.yaml file nor a preset"):
        load_model_config("huge")


def _validate(data: dict) -> ModelConfig:
    from etsim.config import validate

    return validate(ModelConfig, data, "test.yaml")


def test_missing_inputs_are_named():
    cfg = ModelConfig(mode="stereo", **TINY)
    inp, _ = _window(cfg)
    inp.events_right = None
    with pytest.raises(EtsimError, match="stereo model needs events_right"):
        ETraMamba(cfg)(inp)
    inp, _ = _window(cfg)
    inp.queries = inp.queries[:, :2]
    with pytest.raises(EtsimError, match="queries must be"):
        ETraMamba(cfg)(inp)


def test_preset_names_are_the_yaml_files_of_the_folder(tmp_path, monkeypatch):
    import etsim.config

    (tmp_path / "train").mkdir()
    for name in ("b_stage.yaml", "a_stage.yaml", "notes.md", "c.yml.bak"):
        (tmp_path / "train" / name).write_text("epochs: 1\n")
    monkeypatch.setattr(etsim.config, "data_dir", lambda name: tmp_path)
    assert etsim.config.preset_names("train") == ("a_stage", "b_stage")


@pytest.mark.parametrize(
    ("module", "loader"),
    [
        ("etsim.models.config", "load_model_config"),
        ("etsim.train.config", "load_train_config"),
        ("etsim.events.config", "load_event_config"),
    ],
)
def test_every_bundled_preset_validates(module, loader):
    import importlib

    mod = importlib.import_module(module)
    assert len(mod.PRESETS) >= 4
    for name in mod.PRESETS:
        getattr(mod, loader)(name)


@pytest.mark.parametrize(
    "dx, dy, pool", [(0, 0, 2), (4, -2, 2), (-6, 6, 2), (2, -1, 1), (-3, 3, 1), (6, -3, 3), (-9, 9, 3)]
)
def test_shift_correlation_peaks_where_the_structure_moved(dx, dy, pool):
    """A random texture moved by (dx, dy) px between two steps peaks at (dx, dy) / pool cells."""
    from etsim.models.tokens import shift_correlation

    texture = torch.rand(2, 60, 60, generator=torch.Generator().manual_seed(0))
    patches = torch.zeros(1, 2, 1, 2, 31, 31)
    patches[0, 0, 0] = texture[:, 14:45, 14:45]
    patches[0, 1, 0] = texture[:, 14 - dy : 45 - dy, 14 - dx : 45 - dx]  # content at p moves to p + (dx, dy)
    corr = shift_correlation(patches, radius=3, pool=pool).reshape(2, 7, 7)
    iy, ix = divmod(int(corr[1].argmax()), 7)
    assert (ix - 3, iy - 3) == (dx // pool, dy // pool)
    assert abs(float(corr[0, 3, 3]) - 1.0) < 0.05  # step 0 against itself: its own energy at no shift


@pytest.mark.parametrize("error, pool", [(0, 1), (3, 1), (-2, 1), (4, 2), (-6, 2)])
def test_stereo_correlation_peaks_at_minus_the_disparity_error(error, pool):
    """A right patch read at a disparity ``error`` px below the truth holds the left content shifted by
    ``error`` px (right(c) = left(c + error)): the row correlation peaks at shift -error / pool cells."""
    from etsim.models.tokens import stereo_correlation

    texture = torch.rand(2, 31, 60, generator=torch.Generator().manual_seed(1))
    left = texture[None, None, None, :, :, 14:45]  # (1, 1, 1, C, 31, 31)
    right = texture[None, None, None, :, :, 14 + error : 45 + error]
    corr = stereo_correlation(left, right, radius=4, pool=pool).reshape(9)
    assert int(corr.argmax()) - 4 == -error // pool
    assert float(corr.max()) > 0.8


def test_stereo_shifts_need_the_stereo_mode():
    with pytest.raises(ValueError, match=r"stereo correlation \(radius 2, pool 1\) needs the stereo mode"):
        ModelConfig(mode="mono_depth", stereo_shifts=((2, 1),))


@pytest.mark.parametrize(("radius", "pool"), [(4, 4), (0, 1), (16, 1)])
def test_shift_scales_without_overlap_are_refused(radius, pool):
    with pytest.raises(ValueError, match=rf"shift correlation \(radius {radius}, pool {pool}\) needs"):
        ModelConfig(shift_radius=3, extra_shifts=((radius, pool),))


def test_a_blank_disparity_head_returns_its_prior_when_the_prior_is_narrow():
    """With zero logits the disparity head's output is the mean of its prior over the bins [0, 192]: a
    1 px prior returns the current disparity (2 px for a point 8 m away here), a 4 px one, cut at 0,
    moves it up by itself (why small-disparity configs set ``disparity_prior_px: 1``)."""
    from etsim.models.heads import BinHead

    head = BinHead(8, 8, 193, 0.0, 192.0)
    torch.nn.init.zeros_(head.net[-1].weight)
    torch.nn.init.zeros_(head.net[-1].bias)
    tokens = torch.randn(3, 8)
    prior = torch.tensor([2.0, 5.0, 50.3])
    with torch.no_grad():
        narrow = head(tokens, prior=prior, prior_sigma=1.0)
        wide = head(tokens, prior=prior, prior_sigma=4.0)
    torch.testing.assert_close(narrow, prior, atol=0.02, rtol=0)
    assert float(wide[0] - prior[0]) > 1.5 and abs(float(wide[2] - prior[2])) < 0.02
