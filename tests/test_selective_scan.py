"""The fast and compiled selective scans against mamba_ssm's reference: values, state, gradients, dispatch."""

from __future__ import annotations

import ast
import itertools
import re
from pathlib import Path

import numba
import pytest
import torch

import etsim.models.selective_scan as ss
from etsim.errors import EtsimError
from etsim.models.selective_scan import SelectiveScanFn, scan_backend, selective_scan

OPTION_NAMES = ("D", "z", "delta_bias", "softplus", "grouped", "last")
ALL_OPTIONS = [
    dict(zip(OPTION_NAMES, flags, strict=True)) for flags in itertools.product((False, True), repeat=6)
]


def make_inputs(bt, di, n, length, opts, dtype=torch.float64, seed=0, device="cpu"):
    """Random scan inputs (all requiring grad) in mamba_ssm's layout; decays below 1 keep values O(1)."""
    g = torch.Generator().manual_seed(seed)

    def rnd(*shape, scale=1.0, shift=0.0):
        return (torch.randn(*shape, generator=g, dtype=torch.float64) * scale + shift).to(device, dtype)

    bc_shape = (bt, 2, n, length) if opts["grouped"] else (bt, n, length)
    if opts["softplus"]:
        delta = rnd(bt, di, length, scale=0.7, shift=-0.5)
    else:
        delta = (torch.rand(bt, di, length, generator=g, dtype=torch.float64) * 0.6 + 0.05).to(device, dtype)
    kw = {
        "D": rnd(di) if opts["D"] else None,
        "z": rnd(bt, di, length) if opts["z"] else None,
        "delta_bias": rnd(di, scale=0.05, shift=0.1) if opts["delta_bias"] else None,
    }
    A = -(torch.rand(di, n, generator=g, dtype=torch.float64) * 2 + 0.1).to(device, dtype)
    args = [rnd(bt, di, length), delta, A, rnd(*bc_shape), rnd(*bc_shape)]
    for t in [*args, *kw.values()]:
        if t is not None:
            t.requires_grad_(True)
    return args, kw


def run(args, kw, opts, backend):
    """Outputs and gradients of a fixed random loss (covering the last state when returned)."""
    res = selective_scan(
        *args, **kw, delta_softplus=opts["softplus"], return_last_state=opts["last"], backend=backend
    )
    out, last = res if opts["last"] else (res, None)
    g = torch.Generator().manual_seed(1)
    loss = (out * torch.randn(out.shape, generator=g, dtype=torch.float64).to(out)).sum()
    if last is not None:
        loss = loss + (last * torch.randn(last.shape, generator=g, dtype=torch.float64).to(last)).sum()
    inputs = [t for t in [*args, *kw.values()] if t is not None]
    grads = torch.autograd.grad(loss, inputs)
    return [out, *([] if last is None else [last]), *grads]


@pytest.mark.parametrize("bt", [1, 3])
@pytest.mark.parametrize("length", [1, 2, 3, 5, 12, 17])
def test_fast_matches_ref_float64_all_options(bt, length):
    for opts in ALL_OPTIONS:
        args, kw = make_inputs(bt, 8, 4, length, opts)
        ref, fast = run(args, kw, opts, "ref"), run(args, kw, opts, "fast")
        for i, (a, b) in enumerate(zip(fast, ref, strict=True)):
            assert a.dtype == b.dtype and a.shape == b.shape, (opts, i)
            torch.testing.assert_close(
                a, b, atol=1e-10, rtol=0, msg=lambda m, o=opts, k=i: f"{o} item {k}: {m}"
            )


@pytest.mark.parametrize("full", [False, True])
def test_gradcheck(full):
    opts = dict.fromkeys(OPTION_NAMES, full)
    args, kw = make_inputs(2, 4, 3, 4, opts)

    def fn(u, delta, A, B, C, *rest):
        D, z, delta_bias = rest if full else (None, None, None)
        out, last = SelectiveScanFn.apply(u, delta, A, B, C, D, z, delta_bias, full)
        return out, last

    inputs = [t for t in [*args, *kw.values()] if t is not None]
    assert torch.autograd.gradcheck(fn, inputs)


