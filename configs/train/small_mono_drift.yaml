# small_mono trained with a 3 px per-point offset in the simulated previous window (the drift a streaming
# tracker carries from window to window; small_mono itself sees only 1 px of per-step noise). Otherwise as
# small_mono: the 'small' dataset, validation on its last 3 train scenes.
# CPU budget, so not the paper's optimiser settings: lr 1e-3 (not 1e-4) and batch 4 (not 16), i.e. 4x the
# optimiser steps for the same compute; at batch 16 the first 56 steps did not move the validation error.
model: small_mono
dataset: out/datasets/small
epochs: 30
batch_size: 4
lr: 1.0e-3
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
init_offset_px: 3.0
checkpoint_every: 20
