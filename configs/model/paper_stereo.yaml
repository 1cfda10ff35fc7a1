# E-TraMamba stereo with the paper's sizes (supplementary, Architecture Details). Needs a GPU to train.
mode: stereo
backbone: mamba
d_model: 256
d_state: 32
d_conv: 4
expand: 2
groups: 2
iterations: 2
window: 12
patch_size: 31
cnn_channels: [64, 128, 256]
cnn_strides: [1, 1, 1]
fusion_hidden: 512
# Not the paper's (it gives no prior): the disparity head's prior around the current disparity, 1 px
# wide; a 4 px one, truncated at 0, moves the small disparities of far points up by itself (+1.8 px at 2 px).
disparity_prior_px: 1.0
