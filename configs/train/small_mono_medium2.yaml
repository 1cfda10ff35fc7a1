# A probe from the stage-10 weights (checkpoints/small_mono) on new scenes, not part of the recipe
# (docs/experiments.md): 8 epochs more as stage 10 (every sequence whole, as recorded and at twice its
# speed, the learning rate restarted at 1e-4), on `medium2`: 64 scenes of medium's generator from a seed
# no other dataset uses. Why: every stage from stage 3 on trains on medium's 64 scenes (about 150 epochs
# in all); new scenes test whether more data is what the model lacks.
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium2
init_from: checkpoints/small_mono/model.pt
unroll: true
warmup: true
unroll_steps: 48
time_strides: [1, 2]
epochs: 8
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
