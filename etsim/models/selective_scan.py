"""Mamba's selective scan (S6): a readable reference, a memory-lean pure-torch scan and a backend dispatch.

Layout and semantics follow ``mamba_ssm.ops.selective_scan_interface`` (notes/mamba.md §1, §7): u, delta
and z are (Bt, Di, L); A is (Di, N); B and C are (Bt, N, L) or grouped (Bt, G, N, L), channel d reading
group d // (Di // G). The recurrence is h_t = exp(delta_t A) h_{t-1} + delta_t u_t B_t, y_t = C_t . h_t.
Why a sequential loop and not a cumsum or log-space scan: those divide by exp(A Σ delta), which underflows
in fp32 once Σ delta |A| > ~87 (A reaches -32 at init), giving NaN (notes §4, mamba-mini#6).
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor
from torch.autograd.function import FunctionCtx, once_differentiable

from etsim.errors import EtsimError
from etsim.models.scan_kernels import scan_gated

#: Backends `selective_scan` accepts; "auto" picks "cuda" when mamba_ssm's kernel applies, "compiled" for
#: CPU inference (no gradient to carry), else "fast".
BACKENDS = ("auto", "ref", "fast", "compiled", "cuda")
#: Environment variable that replaces ``backend="auto"`` (an explicit backend argument wins).
BACKEND_ENV = "ETSIM_SCAN_BACKEND"
#: Largest state size mamba_ssm's CUDA kernel supports (csrc/selective_scan/selective_scan.cpp).
CUDA_MAX_D_STATE = 256
#: Most bytes of per-step factors and states the pure-torch scan builds at once (see `_scan_states`).
CHUNK_BYTES = 16 * 2**20
#: Threshold of torch's and the CUDA kernel's softplus: above it softplus(x) = x.
_SOFTPLUS_THRESHOLD = 20.0


def _compute_dtype(dtype: torch.dtype) -> torch.dtype:
    """Float32 for half types and float32, float64 for float64: the scan never runs below fp32."""
    return torch.promote_types(dtype, torch.float32)


def _grouped(BC: Tensor) -> Tensor:
    """(Bt, N, L) as (Bt, 1, N, L); grouped (Bt, G, N, L) unchanged."""
    return BC.unsqueeze(1) if BC.dim() == 3 else BC


def selective_scan_ref(
    u: Tensor,
    delta: Tensor,
    A: Tensor,
    B: Tensor,
    C: Tensor,
    D: Tensor | None = None,
    z: Tensor | None = None,
    delta_bias: Tensor | None = None,
    delta_softplus: bool = False,
    return_last_state: bool = False,
) -> Tensor | tuple[Tensor, Tensor]:
    """Port of mamba_ssm's ``selective_scan_ref``: the test oracle; materialises (Bt, Di, L, N) tensors.

    Unlike mamba_ssm's it keeps float64 inputs in float64 (half types are still upcast to float32).
    Returns out (Bt, Di, L) in u's dtype and, with ``return_last_state``, h_L (Bt, Di, N) in compute dtype.
    """
    dtype_in = u.dtype
    dtype = _compute_dtype(dtype_in)
    u, delta, A = u.to(dtype), delta.to(dtype), A.to(dtype)
    if delta_bias is not None:
        delta = delta + delta_bias.to(dtype)[:, None]
    if delta_softplus:
        delta = F.softplus(delta)
    batch, dim, seqlen = u.shape
    B, C = _grouped(B).to(dtype), _grouped(C).to(dtype)
    B = B.repeat_interleave(dim // B.shape[1], dim=1)  # (Bt, Di, N, L): "b g n l -> b (g h) n l"
    C = C.repeat_interleave(dim // C.shape[1], dim=1)
    delta_A = torch.exp(torch.einsum("bdl,dn->bdln", delta, A))  # ZOH discretisation of A
    delta_B_u = torch.einsum("bdl,bdnl,bdl->bdln", delta, B, u)  # Euler discretisation of B
    x = u.new_zeros(batch, dim, A.shape[1])
    ys = []
    for i in range(seqlen):
        x = delta_A[:, :, i] * x + delta_B_u[:, :, i]
        ys.append(torch.einsum("bdn,bdn->bd", x, C[:, :, :, i]))
    out = torch.stack(ys, dim=2)  # (Bt, Di, L)
    if D is not None:
        out = out + u * D.to(dtype)[:, None]
    if z is not None:
        out = out * F.silu(z.to(dtype))
    out = out.to(dtype_in)
    return (out, x) if return_last_state else out


def _step_sizes(
    delta: Tensor, delta_bias: Tensor | None, softplus: bool, dtype: torch.dtype
) -> tuple[Tensor, Tensor]:
    """The step sizes: delta (Bt, Di, L) in ``dtype`` plus its bias, before and after ``softplus``."""
    delta_raw = delta.to(dtype)
    if delta_bias is not None:
        delta_raw = delta_raw + delta_bias.to(dtype)[:, None]
    return delta_raw, F.softplus(delta_raw) if softplus else delta_raw


def _time_major(
    u: Tensor, delta: Tensor, A: Tensor, B: Tensor, C: Tensor, delta_bias: Tensor | None, softplus: bool
) -> tuple[Tensor, ...]:
    """Scan inputs in compute dtype, contiguous and time-major, channels split into (G, H = Di / G).

    Returns u (L, Bt, G, H), delta before softplus (Bt, Di, L), delta after it (L, Bt, G, H),
    A (G, H, N), B and C (L, Bt, G, N).
    """
    dtype = _compute_dtype(u.dtype)
    batch, dim, seqlen = u.shape
    B, C = _grouped(B), _grouped(C)
    groups, n_state = B.shape[1], A.shape[1]
    delta_raw, dt = _step_sizes(delta, delta_bias, softplus, dtype)
    shape = (seqlen, batch, groups, dim // groups)
    dt_tm = dt.permute(2, 0, 1).reshape(shape).contiguous()
    u_tm = u.to(dtype).permute(2, 0, 1).reshape(shape).contiguous()
    B_tm = B.to(dtype).permute(3, 0, 1, 2).contiguous()
    C_tm = C.to(dtype).permute(3, 0, 1, 2).contiguous()
    return u_tm, delta_raw, dt_tm, A.to(dtype).reshape(groups, -1, n_state), B_tm, C_tm


def _from_time_major(x: Tensor) -> Tensor:
    """(L, Bt, G, H) back to a contiguous (Bt, Di, L)."""
    return x.flatten(2).permute(1, 2, 0).contiguous()


def _scan_states(
    u_tm: Tensor, dt_tm: Tensor, A: Tensor, B_tm: Tensor, C_tm: Tensor, keep_states: bool
) -> tuple[Tensor, Tensor]:
    """Run the recurrence in chunks of time steps whose factors take at most :data:`CHUNK_BYTES`.

    The states are held state-major, (Bt, G, N, H): the channel axis H innermost, so the broadcasts
    of dt over N and of B over H run vectorised (with N innermost they do not, and cost several
    times more). Per chunk, exp(dt A) and dt u B of all its steps take two bulk operations, then one
    fused ``h = dt u B + h exp(dt A)`` per step and one product with C for the chunk. Peak extra memory
    stays within the chunk (one step where a step's state alone is larger).
    Returns y (L, Bt, G, H) and, with ``keep_states``, every h_t (L, Bt, G, H, N) (else h_L).
    """
    seqlen, batch, groups, heads = u_tm.shape
    state_shape = (batch, groups, A.shape[-1], heads)
    step_bytes = math.prod(state_shape) * u_tm.element_size()
    chunk = max(1, min(seqlen, CHUNK_BYTES // (3 * step_bytes)))  # dA, dBu and the states of a chunk
    hs = u_tm.new_empty((seqlen if keep_states else chunk, *state_shape))
    h = u_tm.new_zeros(state_shape)
    ys = torch.empty_like(u_tm)
    du = dt_tm * u_tm
    A_nh = A.transpose(-1, -2).contiguous()  # (G, N, H)
    for t0 in range(0, seqlen, chunk):
        t1 = min(t0 + chunk, seqlen)
        dA = torch.exp(dt_tm[t0:t1].unsqueeze(-2) * A_nh)
        dBu = du[t0:t1].unsqueeze(-2) * B_tm[t0:t1].unsqueeze(-1)
        states = hs[t0:t1] if keep_states else hs[: t1 - t0]
        for i in range(t1 - t0):
            h = torch.addcmul(dBu[i], h, dA[i], out=states[i])
        ys[t0:t1] = torch.matmul(C_tm[t0:t1].unsqueeze(-2), states).squeeze(-2)
    return ys, (hs.transpose(-1, -2) if keep_states else h.transpose(-1, -2).contiguous())


def _gate(y: Tensor, u: Tensor, D: Tensor | None, z: Tensor | None) -> Tensor:
    """(y + D u) silu(z), each term only where given; y's dtype."""
    if D is not None:
        y = y + u.to(y.dtype) * D.to(y.dtype)[:, None]
    if z is not None:
        y = y * F.silu(z.to(y.dtype))
    return y


def _reverse_scan(
    g_y: Tensor,
    g_last: Tensor | None,
    u: Tensor,
    dt: Tensor,
    A: Tensor,
    B: Tensor,
    C: Tensor,
    hs: Tensor,
) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor]:
    """Gradients of the recurrence, time-major, from dL/dy_t (L, Bt, G, H) and dL/dh_L (Bt, G*H, N).

    Returns d delta, du (L, Bt, G, H), dB, dC (L, Bt, G, N) and dA (G, H, N); hs are the states h_1..h_L.
    """
    seqlen = u.shape[0]
    g_h = torch.zeros_like(hs[0]) if g_last is None else g_last.reshape(hs[0].shape).clone()
    g_dt, g_u = torch.empty_like(dt), torch.empty_like(u)
    g_B, g_C = torch.empty_like(B), torch.empty_like(C)
    g_A_acc = torch.zeros_like(g_h)  # Σ_t dL/d(dt_t A) dt_t, summed over Bt at the end
    dA, q = torch.empty_like(g_h), torch.empty_like(g_h)
    for t in reversed(range(seqlen)):
        du_t = dt[t] * u[t]
        g_C[t] = torch.matmul(g_y[t].unsqueeze(-2), hs[t]).squeeze(-2)  # Σ_h dy h_t
        g_h.addcmul_(g_y[t].unsqueeze(-1), C[t].unsqueeze(-2))  # now dL/dh_t in full
        g_B[t] = torch.matmul(du_t.unsqueeze(-2), g_h).squeeze(-2)  # Σ_h dh (dt u)
        g_du = torch.matmul(g_h, B[t].unsqueeze(-1)).squeeze(-1)  # Σ_n dh B
        torch.mul(g_du, u[t], out=g_dt[t])
        torch.mul(g_du, dt[t], out=g_u[t])
        torch.mul(dt[t].unsqueeze(-1), A, out=dA)
        dA.exp_()
        if t > 0:  # h_0 = 0 contributes nothing through dA
            torch.mul(g_h, hs[t - 1], out=q)
            q.mul_(dA)  # dL/d(dt_t A)
            g_A_acc.addcmul_(q, dt[t].unsqueeze(-1))
            g_dt[t] += q.mul_(A).sum(-1)
        g_h.mul_(dA)  # dL/dh_{t-1} through exp(dt_t A) h_{t-1}
    return g_dt, g_u, g_B, g_C, g_A_acc.sum(0)


