# small_stereo_multiscale with the mono+depth model's token fusion and the disparity's own evidence.
# - stereo_fusion: concat: [local, corr, ref] concatenated, as mono+depth's, plus the right view's patch
#   features and position, where the paper sums local + corr + ref + position per view before its stereo
#   MLP. Summing four 64-wide features into one mixes them before any layer can tell them apart, and the
#   small stereo model with the sum (configs/model/small_stereo.yaml) tracks 2D far worse than
#   mono+depth on the same data (validation 10.3 px against 1.7 px). With concat, a mono+depth checkpoint starts it whole
#   (etsim.train.transfer: the right view's columns at zero): configs/train/small_stereo_from_mono.yaml.
# - stereo_shifts: correlations of the left and right event patches along the row at shifts of +-4 px
#   (1 px cells) and +-8 px (2 px cells) around the current disparity, what a row-wise matcher sees; the
#   temporal shift correlations do the same for 2D motion.
# - disparity_prior_px: 1: a prior of 4 px, truncated at 0 px, moves this data's small disparities
#   (240 x 180, 0.1 m baseline: 5 px at 3 m) up by itself, +1.8 px at 2 px; at 1 px, +0.01.
mode: stereo
stereo_fusion: concat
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
stereo_shifts: [[4, 1], [4, 2]]
disparity_prior_px: 1.0
