# Stage 10 probe of the small mono model: the stage-9 weights (checkpoints/small_mono_stage9) trained 12 epochs
# more as stage 9 was (every `medium` sequence as recorded and at twice its speed, the learning rate
# restarted at 1e-4), with an L1 loss on each step's 2D motion beside the paper's terms. Why: stage 9
# follows small steps short (small's test split: per-step gain 0.79-0.86 for steps under 1.5 px, KLT
# 0.97-1.02), which the position terms hardly see (docs/training-log.md).
# Result (35 min, kept epoch 7, validation 1.74 px): test FA_5px 0.675 against stage 9's 0.677, the y
# gain as before (0.73-0.89); not kept (docs/training-log.md).
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: checkpoints/small_mono_stage9/model.pt
unroll: true
warmup: true
unroll_steps: 24
time_strides: [1, 2]
motion_loss_weight: 1.0
epochs: 12
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