class SelectiveScanFn(torch.autograd.Function):
    """Pure-torch selective scan that saves only its inputs and recomputes the states in backward.

    Forward never builds a (Bt, Di, L, N) tensor; backward holds the L recomputed states only while it
    runs, as mamba_ssm's CUDA kernel does. Outputs: out (Bt, Di, L) in u's dtype and the last state
    h_L (Bt, Di, N) in compute dtype (float32, or float64 for float64 inputs), both differentiable.
    Inputs as in `selective_scan_ref`; D, z and delta_bias may be None.
    """

    @staticmethod
    def forward(
        ctx: FunctionCtx,
        u: Tensor,
        delta: Tensor,
        A: Tensor,
        B: Tensor,
        C: Tensor,
        D: Tensor | None,
        z: Tensor | None,
        delta_bias: Tensor | None,
        delta_softplus: bool,
    ) -> tuple[Tensor, Tensor]:
        """Scan forward; see the class docstring."""
        u_tm, _, dt_tm, A_g, B_tm, C_tm = _time_major(u, delta, A, B, C, delta_bias, delta_softplus)
        ys, h_last = _scan_states(u_tm, dt_tm, A_g, B_tm, C_tm, keep_states=False)
        out = _gate(_from_time_major(ys), u, D, z)
        ctx.save_for_backward(u, delta, A, B, C, D, z, delta_bias)
        ctx.delta_softplus = delta_softplus
        ctx.set_materialize_grads(False)
        return out.to(u.dtype), h_last.flatten(1, 2)

    @staticmethod
    @once_differentiable
    def backward(ctx: Any, g_out: Tensor | None, g_last: Tensor | None) -> tuple[Tensor | None, ...]:
        """Recompute h_1..h_L, run the reverse recurrence, chain through softplus, delta_bias, D and z."""
        u, delta, A, B, C, D, z, delta_bias = ctx.saved_tensors
        u_tm, delta_raw, dt_tm, A_g, B_tm, C_tm = _time_major(
            u, delta, A, B, C, delta_bias, ctx.delta_softplus
        )
        ys, hs = _scan_states(u_tm, dt_tm, A_g, B_tm, C_tm, keep_states=True)
        dtype = u_tm.dtype
        u_c = u.to(dtype)
        g_out = torch.zeros_like(u_c) if g_out is None else g_out.to(dtype)
        g_y, g_z = g_out, None
        if z is not None:  # out = (y + D u) silu(z)
            z_c = z.to(dtype)
            g_z = torch.ops.aten.silu_backward(g_out * _gate(_from_time_major(ys), u_c, D, None), z_c)
            g_y = g_out * F.silu(z_c)
        g_y_tm = g_y.permute(2, 0, 1).reshape(u_tm.shape).contiguous()
        g_dt_tm, g_du_tm, g_B_tm, g_C_tm, g_A = _reverse_scan(
            g_y_tm, None if g_last is None else g_last.to(dtype), u_tm, dt_tm, A_g, B_tm, C_tm, hs
        )
        g_u = _from_time_major(g_du_tm)
        g_D = None
        if D is not None:
            g_u = g_u + g_y * D.to(dtype)[:, None]
            g_D = (g_y * u_c).sum((0, 2))
        g_delta = _from_time_major(g_dt_tm)
        if ctx.delta_softplus:
            g_delta = torch.ops.aten.softplus_backward(g_delta, delta_raw, 1.0, _SOFTPLUS_THRESHOLD)
        g_bias = None if delta_bias is None else g_delta.sum((0, 2))
        g_B = g_B_tm.permute(1, 2, 3, 0).reshape(B.shape)
        g_C = g_C_tm.permute(1, 2, 3, 0).reshape(C.shape)
        grads = (g_u, g_delta, g_A.reshape(A.shape), g_B, g_C, g_D, g_z, g_bias)
        inputs = (u, delta, A, B, C, D, z, delta_bias)
        needs = ctx.needs_input_grad[:8]
        cast = [g.to(x.dtype) if need else None for g, x, need in zip(grads, inputs, needs, strict=True)]
        return (*cast, None)


