# Stage 7 of the shipped mono+depth model (configs/recipes/small_mono.yaml): the stage-6 weights
# (configs/train/small_mono_multiscale.yaml) trained 12 epochs on the
# 64 scenes of `medium`, every sequence both as recorded and at twice its speed (time_strides: every 2nd
# step, the events of both steps merged), unrolled with the warm-up windows and resample. Why: the model
# loses fast points most, and medium's training tracks move over 5 px per step in 19 % of cases against
# 41 % in small's test split.
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: out/train/small_mono_multiscale/model.pt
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
