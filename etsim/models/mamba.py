"""The Mamba (S6) block of mamba_ssm's ``modules/mamba_simple.py``, a residual wrapper, weight-decay groups.

Parameter names, shapes and initialisation match mamba_simple's ``Mamba`` (notes/mamba.md §1), so
state dicts load both ways; the scan runs through `etsim.models.selective_scan.selective_scan`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from etsim.errors import EtsimError
from etsim.models.scan_kernels import causal_conv as causal_conv_kernel
from etsim.models.selective_scan import carries_grad, scan_backend, selective_scan

#: mamba_simple's dt initialisation: dt = exp(U(log DT_MIN, log DT_MAX)) clamped below at DT_INIT_FLOOR.
DT_MIN, DT_MAX, DT_INIT_FLOOR = 1e-3, 1e-1, 1e-4
#: Scale of the "random" dt_proj weight init, U(±DT_SCALE / sqrt(dt_rank)).
DT_SCALE = 1.0
#: RMSNorm epsilon of mamba_ssm's blocks.
NORM_EPS = 1e-5


def _at_least_fp32(x: Tensor) -> Tensor:
    """Upcast a half-type x to float32, else return it: A, D and the dt bias stay at full precision."""
    return x.to(torch.promote_types(x.dtype, torch.float32))


@dataclass(frozen=True)
class MambaState:
    """Recurrent state of one `Mamba` block for token-by-token decoding.

    conv: (B, Di, d_conv) the last d_conv conv inputs, oldest first; ssm: (B, Di, N) the scan state h_t.
    """

    conv: Tensor
    ssm: Tensor


class Mamba(nn.Module):
    """Selective state-space mixer: (B, L, d_model) -> (B, L, d_model), causal along L.

    Layers (Di = expand * d_model): in_proj to x and gate z, depthwise causal conv1d + SiLU on x,
    x_proj to (dt, B, C), dt_proj, the selective scan with A = -exp(A_log) and skip D, out_proj.
    """

    def __init__(
        self,
        d_model: int,
        d_state: int = 32,
        d_conv: int = 4,
        expand: int = 2,
        dt_rank: int | str = "auto",
        backend: str = "auto",
    ) -> None:
        super().__init__()
        self.d_model, self.d_state, self.d_conv, self.expand = d_model, d_state, d_conv, expand
        self.d_inner = int(expand * d_model)
        self.dt_rank = math.ceil(d_model / 16) if dt_rank == "auto" else int(dt_rank)
        self.backend = backend
        self.in_proj = nn.Linear(d_model, self.d_inner * 2, bias=False)
        self.conv1d = nn.Conv1d(
            self.d_inner, self.d_inner, kernel_size=d_conv, groups=self.d_inner, padding=d_conv - 1, bias=True
        )
        self.x_proj = nn.Linear(self.d_inner, self.dt_rank + 2 * d_state, bias=False)
        self.dt_proj = nn.Linear(self.dt_rank, self.d_inner, bias=True)
        dt_init_std = self.dt_rank**-0.5 * DT_SCALE
        nn.init.uniform_(self.dt_proj.weight, -dt_init_std, dt_init_std)
        log_min, log_max = math.log(DT_MIN), math.log(DT_MAX)
        dt = torch.exp(torch.rand(self.d_inner) * (log_max - log_min) + log_min).clamp(min=DT_INIT_FLOOR)
        inv_dt = dt + torch.log(-torch.expm1(-dt))  # inverse of softplus
        with torch.no_grad():
            self.dt_proj.bias.copy_(inv_dt)
        self.dt_proj.bias._no_reinit = True
        A = torch.arange(1, d_state + 1, dtype=torch.float32).repeat(self.d_inner, 1)  # S4D-real
        self.A_log = nn.Parameter(torch.log(A))
        self.A_log._no_weight_decay = True
        self.D = nn.Parameter(torch.ones(self.d_inner))
        self.D._no_weight_decay = True
        self.out_proj = nn.Linear(self.d_inner, d_model, bias=False)

    def forward(self, h: Tensor) -> Tensor:
        """Mix along L: h (B, L, d_model) -> (B, L, d_model)."""
        u, delta, A, B, C, D, z, delta_bias = self.scan_args(h)
        y = selective_scan(
            u, delta, A, B, C, D, z=z, delta_bias=delta_bias, delta_softplus=True, backend=self.backend
        )
        return self.output(y)

    def scan_args(self, h: Tensor) -> tuple[Tensor, ...]:
        """The selective scan's (u, delta, A, B, C, D, z, delta_bias) for input h (B, L, d_model).

        Split out of :meth:`forward` so that several blocks' scans can run as one call (see
        :func:`bidirectional`); the scan takes ``delta_softplus=True``.
        """
        if h.dim() != 3 or h.shape[-1] != self.d_model:
            raise EtsimError(f"Mamba input must be (B, L, d_model={self.d_model}), got {tuple(h.shape)}")
        xz = self.in_proj(h)  # (B, L, 2 Di): x, then the gate z
        x = F.silu(self.causal_conv(xz))
        dt, B, C = self.x_proj(x).split([self.dt_rank, self.d_state, self.d_state], dim=-1)
        delta = F.linear(dt, self.dt_proj.weight).transpose(1, 2)  # (B, Di, L); bias goes in the scan
        A = -torch.exp(_at_least_fp32(self.A_log))
        D, bias = _at_least_fp32(self.D), _at_least_fp32(self.dt_proj.bias)
        z = xz[..., self.d_inner :].transpose(1, 2)
        B, C = B.transpose(1, 2), C.transpose(1, 2)  # (B, N, L)
        return x.transpose(1, 2), delta, A, B, C, D, z, bias

    def causal_conv(self, xz: Tensor) -> Tensor:
        """The depthwise causal ``conv1d`` of x = ``xz[..., :Di]`` (B, L, >= Di), channels last: (B, L, Di).

        Same values as ``self.conv1d(x.transpose(1, 2))[..., :L]`` (its weights are used), as ``d_conv``
        multiply-adds with the channels innermost, where the convolution's per-call cost and the
        transposes around it took about twice as long at the small config's (20, 12, 128) inputs. For
        CPU inference a compiled loop (:func:`etsim.models.scan_kernels.causal_conv`) reads ``xz`` in
        place: 118 -> about 40 us a call there.
        """
        if xz.device.type == "cpu" and not carries_grad(xz, self.conv1d.weight, self.conv1d.bias):
            return self._compiled_conv(xz)
        x = xz[..., : self.d_inner]
        seqlen, taps = x.shape[1], self.d_conv
        padded = F.pad(x, (0, 0, taps - 1, 0))
        w = self.conv1d.weight[:, 0].t()  # (d_conv, Di)
        y = torch.addcmul(self.conv1d.bias, padded[:, :seqlen], w[0])
        for k in range(1, taps):
            y = torch.addcmul(y, padded[:, k : k + seqlen], w[k])
        return y

    def _compiled_conv(self, xz: Tensor) -> Tensor:
        """:meth:`causal_conv` by the compiled CPU kernel (inference), in at least float32."""
        dtype = torch.promote_types(xz.dtype, torch.float32)
        y = xz.new_empty((*xz.shape[:2], self.d_inner), dtype=dtype)
        w = self.conv1d.weight[:, 0].t().to(dtype).contiguous()
        b = self.conv1d.bias.to(dtype).contiguous()
        with torch.no_grad():
            causal_conv_kernel(xz.to(dtype).contiguous().numpy(), w.numpy(), b.numpy(), y.numpy())
        return y.to(xz.dtype)

    def output(self, y: Tensor) -> Tensor:
        """The block output (B, L, d_model) of scan output y (B, Di, L)."""
        return self.out_proj(y.transpose(1, 2))

    def allocate_state(
        self, batch: int, device: torch.device | str | None = None, dtype: torch.dtype | None = None
    ) -> MambaState:
        """Zero state for `step` (nothing seen yet), on the parameters' device and dtype by default."""
        dtype = dtype or self.in_proj.weight.dtype
        device = device or self.in_proj.weight.device
        return MambaState(
            conv=torch.zeros(batch, self.d_inner, self.d_conv, device=device, dtype=dtype),
            ssm=torch.zeros(batch, self.d_inner, self.d_state, device=device, dtype=dtype),
        )

    def step(self, h_t: Tensor, state: MambaState) -> tuple[Tensor, MambaState]:
        """One token: h_t (B, d_model) -> (y_t (B, d_model), new state); equals `forward` run token by token.

        The state passed in is not modified, so it can be kept to branch from; its dtype is the parameters'.
        """
        conv_shape = (h_t.shape[0], self.d_inner, self.d_conv)
        ssm_shape = (h_t.shape[0], self.d_inner, self.d_state)
        if h_t.dim() != 2 or h_t.shape[1] != self.d_model:
            raise EtsimError(f"Mamba.step input must be (B, d_model={self.d_model}), got {tuple(h_t.shape)}")
        if state.conv.shape != conv_shape or state.ssm.shape != ssm_shape:
            raise EtsimError(
                f"Mamba.step state must be conv {conv_shape} and ssm {ssm_shape}, "
                f"got {tuple(state.conv.shape)} and {tuple(state.ssm.shape)}"
            )
        x, z = self.in_proj(h_t).chunk(2, dim=-1)  # (B, Di) each
        conv = torch.cat([state.conv[:, :, 1:], x.unsqueeze(-1)], dim=-1)
        x = F.silu((conv * self.conv1d.weight.squeeze(1)).sum(-1) + self.conv1d.bias)
        dt, B, C = self.x_proj(x).split([self.dt_rank, self.d_state, self.d_state], dim=-1)
        delta = F.softplus(F.linear(dt, self.dt_proj.weight) + self.dt_proj.bias)  # (B, Di)
        dA = torch.exp(delta.unsqueeze(-1) * -torch.exp(self.A_log))  # (B, Di, N)
        ssm = state.ssm * dA + (delta * x).unsqueeze(-1) * B.unsqueeze(1)
        y = (ssm @ C.unsqueeze(-1)).squeeze(-1) + self.D * x
        return self.out_proj(y * F.silu(z)), MambaState(conv=conv, ssm=ssm)