def _compiled_scan(
    u: Tensor,
    delta: Tensor,
    A: Tensor,
    B: Tensor,
    C: Tensor,
    D: Tensor | None,
    z: Tensor | None,
    delta_bias: Tensor | None,
    delta_softplus: bool,
) -> tuple[Tensor, Tensor]:
    """The scan by the compiled CPU kernel (:mod:`etsim.models.scan_kernels`), without gradients.

    Returns out (Bt, Di, L) in u's dtype and h_L (Bt, Di, N) in compute dtype, as `SelectiveScanFn`.
    """
    dtype = _compute_dtype(u.dtype)
    with torch.no_grad():
        u_c = u.to(dtype).transpose(1, 2).contiguous()  # (Bt, L, Di): channels innermost
        dt = _step_sizes(delta, delta_bias, delta_softplus, dtype)[1].transpose(1, 2).contiguous()
        dA = torch.exp(dt.unsqueeze(2) * A.to(dtype).t().contiguous())  # (Bt, L, N, Di)
        B_g = _grouped(B).to(dtype).transpose(-1, -2).contiguous()  # (Bt, G, L, N)
        C_g = _grouped(C).to(dtype).transpose(-1, -2).contiguous()
        skip = u_c.new_zeros(u.shape[1]) if D is None else D.to(dtype).contiguous()
        gate = torch.ones_like(u_c) if z is None else F.silu(z.to(dtype).transpose(1, 2)).contiguous()
        out = torch.empty_like(u_c)
        last = u_c.new_empty(u.shape[0], u.shape[1], A.shape[1])
        arrays = (u_c, dt, dA, B_g, C_g, skip, gate, out, last)
        scan_gated(*(x.numpy() for x in arrays))
    return out.transpose(1, 2).to(u.dtype), last


