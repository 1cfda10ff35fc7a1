# Stage 9 of the shipped mono+depth model (configs/recipes/small_mono.yaml): the stage-8 weights
# (configs/train/small_mono_fast_long.yaml) trained 12 epochs more the
# same way (every `medium` sequence as recorded and at twice its speed), the learning rate restarted at
# 1e-4. Why: the validation error still falls at the end of stage 8.
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: out/train/small_mono_fast_long/model.pt
unroll: true
warmup: true
unroll_steps: 24
time_strides: [1, 2]
epochs: 12
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
