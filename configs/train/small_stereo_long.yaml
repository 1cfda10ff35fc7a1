# Stereo stage 5: stage 4's weights (checkpoints/small_stereo_stage4, from small_stereo_from_mono.yaml) trained 8
# more epochs the same way with the learning rate restarted at 1e-4, as mono's stages 8 and 9 did. Why:
# stage 4's validation disparity error was still falling at its last epoch (0.56 px), and its test 3D
# (TFR_0.10m 0.114) is what trails klt+stereo (0.343).
model: small_stereo_concat
resample: true
dataset: out/datasets/medium
init_from: checkpoints/small_stereo_stage4/model.pt
unroll: true
warmup: true
unroll_steps: 24
time_strides: [1, 2]
epochs: 8
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
disparity_noise_px: 0.3
checkpoint_every: 5
