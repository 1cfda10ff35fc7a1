# small_mono with the shift correlations at two more scales: 1 px cells out to +-3 px (sub-pixel evidence
# for slow points) and 3 px cells out to +-9 px (fast points' first steps, beyond the +-6 px of the 2 px
# cells). The shipped mono model (checkpoints/small_mono) runs it. Its recipe's stage 6
# (configs/train/small_mono_multiscale.yaml) starts it from small_mono's stage-5 weights, the new
# correlations' inputs at zero weight.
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
shift_radius: 3
extra_shifts: [[3, 1], [3, 3]]
