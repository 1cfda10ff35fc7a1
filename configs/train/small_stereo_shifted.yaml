# A probe from the shipped stereo weights (checkpoints/small_stereo), not part of the recipe
# (docs/experiments.md): 8 more epochs as stage 5, with every sequence's right view moved by a whole
# number of pixels in [-4, 4] (disparity_shift_px, etsim.train.windows._shift_disparity). Why: the model's
# own disparity regresses towards those it was trained on, and its tokens can tell the absolute disparity
# from where the right view's patch lies; shifted, the same left/right pattern comes with disparities
# 9 px apart.
model: small_stereo_concat
resample: true
dataset: out/datasets/medium
init_from: checkpoints/small_stereo/model.pt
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
disparity_shift_px: 4
checkpoint_every: 5