@functools.cache
def _mamba_ssm_scan() -> Callable[..., Any] | None:
    """mamba_ssm's CUDA ``selective_scan_fn``, imported on first use; None when it cannot load.

    Any Exception counts: a missing extension, a torch ABI mismatch (ImportError, OSError) or main's
    RuntimeError (notes/mamba.md §2).
    """
    try:
        from mamba_ssm.ops.selective_scan_interface import selective_scan_fn
    except Exception:
        return None
    return selective_scan_fn


def carries_grad(*tensors: Tensor | None) -> bool:
    """Whether autograd is on and one of ``tensors`` (None skipped) requires a gradient."""
    return torch.is_grad_enabled() and any(x is not None and x.requires_grad for x in tensors)


def scan_backend(u: Tensor, A: Tensor, backend: str = "auto", needs_grad: bool = True) -> str:
    """The backend `selective_scan` runs for these inputs: "ref", "fast", "compiled" or "cuda".

    "auto" (or ``$ETSIM_SCAN_BACKEND`` when set) takes mamba_ssm's kernel for CUDA input with fp32 A
    and N <= 256, outside torch.compile, when it imports; the compiled CPU kernel for CPU input when no
    gradient is needed (``needs_grad`` False) outside torch.compile; otherwise "fast".
    """
    if backend == "auto":
        backend = os.environ.get(BACKEND_ENV, "auto") or "auto"
        if backend not in BACKENDS:
            raise EtsimError(f"{BACKEND_ENV}={backend!r} is not a scan backend; use one of {BACKENDS}")
    if backend not in BACKENDS:
        raise EtsimError(f"selective scan backend {backend!r} is unknown; use one of {BACKENDS}")
    if backend == "cuda":
        if not u.is_cuda:
            raise EtsimError(f"scan backend 'cuda' needs CUDA tensors, got u on {u.device}")
        if _mamba_ssm_scan() is None:
            raise EtsimError("scan backend 'cuda' needs mamba_ssm's selective_scan_fn, which does not import")
        return backend
    if backend == "compiled":
        if u.device.type != "cpu" or needs_grad:
            raise EtsimError(
                f"scan backend 'compiled' runs CPU inference only, got u on {u.device} "
                f"{'with' if needs_grad else 'without'} gradients to carry"
            )
        return backend
    if backend != "auto":
        return backend
    if torch.compiler.is_compiling():
        return "fast"
    usable = (
        u.is_cuda
        and A.dtype == torch.float32
        and A.shape[-1] <= CUDA_MAX_D_STATE
        and _mamba_ssm_scan() is not None
    )
    if usable:
        return "cuda"
    return "compiled" if u.device.type == "cpu" and not needs_grad else "fast"


