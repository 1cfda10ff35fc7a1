# Stage 11 probe of the small mono model on new scenes: the stage-10 weights (checkpoints/small_mono,
# shipped since session 28) trained 8 epochs more as stage 10 was (every sequence whole, as recorded and at
# twice its speed, the learning rate restarted at 1e-4), on `medium2`: 64 scenes of medium's generator from
# a seed no other dataset uses. Why: every stage since stage 3 trained on medium's 64 scenes (about 150
# epochs in all), and stage 11 on them at half the learning rate (small_mono_whole_long) validated worse
# at its last epochs than at its 6th, which reads as over-fitting those scenes; new scenes test whether
# more data is what the model lacks. Result (session 29, 10.9 min; validation on medium2's 3 held-out
# scenes 3.10-3.43 px by epoch, kept epoch 2 at 3.10, where stage 10 scores 3.29 and stage 9 3.07):
# closed-loop drift over 12 episodes per bundled scene 5.37 % against stage 10's 5.17 % on the same machine
# (paired +0.20 [-0.97, +1.53]): lower in `tabletop` (2.43 against 3.09) and `yard` (3.93 against 5.12),
# higher in `office` (7.03 against 4.52: two episodes at 23.7 and 17.2 %). Not kept (docs/training-log.md).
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