def test_fast_float32_matches_float64_ref():
    opts = dict.fromkeys(OPTION_NAMES, True)
    args64, kw64 = make_inputs(3, 8, 4, 12, opts)
    args32, kw32 = make_inputs(3, 8, 4, 12, opts, dtype=torch.float32)
    ref = run(args64, kw64, opts, "ref")
    fast = run(args32, kw32, opts, "fast")
    assert fast[0].dtype == torch.float32 and fast[1].dtype == torch.float32
    for a, b in zip(fast, ref, strict=True):
        torch.testing.assert_close(a.double(), b, atol=1e-5, rtol=1e-5)


def test_bfloat16_inputs_run_in_float32_and_return_their_dtype():
    opts = dict.fromkeys(OPTION_NAMES, True)
    args, kw = make_inputs(2, 8, 4, 5, opts, dtype=torch.bfloat16)
    ref, fast = run(args, kw, opts, "ref"), run(args, kw, opts, "fast")
    assert fast[0].dtype == torch.bfloat16 and fast[1].dtype == torch.float32
    assert all(g.dtype == torch.bfloat16 for g in fast[2:])
    for a, b in zip(fast, ref, strict=True):
        torch.testing.assert_close(a.float(), b.float(), atol=3e-2, rtol=3e-2)


@pytest.mark.parametrize("backend", ["ref", "fast"])
def test_large_delta_and_strong_decay_stay_finite(backend):
    # softplus(30) * 32 makes exp(delta A) underflow to 0: a cumsum / log-space scan would divide by it.
    bt, di, n, length = 2, 4, 32, 12
    u = torch.randn(bt, di, length, requires_grad=True)
    delta = (30 + torch.randn(bt, di, length)).requires_grad_(True)
    A = (-torch.arange(1.0, n + 1).repeat(di, 1)).requires_grad_(True)
    B, C = torch.randn(bt, n, length, requires_grad=True), torch.randn(bt, n, length, requires_grad=True)
    out, last = selective_scan(
        u, delta, A, B, C, delta_softplus=True, return_last_state=True, backend=backend
    )
    (out.sum() + last.sum()).backward()
    for t in (out, last, u.grad, delta.grad, A.grad, B.grad, C.grad):
        assert torch.isfinite(t).all()


def saved_sizes(fn):
    """Number of elements of every tensor autograd saves while fn() builds its graph."""
    sizes = []

    def pack(t):
        sizes.append(t.numel())
        return t

    with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t):
        fn()
    return sizes


def test_fast_scan_saves_only_its_inputs():
    opts = dict.fromkeys(OPTION_NAMES, True)
    bt, di, n, length = 2, 8, 16, 12
    args, kw = make_inputs(bt, di, n, length, opts)
    kwargs = {**kw, "delta_softplus": True, "return_last_state": True}
    fast = saved_sizes(lambda: selective_scan(*args, **kwargs, backend="fast"))
    ref = saved_sizes(lambda: selective_scan(*args, **kwargs, backend="ref"))
    state_sized = bt * di * length * n
    assert max(ref) >= state_sized  # the probe sees (Bt, Di, L, N) tensors when they are kept
    assert sorted(fast) == sorted(t.numel() for t in [*args, *kw.values()])
    assert max(fast) < state_sized


