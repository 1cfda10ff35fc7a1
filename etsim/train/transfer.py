"""Start a stereo model from a mono+depth model's weights: the 2D tracking parts are the same network.

Both modes share the patch and reference CNNs, the affine predictor, the correlation and position MLPs,
the refinement backbone and the x, y and confidence heads. Two inputs differ and are cut to the stereo
model's: the patch CNN's first convolution drops the depth channel's weights (the last input channel),
and the correlation MLP's first layer drops the depth-motion column ``dd`` (the third) and gains zero
columns for the left/right correlations (``stereo_shifts``), which mono+depth has not. The disparity
head keeps the stereo model's own initialisation and the depth head is left out. The paper's stereo
fusion (``stereo_fusion: sum``) has no mono+depth counterpart and starts fresh too; the ``concat`` one
takes the mono+depth fusion whole, its right view's columns at zero, so the model starts as the mono+depth
tracker without the depth channel and learns what the right view adds.
"""

from __future__ import annotations

import torch

from etsim.errors import EtsimError
from etsim.models.etramamba import ETraMamba

#: The patch CNN's first convolution, whose input channels are the events (and depth for mono+depth).
PATCH_INPUT = "patch_cnn.net.0.weight"
#: The correlation MLP's first layer, whose columns are (dx, dy[, dd], rho, shifts...).
CORRELATION_INPUT = "corr_mlp.0.weight"
#: The fusion MLP's first layer: mono+depth's columns are [local, corr, ref]; concat stereo adds the right's.
FUSION_INPUT = "fusion.0.weight"
#: The column of ``dd`` (the depth's motion since the previous step) in the mono+depth correlation input.
DEPTH_MOTION_COLUMN = 2


def stereo_from_mono(
    weights: dict[str, torch.Tensor], model: ETraMamba, source: str
) -> dict[str, torch.Tensor]:
    """A full state dict for stereo ``model``: mono+depth ``weights`` where they carry over, else its own.

    Raises when a shared tensor's shape does not fit (another size of model), naming it and ``source``.
    """
    if not model.cfg.stereo:
        raise EtsimError(
            f"{source}: a mono+depth checkpoint can start a stereo model, not a {model.cfg.mode} one"
        )
    weights = dict(weights)
    weights[PATCH_INPUT] = weights[PATCH_INPUT][:, : model.cfg.event_channels]
    corr = weights[CORRELATION_INPUT]
    keep = [c for c in range(corr.shape[1]) if c != DEPTH_MOTION_COLUMN]
    added = sum(2 * r + 1 for r, _ in model.cfg.stereo_shifts)  # the stereo correlations start unused
    weights[CORRELATION_INPUT] = torch.cat([corr[:, keep], corr.new_zeros(corr.shape[0], added)], dim=1)
    out = model.state_dict()
    concat = model.cfg.stereo_fusion == "concat"
    if concat:
        first = weights[FUSION_INPUT]
        weights[FUSION_INPUT] = torch.cat([first, first.new_zeros(first.shape[0], model.cfg.d_model)], dim=1)
    for name, own in out.items():
        fresh = name.startswith("disparity_head.") or (name.startswith("fusion.") and not concat)
        if fresh or name not in weights:
            continue
        if weights[name].shape != own.shape:
            raise EtsimError(
                f"{source}: init_from's {name} is {tuple(weights[name].shape)}, this stereo model's "
                f"{tuple(own.shape)}: it was trained with another model size"
            )
        out[name] = weights[name]
    return out
