"""The Mamba block: mamba_simple's parameters and init, step == forward, causality, backends, decay groups."""

from __future__ import annotations

import contextlib
import dataclasses

import pytest
import torch
import torch.nn.functional as F

from etsim.errors import EtsimError
from etsim.models.mamba import Mamba, ResidualMamba, no_weight_decay_names, param_groups
from etsim.models.selective_scan import _mamba_ssm_scan

MAMBA_SIMPLE_SHAPES = {  # d_model=256, d_state=32, d_conv=4, expand=2 (notes/mamba.md §1)
    "in_proj.weight": (1024, 256),
    "conv1d.weight": (512, 1, 4),
    "conv1d.bias": (512,),
    "x_proj.weight": (80, 512),
    "dt_proj.weight": (512, 16),
    "dt_proj.bias": (512,),
    "A_log": (512, 32),
    "D": (512,),
    "out_proj.weight": (256, 512),
}


def small_block(cls=Mamba, backend="fast", seed=0):
    """A float64 block with every parameter perturbed off its init (D and the conv bias included)."""
    torch.manual_seed(seed)
    block = cls(16, d_state=8, d_conv=4, expand=2, backend=backend).double()
    with torch.no_grad():
        for p in block.parameters():
            p.add_(0.1 * torch.randn_like(p))
    return block


def test_parameters_and_init_match_mamba_simple():
    torch.manual_seed(0)
    block = Mamba(256)
    shapes = {n: tuple(p.shape) for n, p in block.named_parameters()}
    assert shapes == MAMBA_SIMPLE_SHAPES
    assert sum(p.numel() for p in block.parameters()) == 462_336
    assert block.dt_rank == 16 and block.d_inner == 512
    dt = F.softplus(block.dt_proj.bias.double())
    assert dt.min() >= 1e-3 * (1 - 1e-6) and dt.max() <= 1e-1 * (1 + 1e-6)
    assert dt.min() < 2e-3 and dt.max() > 5e-2  # log-uniform over the whole range
    assert block.dt_proj.weight.abs().max() <= 0.25 and block.dt_proj.weight.abs().max() > 0.24
    torch.testing.assert_close(-torch.exp(block.A_log), -torch.arange(1.0, 33).repeat(512, 1))
    assert torch.equal(block.D, torch.ones(512))
    assert block.A_log._no_weight_decay and block.D._no_weight_decay and block.dt_proj.bias._no_reinit
    assert block.in_proj.bias is None and block.out_proj.bias is None and block.x_proj.bias is None
    assert (block.conv1d.padding, block.conv1d.groups) == ((3,), 512)


@pytest.mark.parametrize("cls", [Mamba, ResidualMamba])
def test_step_equals_forward(cls):
    block = small_block(cls)
    h = torch.randn(3, 9, 16, dtype=torch.float64)
    whole = block(h)
    state = block.allocate_state(3)
    steps = []
    for t in range(h.shape[1]):
        before = dataclasses.replace(state, conv=state.conv.clone(), ssm=state.ssm.clone())
        y_t, new_state = block.step(h[:, t], state)
        assert torch.equal(state.conv, before.conv) and torch.equal(state.ssm, before.ssm)  # not mutated
        steps.append(y_t)
        state = new_state
    torch.testing.assert_close(torch.stack(steps, 1), whole, atol=1e-10, rtol=0)


def test_compiled_forward_equals_token_by_token_steps():
    """Inference (no gradients) takes the compiled CPU scan; it still equals the recurrence step by step."""
    block = small_block(ResidualMamba, backend="auto")
    h = torch.randn(3, 9, 16, dtype=torch.float64)
    with torch.no_grad():
        whole, state, steps = block(h), block.allocate_state(3), []
        for t in range(h.shape[1]):
            y_t, state = block.step(h[:, t], state)
            steps.append(y_t)
    torch.testing.assert_close(torch.stack(steps, 1), whole, atol=1e-10, rtol=0)