def bidirectional(forward: Mamba, backward: Mamba, h: Tensor) -> tuple[Tensor, Tensor]:
    """``(forward(h), backward(h.flip(1)).flip(1))`` with both scans in one grouped call (Vim / VMamba style).

    The two blocks keep their own parameters; their scan inputs are stacked along channels, with B and C
    as two groups, which halves the pure-torch scan's loop over L. The compiled CPU scan has no such
    loop, so there the blocks run one after the other (stacking cost more than it saved: 3.0 against
    2.4 ms for both at (20, 12, 64)). Returns both outputs (B, L, d_model).
    """
    if forward.backend != backward.backend or forward.d_inner != backward.d_inner:
        raise EtsimError("bidirectional needs two Mamba blocks of the same width and scan backend")
    params = (*forward.parameters(), *backward.parameters())
    if scan_backend(h, forward.A_log, forward.backend, carries_grad(h, *params)) == "compiled":
        return forward(h), backward(h.flip(1)).flip(1)  # no loop over L to share: no stacking
    u_f, dt_f, A_f, B_f, C_f, D_f, z_f, bias_f = forward.scan_args(h)
    u_b, dt_b, A_b, B_b, C_b, D_b, z_b, bias_b = backward.scan_args(h.flip(1))
    y = selective_scan(
        torch.cat([u_f, u_b], dim=1),  # (B, 2 Di, L)
        torch.cat([dt_f, dt_b], dim=1),
        torch.cat([A_f, A_b]),
        torch.stack([B_f, B_b], dim=1),  # (B, 2, N, L): one group per direction
        torch.stack([C_f, C_b], dim=1),
        torch.cat([D_f, D_b]),
        z=torch.cat([z_f, z_b], dim=1),
        delta_bias=torch.cat([bias_f, bias_b]),
        delta_softplus=True,
        backend=forward.backend,
    )
    y_f, y_b = y.chunk(2, dim=1)
    return forward.output(y_f), backward.output(y_b).flip(1)