def _check_shapes(
    u: Tensor,
    delta: Tensor,
    A: Tensor,
    B: Tensor,
    C: Tensor,
    D: Tensor | None,
    z: Tensor | None,
    delta_bias: Tensor | None,
) -> None:
    """Raise EtsimError naming the first input whose shape does not fit u (Bt, Di, L) and A (Di, N)."""
    if u.dim() != 3 or u.shape[2] == 0:
        raise EtsimError(f"selective scan u must be (Bt, Di, L) with L >= 1, got shape {tuple(u.shape)}")
    batch, dim, seqlen = u.shape
    if A.dim() != 2 or A.shape[0] != dim:
        raise EtsimError(f"selective scan A must be (Di={dim}, N), got shape {tuple(A.shape)}")
    n_state = A.shape[1]
    for name, x in (("delta", delta), ("z", z)):
        if x is not None and x.shape != u.shape:
            raise EtsimError(f"selective scan {name} must match u {tuple(u.shape)}, got {tuple(x.shape)}")
    for name, x in (("B", B), ("C", C)):
        grouped = x.dim() == 4
        ok = x.dim() in (3, 4) and x.shape[0] == batch and tuple(x.shape[-2:]) == (n_state, seqlen)
        if not ok or (grouped and (x.shape[1] == 0 or dim % x.shape[1])):
            raise EtsimError(
                f"selective scan {name} must be (Bt={batch}, N={n_state}, L={seqlen}) or (Bt, G, N, L) "
                f"with G dividing Di={dim}, got shape {tuple(x.shape)}"
            )
    for name, x in (("D", D), ("delta_bias", delta_bias)):
        if x is not None and tuple(x.shape) != (dim,):
            raise EtsimError(f"selective scan {name} must be (Di={dim},), got shape {tuple(x.shape)}")


