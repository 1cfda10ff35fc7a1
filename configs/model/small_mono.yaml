# CPU-sized E-TraMamba mono+depth: the paper's structure (tokens, 2 groups of 4 directional Mamba modules,
# heads, K = 2, window 12) with narrower layers and a strided patch CNN that keeps a 4 x 4 grid (a global
# pool does not learn to localise within the CPU budget: docs/experiments.md), on 2 CPU cores.
mode: mono_depth
backbone: mamba
d_model: 64
d_state: 8
d_conv: 4
expand: 2
groups: 2
iterations: 2
window: 12
patch_size: 31
cnn_channels: [16, 32, 64]
cnn_strides: [2, 2, 2]
cnn_pool: 4
corr_hidden: 64
pos_hidden: 64
fusion_hidden: 128
head_hidden: 64
affine_hidden: 32
# Beyond the paper: the 7 x 7 shift correlations of consecutive steps' event patches (+-6 px at 2 px cells)
# beside its scalar rho, the displacement evidence KLT aligns event frames with. On the held-out scenes,
# tracked whole, the model reaches a lower 2D error with them (docs/experiments.md); paper_* keep rho alone.
shift_radius: 3
