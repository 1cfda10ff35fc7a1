# Stage 10 of the small mono model: the stage-9 weights (checkpoints/small_mono_stage9) trained 12 epochs more as
# stage 9 was (every `medium` sequence as recorded and at twice its speed, the learning rate restarted at
# 1e-4), with half the batches transposed (x and y swapped). Why: the generated scenes move the image
# almost only sideways (small's training tracks: median 2.8 px per step along x, 0.4 along y), and on
# small's test split stage 9's error along y grew as -1.1 x the step's y motion (a step late) where along
# x it did not (-0.01); KLT's: +0.10 and -0.07. Result (34 min, kept epoch 11, validation 1.76 px): test
# FA_5px 0.650 against stage 9's 0.677, the y error as before; not kept (docs/training-log.md).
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
