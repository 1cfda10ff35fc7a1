# Stage 5, the last, of the shipped stereo model (configs/recipes/small_stereo.yaml; into
# checkpoints/small_stereo): stage 4's weights (configs/train/small_stereo_from_mono.yaml) trained 8 more epochs the same way
# with the learning rate restarted at 1e-4, as mono's stages 8 and 9. Why: the validation disparity error
# still falls at the end of stage 4, and the model's 3D trails klt+stereo's.
model: small_stereo_concat
resample: true
dataset: out/datasets/medium
init_from: out/train/small_stereo_from_mono/model.pt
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