def selective_scan(
    u: Tensor,
    delta: Tensor,
    A: Tensor,
    B: Tensor,
    C: Tensor,
    D: Tensor | None = None,
    z: Tensor | None = None,
    delta_bias: Tensor | None = None,
    delta_softplus: bool = False,
    return_last_state: bool = False,
    backend: str = "auto",
) -> Tensor | tuple[Tensor, Tensor]:
    """Selective scan with mamba_ssm's signature, shapes checked, run by the backend `scan_backend` picks.

    Returns out (Bt, Di, L) in u's dtype and, with ``return_last_state``, h_L (Bt, Di, N) in float32
    (float64 for float64 input). The last state carries gradients on "ref" and "fast", not on "cuda";
    "compiled" carries none (it runs only where none is needed).
    """
    _check_shapes(u, delta, A, B, C, D, z, delta_bias)
    chosen = scan_backend(u, A, backend, carries_grad(u, delta, A, B, C, D, z, delta_bias))
    if chosen == "ref":
        return selective_scan_ref(u, delta, A, B, C, D, z, delta_bias, delta_softplus, return_last_state)
    if chosen in ("fast", "compiled"):
        scan = SelectiveScanFn.apply if chosen == "fast" else _compiled_scan
        out, last = scan(u, delta, A, B, C, D, z, delta_bias, delta_softplus)
        return (out, last) if return_last_state else out
    kernel = _mamba_ssm_scan()
    return kernel(
        u.contiguous(),
        delta.contiguous(),
        A.contiguous(),
        B.contiguous(),
        C.contiguous(),
        None if D is None else D.float(),
        None if z is None else z.contiguous(),
        None if delta_bias is None else delta_bias.float(),
        delta_softplus,
        return_last_state,
    )
