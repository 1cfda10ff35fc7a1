# A probe from the stage-9 weights, not part of the recipe (docs/experiments.md): 10 epochs more as stage 9
# (every `medium` sequence as recorded and at twice its speed, the learning rate restarted at 1e-4), with
# half the sequences upside down (flip_vertical). Why: only the horizontal flip makes the data symmetric,
# and the stage-9 model drifts along its own -y whichever image axis it tracks: a common drift of every
# feature, which a VO reads as rotation.
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: checkpoints/small_mono_stage9/model.pt
unroll: true
warmup: true
unroll_steps: 24
time_strides: [1, 2]
flip_vertical: true
epochs: 10
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