def test_dispatch_and_env_override(monkeypatch):
    u, A = torch.zeros(1, 2, 3), torch.zeros(2, 4)
    monkeypatch.delenv(ss.BACKEND_ENV, raising=False)
    assert scan_backend(u, A) == "fast"
    monkeypatch.setenv(ss.BACKEND_ENV, "ref")
    assert scan_backend(u, A) == "ref"
    assert scan_backend(u, A, "fast") == "fast"  # an explicit backend wins over the environment
    calls = []
    monkeypatch.setattr(ss, "selective_scan_ref", lambda *a: calls.append(a) or a[0])
    selective_scan(u, u, A, torch.zeros(1, 4, 3), torch.zeros(1, 4, 3))
    assert len(calls) == 1
    monkeypatch.setenv(ss.BACKEND_ENV, "triton")
    with pytest.raises(EtsimError, match="triton"):
        scan_backend(u, A)
    with pytest.raises(EtsimError, match="pscan"):
        scan_backend(u, A, "pscan")
    if not torch.cuda.is_available():
        with pytest.raises(EtsimError, match="cpu"):
            scan_backend(u, A, "cuda")


def test_mamba_ssm_is_not_imported_at_module_level():
    tree = ast.parse(Path(ss.__file__).read_text())
    top = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)]
    names = [a.name for n in top if isinstance(n, ast.Import) for a in n.names]
    names += [n.module for n in top if isinstance(n, ast.ImportFrom)]
    assert not [m for m in names if m and m.startswith("mamba_ssm")]


@pytest.mark.parametrize(
    ("name", "bad", "shown"),
    [
        ("B", torch.zeros(2, 5, 3), "(2, 5, 3)"),
        ("C", torch.zeros(2, 3, 4, 3), "(2, 3, 4, 3)"),  # G = 3 does not divide Di = 8
        ("D", torch.zeros(7), "(7,)"),
        ("z", torch.zeros(2, 8, 4), "(2, 8, 4)"),
        ("delta_bias", torch.zeros(8, 1), "(8, 1)"),
        ("A", torch.zeros(4, 4), "(4, 4)"),
    ],
)
def test_shape_errors_name_the_input(name, bad, shown):
    kw = {
        "u": torch.zeros(2, 8, 3),
        "delta": torch.zeros(2, 8, 3),
        "A": torch.zeros(8, 4),
        "B": torch.zeros(2, 4, 3),
        "C": torch.zeros(2, 4, 3),
        name: bad,
    }
    with pytest.raises(EtsimError, match=rf"{name} .*{re.escape(shown)}"):
        selective_scan(**kw)


def test_empty_sequence_is_an_error():
    with pytest.raises(EtsimError, match=r"\(2, 8, 0\)"):
        selective_scan(
            torch.zeros(2, 8, 0), torch.zeros(2, 8, 0), torch.zeros(8, 4), *[torch.zeros(2, 4, 0)] * 2
        )


cuda = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")


@cuda
def test_fast_cuda_matches_fast_cpu():
    opts = dict.fromkeys(OPTION_NAMES, True)
    cpu = run(*make_inputs(3, 8, 4, 12, opts, dtype=torch.float32), opts, "fast")
    gpu = run(*make_inputs(3, 8, 4, 12, opts, dtype=torch.float32, device="cuda"), opts, "fast")
    for a, b in zip(gpu, cpu, strict=True):
        torch.testing.assert_close(a.cpu(), b, atol=1e-5, rtol=1e-5)


@cuda
def test_fast_matches_mamba_ssm_kernel():
    if ss._mamba_ssm_scan() is None:
        pytest.skip("mamba_ssm's selective_scan_fn does not import")
    opts = {**dict.fromkeys(OPTION_NAMES, True), "last": False}  # the kernel's last state has no gradient
    args, kw = make_inputs(4, 64, 16, 12, opts, dtype=torch.float32, device="cuda")
    assert scan_backend(args[0], args[2]) == "cuda"
    kernel, fast = run(args, kw, opts, "cuda"), run(args, kw, opts, "fast")
    torch.testing.assert_close(fast[0], kernel[0], rtol=6e-4, atol=2e-3)
    for a, b in zip(fast[1:], kernel[1:], strict=True):  # atomicAdd in the kernel: never bitwise
        torch.testing.assert_close(a, b, rtol=1e-3, atol=2e-3)


# the compiled CPU scan (inference) ------------------------------------------------------------------


