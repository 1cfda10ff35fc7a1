# A single-refinement probe of the small mono model, for speed: stage 10's weights
# (checkpoints/small_mono, shipped since session 28) trained 6 epochs more as stage 10 was (every `medium`
# sequence whole, as recorded and at twice its speed, the learning rate restarted at 1e-4), with one
# refinement per window (`iterations: 1`), which reads the patches and runs the Mamba groups once per
# window instead of twice: about half the latency per tracking step (benchmarks/tracker.py --iterations 2
# 1: 9.0 -> 4.6-4.8 ms, 20 points, 2 threads). Result (session 26, 13.1 min, kept epoch 3, validation 2.00
# px against stage 10's 1.80): on the 300-sequence small_test FA_5px 0.829 (stage 10 0.858; stage 10 run
# at one refinement without this training 0.825; KLT 0.815: +0.014 [-0.014, +0.042] against KLT), RMSE_2D
# 4.45 px (3.91, 4.18, 5.86); closed-loop `office` drift over 12 episodes 10.02 % (stage 10 5.99 %: +4.04
# [+1.11, +6.94] paired by episode). Not kept: one refinement is fast enough but not accurate enough
# (docs/tracker-latency-log.md).
model: small_mono_multiscale
resample: true
iterations: 1
dataset: out/datasets/medium
init_from: checkpoints/small_mono/model.pt
unroll: true
warmup: true
unroll_steps: 48
time_strides: [1, 2]
epochs: 6
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
