"""The selective scan's recurrence compiled for the CPU (numba), for inference: the ``"compiled"`` backend.

Torch builds the bulk factors (softplus of delta, ``exp(delta A)``, the gate ``silu(z)``), where its
vectorised ``exp`` is fast; the kernel then runs ``h_t = exp(delta_t A) h_{t-1} + delta_t u_t B_t``,
``y_t = C_t . h_t`` and the output ``(y + D u) silu(z)`` in one pass, channel by channel, where the
pure-torch scan pays a dispatch for each of its per-step operations. One thread runs each (batch,
group), so the output does not depend on the thread count. It carries no gradient (training runs the
pure-torch scan).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, parallel=True)
def scan_gated(
    u: np.ndarray,
    dt: np.ndarray,
    dA: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray,
    gate: np.ndarray,
    out: np.ndarray,
    last: np.ndarray,
) -> None:
    """Write the gated scan output into ``out`` (Bt, L, Di) and the last state into ``last`` (Bt, Di, N).

    Channels innermost, so the loops over them vectorise: ``u``, ``dt`` (softplus applied) and
    ``gate`` (``silu(z)``, or ones) are (Bt, L, Di); ``dA`` (Bt, L, N, Di) is ``exp(dt A)``; ``B`` and
    ``C`` are (Bt, G, L, N), channel d reading group ``d // (Di // G)``; ``D`` (Di,) the skip (zeros
    for none).
    """
    Bt, L, Di = u.shape
    G, N = B.shape[1], B.shape[3]
    H = Di // G
    for task in numba.prange(Bt * G):
        b, g = task // G, task % G
        lo = g * H
        h = np.zeros((N, H), u.dtype)
        acc = np.empty(H, u.dtype)
        x = np.empty(H, u.dtype)
        for t in range(L):
            ut, dtt = u[b, t, lo : lo + H], dt[b, t, lo : lo + H]
            for d in range(H):
                x[d] = dtt[d] * ut[d]
                acc[d] = 0
            for n in range(N):
                a, hn = dA[b, t, n, lo : lo + H], h[n]
                bn, cn = B[b, g, t, n], C[b, g, t, n]
                for d in range(H):
                    hn[d] = a[d] * hn[d] + x[d] * bn
                    acc[d] += hn[d] * cn
            skip, gt, o = D[lo : lo + H], gate[b, t, lo : lo + H], out[b, t, lo : lo + H]
            for d in range(H):
                o[d] = (acc[d] + skip[d] * ut[d]) * gt[d]
        last[b, lo : lo + H] = h.T


@numba.njit(cache=True, parallel=True)
def causal_conv(xz: np.ndarray, weight_t: np.ndarray, bias: np.ndarray, out: np.ndarray) -> None:
    """Write the depthwise causal conv of ``xz[..., :Di]`` (B, L, >= Di) into ``out`` (B, L, Di).

    ``weight_t`` (K, Di) is ``nn.Conv1d``'s weight transposed and ``bias`` (Di,) its bias:
    ``out[t] = bias + sum_k weight_t[k] x[t - K + 1 + k]`` with x zero before the start. Channels
    innermost, so the loop over them vectorises; one thread per batch item.
    """
    B, L, Di = out.shape
    K = weight_t.shape[0]
    for b in numba.prange(B):
        for t in range(L):
            o = out[b, t]
            for d in range(Di):
                o[d] = bias[d]
            for k in range(K):
                s = t - K + 1 + k
                if s >= 0:
                    x, w = xz[b, s, :Di], weight_t[k]
                    for d in range(Di):
                        o[d] += w[d] * x[d]
