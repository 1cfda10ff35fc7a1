# Stage 10, the last, of the shipped mono+depth model (configs/recipes/small_mono.yaml; into checkpoints/small_mono):
# the stage-9 weights (configs/train/small_mono_fast_longer.yaml) trained 6 epochs more as stage 9 (every `medium` sequence as recorded and
# at twice its speed, the learning rate restarted at 1e-4), each sequence unrolled whole: `medium`'s
# sequences hold at most 30 steps, so `unroll_steps: 48` unrolls all of them (24 would cut them at 24, 12
# at twice the speed). Why: the tracker's error grows with a feature's age, and the test split's and the
# closed loop's features outlive 24 steps. What it measured: docs/experiments.md.
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: out/train/small_mono_fast_longer/model.pt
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
