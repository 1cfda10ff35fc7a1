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
