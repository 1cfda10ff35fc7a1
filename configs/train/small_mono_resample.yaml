# Stage 5 of the shipped mono+depth model (configs/recipes/small_mono.yaml): the stage-4 weights
# (configs/train/small_mono_medium_long.yaml) trained 16 epochs more on
# the same 64 scenes of `medium`, unrolled with the warm-up windows, with the patches re-read at every
# iteration's estimates (resample: true; it has no weights of its own), so the second iteration sees
# patches centred on the first one's estimate. Why: the stage-4 weights run so at inference alone already
# track the test split better. Validation: medium's last 3 scenes, tracked whole.
model: small_mono
resample: true
dataset: out/datasets/medium
init_from: out/train/small_mono_medium_long/model.pt
unroll: true
warmup: true
unroll_steps: 24
epochs: 16
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
