# The Transformer ablation (paper Table 4) of small_mono: the same tokens, heads and sizes, with attention
# over time and over points in place of the four directional Mamba modules of each group.
mode: mono_depth
backbone: transformer
attention_heads: 4
d_model: 64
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
shift_radius: 3  # the same tokens as small_mono (its shift correlations included)
