# small_stereo with the shift correlations at two more scales, as small_mono_multiscale: 1 px cells out to
# +-3 px (sub-pixel evidence for slow points) and 3 px cells out to +-9 px (fast points' first steps, beyond
# the +-6 px of the 2 px cells). A probe (small_stereo_fast: removed, in git history at af9dadf31ab2) started it
# from small_stereo's stage-3 weights, the new correlations' inputs at zero weight.
mode: stereo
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
extra_shifts: [[3, 1], [3, 3]]
