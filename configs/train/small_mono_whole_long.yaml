# Stage 11 probe of the small mono model: the stage-10 weights (checkpoints/small_mono, shipped since
# session 28) trained 12 epochs more the same way (every `medium` sequence whole, as recorded and at twice
# its speed), the learning rate restarted at half stage 10's, 5e-5. Why: stage 10's validation error still
# fell at its last epoch. Result (41 min, the first epoch slowed by a KLT evaluation beside it; kept epoch
# 6, validation 1.78 px, 1.90-1.99 px at epochs 9-12): test FA_5px 0.699 against stage 10's 0.691 (KLT
# 0.709), FA_2px 0.404 (0.403), RMSE_2D 10.5 against 9.8 px, TFR_0.10m 0.651 against 0.659; not kept
# (docs/training-log.md).
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: checkpoints/small_mono/model.pt
unroll: true
warmup: true
unroll_steps: 48
time_strides: [1, 2]
epochs: 12
batch_size: 4
lr: 5.0e-5
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
