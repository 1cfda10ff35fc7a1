# A tried stage 4 of the small stereo model, not shipped: the stage-3 weights (checkpoints/small_stereo_stage3,
# from configs/train/small_stereo_medium.yaml) given what took the mono model from test FA_5px 0.557 to
# 0.677 in stages 5-9, in one run: patches re-read at each refinement (resample), shift correlations at 1
# and 3 px cells too (configs/model/small_stereo_multiscale.yaml; the new inputs start at zero weight) and
# every `medium` sequence both as recorded and at twice its speed (time_strides), unrolled with the
# warm-up windows. Why: stage 3 reached FA_5px 0.387 on small's test split against KLT's 0.647. It reached
# 0.369 (40 min, 2 threads; validation 2D error 9.56 px at its best epoch against stage 3's 10.27).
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
