# A probe from the stage-9 weights, not part of the recipe (docs/experiments.md): 12 epochs more as stage 9
# (every `medium` sequence as recorded and at twice its speed, the learning rate restarted at 1e-4), with
# an L1 loss on each step's 2D motion beside the paper's terms. Why: the model follows small steps short
# (a per-step gain of 0.79-0.86 for steps under 1.5 px, KLT 0.97-1.02), which the position terms hardly
# see.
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
