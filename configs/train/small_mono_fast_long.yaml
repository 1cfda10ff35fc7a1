# Stage 8 of the shipped mono+depth model (configs/recipes/small_mono.yaml): the stage-7 weights
# (configs/train/small_mono_fast.yaml) trained 14 epochs more the same
# way (every `medium` sequence as recorded and at twice its speed), the learning rate restarted at 1e-4,
# as stage 4 restarts stage 3. Why: the validation error still falls at the end of stage 7, and the
# closed-loop env's features move 4 px per step (median; 90 %: 5.8), where the model loses most tracks.
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: out/train/small_mono_fast/model.pt
unroll: true
warmup: true
unroll_steps: 24
time_strides: [1, 2]
epochs: 14
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
