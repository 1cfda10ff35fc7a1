# A probe from the stage-10 weights (checkpoints/small_mono), not part of the recipe (docs/experiments.md):
# 12 epochs more the same way (every `medium` sequence whole, as recorded and at twice its speed), the
# learning rate restarted at half stage 10's, 5e-5. Why: the validation error still falls at the end of
# stage 10.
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
