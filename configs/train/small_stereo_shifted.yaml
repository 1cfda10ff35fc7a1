# Stereo stage 6: the shipped stage-5 weights (checkpoints/small_stereo) trained 8 more epochs as stage 5
# was, with every sequence's right view moved by a whole number of pixels in [-4, 4]
# (disparity_shift_px, etsim.train.windows._shift_disparity). Why: the stage-5 model's own disparity
# regresses towards those it was trained on (on small's test split, by steps 20-30, +1.68 px at 1-3 px of
# true disparity, -0.62 at 6-10 px), and its tokens can tell the absolute disparity from where the
# right view's patch lies; shifted, the same left/right pattern comes with disparities 9 px apart.
# Result (34 min, kept epoch 7, validation 1.75 px): on small's test split its own disparity's 3D beat a
# control of the same 8 epochs unshifted on every metric (TFR_0.10m 0.119 against 0.117, RMSE_3D 1.15
# against 1.32 m) and lost the bias at 6-10 px, but stage 5 (TFR_0.10m 0.125) stays shipped (README).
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
