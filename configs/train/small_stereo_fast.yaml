# A probe from stereo stage 3 (checkpoints/small_stereo_stage3), not part of the recipe
# (docs/experiments.md): all of mono's stages 5-9 in one run: patches re-read at each refinement
# (resample), shift correlations at 1 and 3 px cells too (configs/model/small_stereo_multiscale.yaml; the
# new inputs start at zero weight) and every `medium` sequence both as recorded and at twice its speed
# (time_strides), unrolled with the warm-up windows.
model: small_stereo_multiscale
resample: true
dataset: out/datasets/medium
init_from: checkpoints/small_stereo_stage3/model.pt
unroll: true
warmup: true
unroll_steps: 24
time_strides: [1, 2]
epochs: 10
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