class ResidualMamba(nn.Module):
    """Pre-norm residual block x + Mamba(RMSNorm(x)) (mamba_ssm's Add -> Norm -> Mixer): what models stack."""

    def __init__(
        self,
        d_model: int,
        d_state: int = 32,
        d_conv: int = 4,
        expand: int = 2,
        dt_rank: int | str = "auto",
        backend: str = "auto",
    ) -> None:
        super().__init__()
        self.norm = nn.RMSNorm(d_model, eps=NORM_EPS)
        self.mixer = Mamba(d_model, d_state, d_conv, expand, dt_rank, backend)

    def forward(self, x: Tensor) -> Tensor:
        """Apply the block: x (B, L, d_model) -> (B, L, d_model)."""
        return x + self.mixer(self.norm(x))

    def allocate_state(
        self, batch: int, device: torch.device | str | None = None, dtype: torch.dtype | None = None
    ) -> MambaState:
        """Zero state of the mixer for `step`."""
        return self.mixer.allocate_state(batch, device, dtype)

    def step(self, x_t: Tensor, state: MambaState) -> tuple[Tensor, MambaState]:
        """One token: x_t (B, d_model) -> (x_t + mixer step, new state)."""
        y_t, state = self.mixer.step(self.norm(x_t), state)
        return x_t + y_t, state


def no_weight_decay_names(module: nn.Module) -> set[str]:
    """Names of parameters AdamW must not decay: those marked ``_no_weight_decay`` (A_log, D), biases, norms.

    Biases and norm weights are recognised as parameters with fewer than two dimensions.
    """
    return {
        name for name, p in module.named_parameters() if p.dim() < 2 or getattr(p, "_no_weight_decay", False)
    }


def param_groups(module: nn.Module, weight_decay: float) -> list[dict]:
    """AdamW parameter groups: ``weight_decay`` on matrices and conv kernels, 0 on `no_weight_decay_names`."""
    skip = no_weight_decay_names(module)
    named = [(n, p) for n, p in module.named_parameters() if p.requires_grad]
    return [
        {"params": [p for n, p in named if n not in skip], "weight_decay": weight_decay},
        {"params": [p for n, p in named if n in skip], "weight_decay": 0.0},
    ]
