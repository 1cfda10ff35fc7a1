# Stage 10 probe of the small mono model: the stage-9 weights (checkpoints/small_mono_stage9) trained 6 epochs
# more as stage 9 was (every `medium` sequence as recorded and at twice its speed, the learning rate
# restarted at 1e-4), each sequence unrolled whole: `medium`'s sequences hold at most 30 steps, so
# `unroll_steps: 48` unrolls all of them (24 cut them at 24, 12 at twice the speed). Why: the tracker's
# error grows with a feature's age, and the test split's and the closed loop's features outlive 24 steps.
# Result (15 min, kept epoch 6, validation 1.80 px): test FA_5px 0.691 against stage 9's 0.677, RMSE_2D
# 9.8 against 10.7 px; closed-loop `office` drift over 12 episodes 5.99 against 6.13 %, ATE 0.023 against
# 0.030 m; over 12 episodes in each of the 4 bundled scenes 7.31 against 6.59 %, so it was kept beside
# the default. On session 27's build (a new tracker group's queries sent) the 48 drift 5.07 against
# 5.09 % (`office` 3.60 against 4.75 %, beyond the draw), and since session 28 it is the shipped
# checkpoints/small_mono (README, quick start and tracking section).
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: checkpoints/small_mono_stage9/model.pt
unroll: true
warmup: true
unroll_steps: 48
time_strides: [1, 2]
epochs: 6
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
