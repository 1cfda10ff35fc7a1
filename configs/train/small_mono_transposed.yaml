# A probe from the stage-9 weights, not part of the recipe (docs/experiments.md): 12 epochs more as stage 9
# (every `medium` sequence as recorded and at twice its speed, the learning rate restarted at 1e-4), with
# half the batches transposed (x and y swapped). Why: the generated scenes move the image almost only
# sideways (small's training tracks: median 2.8 px per step along x, 0.4 along y), and a model trained on
# them follows vertical motion a step late.
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: checkpoints/small_mono_stage9/model.pt
unroll: true
warmup: true
unroll_steps: 24
time_strides: [1, 2]
transpose: true
epochs: 12
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
