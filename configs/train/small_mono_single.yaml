# A single-refinement probe from the stage-10 weights (checkpoints/small_mono), for speed, not part of the
# recipe (docs/experiments.md): 6 epochs more as stage 10 (every `medium` sequence whole, as recorded and
# at twice its speed, the learning rate restarted at 1e-4), with one refinement per window
# (`iterations: 1`), which reads the patches and runs the Mamba groups once per window instead of twice:
# about half the latency per tracking step (benchmarks/tracker.py --iterations 2 1).
model: small_mono_multiscale
resample: true
iterations: 1
dataset: out/datasets/medium
init_from: checkpoints/small_mono/model.pt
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