@pytest.mark.parametrize("compiled", [False, True])
def test_causal_conv_equals_the_depthwise_conv1d(compiled):
    """The taps (training) and the compiled loop (inference) both convolve the first Di channels."""
    block = small_block()
    xz = torch.randn(2, 7, 2 * block.d_inner, dtype=torch.float64)
    expected = block.conv1d(xz[..., : block.d_inner].transpose(1, 2))[..., :7].transpose(1, 2)
    with torch.no_grad() if compiled else contextlib.nullcontext():
        got = block.causal_conv(xz)
    assert got.requires_grad != compiled
    torch.testing.assert_close(got, expected, atol=1e-12, rtol=0)


def test_output_is_causal():
    block = small_block()
    x = torch.randn(1, 7, 16, dtype=torch.float64, requires_grad=True)
    y = block(x)
    for t in range(x.shape[1]):
        (grad,) = torch.autograd.grad(y[0, t].sum(), x, retain_graph=True)
        assert torch.all(grad[0, t + 1 :] == 0), t
        assert grad[0, : t + 1].abs().sum() > 0, t


def test_fast_and_ref_backends_agree_with_gradients():
    results = []
    for backend in ("ref", "fast"):
        block = small_block(ResidualMamba, backend=backend)
        x = torch.randn(4, 12, 16, dtype=torch.float64, generator=torch.Generator().manual_seed(3))
        x.requires_grad_(True)
        y = block(x)
        (y * torch.cos(y)).sum().backward()
        results.append([y, x.grad, *(p.grad for p in block.parameters())])
    for a, b in zip(*results, strict=True):
        torch.testing.assert_close(a, b, atol=1e-10, rtol=1e-10)


def test_float32_block_matches_float64():
    block64 = small_block()
    block32 = small_block().float()
    x = torch.randn(2, 12, 16, dtype=torch.float64)
    torch.testing.assert_close(block32(x.float()).double(), block64(x), atol=1e-5, rtol=1e-5)


def test_weight_decay_groups():
    block = ResidualMamba(16, d_state=8)
    names = no_weight_decay_names(block)
    assert names == {"norm.weight", "mixer.conv1d.bias", "mixer.dt_proj.bias", "mixer.A_log", "mixer.D"}
    decay, no_decay = param_groups(block, 0.1)
    assert decay["weight_decay"] == 0.1 and no_decay["weight_decay"] == 0.0
    by_id = {id(p): n for n, p in block.named_parameters()}
    assert {by_id[id(p)] for p in no_decay["params"]} == names
    assert len(decay["params"]) + len(no_decay["params"]) == len(by_id)
    assert block.mixer.A_log.dim() == 2  # excluded by its _no_weight_decay mark, not by its rank


def test_bad_shapes_are_errors():
    block = Mamba(16, d_state=8)
    with pytest.raises(EtsimError, match=r"\(2, 5, 8\)"):
        block(torch.zeros(2, 5, 8))
    with pytest.raises(EtsimError, match=r"\(2, 5, 16\)"):
        block.step(torch.zeros(2, 5, 16), block.allocate_state(2))
    with pytest.raises(EtsimError, match=r"\(3, 32, 4\)"):
        block.step(torch.zeros(2, 16), block.allocate_state(3))


def test_allocate_state_shapes():
    state = Mamba(16, d_state=8, d_conv=3).double().allocate_state(5)
    assert state.conv.shape == (5, 32, 3) and state.ssm.shape == (5, 32, 8)
    assert state.conv.dtype == torch.float64 and not state.conv.any() and not state.ssm.any()


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_block_matches_cpu():
    block = small_block().float()
    x = torch.randn(3, 12, 16)
    cpu = block(x)
    block.cuda()
    torch.testing.assert_close(block(x.cuda()).cpu(), cpu, atol=1e-5, rtol=1e-5)
    if _mamba_ssm_scan() is not None:
        block.backend = "cuda"
        torch.testing.assert_close(block(x.cuda()).cpu(), cpu, rtol=6e-4, atol=2e-3)
