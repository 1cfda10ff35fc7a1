# Stage 10 of the small mono model: the stage-9 weights (checkpoints/small_mono_stage9) trained 10 epochs more as
# stage 9 was (every `medium` sequence as recorded and at twice its speed, the learning rate restarted at
# 1e-4), with half the sequences upside down (flip_vertical). Why: only the horizontal flip made the data
# symmetric, and on small's test split stage 9 drifts along its own -y (0.6 px by steps 4-12, 1.1 px by
# 13-99), whichever image axis it tracks: a common drift of every feature, which a VO reads as rotation.
# Result (24 min, kept epoch 3, validation 1.75 px): test FA_5px 0.658 against stage 9's 0.677, the -y
# drift as before (-0.73 / -1.14 px), closed loop 22 % against 23 %; not kept (README).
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