def run_compiled(args, kw, opts):
    """The compiled scan's outputs (out, and the last state when asked) without gradients."""
    with torch.no_grad():
        res = selective_scan(
            *args, **kw, delta_softplus=opts["softplus"], return_last_state=opts["last"], backend="compiled"
        )
    return list(res) if opts["last"] else [res]


@pytest.mark.parametrize("bt", [1, 3])
@pytest.mark.parametrize("length", [1, 2, 5, 17])
def test_compiled_matches_ref_float64_all_options(bt, length):
    for opts in ALL_OPTIONS:
        args, kw = make_inputs(bt, 8, 4, length, opts)
        with torch.no_grad():
            ref = selective_scan(
                *args, **kw, delta_softplus=opts["softplus"], return_last_state=opts["last"], backend="ref"
            )
        ref = list(ref) if opts["last"] else [ref]
        for i, (a, b) in enumerate(zip(run_compiled(args, kw, opts), ref, strict=True)):
            assert a.dtype == b.dtype and a.shape == b.shape, (opts, i)
            torch.testing.assert_close(a, b, atol=1e-10, rtol=0, msg=lambda m, o=opts, k=i: f"{o} {k}: {m}")


def test_compiled_float32_matches_float64_ref_and_does_not_depend_on_threads():
    opts = dict.fromkeys(OPTION_NAMES, True)
    args64, kw64 = make_inputs(3, 16, 4, 12, opts)
    args32, kw32 = make_inputs(3, 16, 4, 12, opts, dtype=torch.float32)
    with torch.no_grad():
        ref = selective_scan(*args64, **kw64, delta_softplus=True, return_last_state=True, backend="ref")
    before = numba.get_num_threads()
    try:
        outs = []
        for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(threads)
            outs.append(run_compiled(args32, kw32, opts))
    finally:
        numba.set_num_threads(before)
    assert outs[0][0].dtype == torch.float32 and outs[0][1].dtype == torch.float32
    for a, b in zip(outs[0], ref, strict=True):
        torch.testing.assert_close(a.double(), b, atol=1e-5, rtol=1e-5)
    assert all(torch.equal(a, b) for a, b in zip(*outs, strict=True))


def test_compiled_large_delta_and_strong_decay_stay_finite():
    bt, di, n, length = 2, 4, 32, 12
    u, delta = torch.randn(bt, di, length), 30 + torch.randn(bt, di, length)
    A = -torch.arange(1.0, n + 1).repeat(di, 1)
    B, C = torch.randn(bt, n, length), torch.randn(bt, n, length)
    with torch.no_grad():
        out, last = selective_scan(u, delta, A, B, C, delta_softplus=True, return_last_state=True)
    assert torch.isfinite(out).all() and torch.isfinite(last).all()


def test_compiled_runs_for_cpu_inference_only(monkeypatch):
    monkeypatch.delenv(ss.BACKEND_ENV, raising=False)
    u, A = torch.zeros(1, 2, 3), torch.zeros(2, 4)
    assert scan_backend(u, A, needs_grad=False) == "compiled"
    assert scan_backend(u, A, needs_grad=True) == "fast"
    with pytest.raises(EtsimError, match="'compiled' runs CPU inference only"):
        scan_backend(u, A, "compiled", needs_grad=True)
    calls = []
    real = ss._compiled_scan
    monkeypatch.setattr(ss, "_compiled_scan", lambda *a: calls.append(1) or real(*a))
    opts = dict.fromkeys(OPTION_NAMES, True)
    args, kw = make_inputs(2, 4, 3, 5, opts)  # inputs that require grad
    selective_scan(*args, **kw, delta_softplus=True)
    assert calls == []  # autograd on: the pure-torch scan
    with torch.no_grad():
        selective_scan(*args, **kw, delta_softplus=True)
    with torch.inference_mode():
        selective_scan(*args, **kw, delta_softplus=True)
    assert calls == [1, 1]
