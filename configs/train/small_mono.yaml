# Stage 1 of the shipped mono+depth model (configs/recipes/small_mono.yaml, which
# ends in checkpoints/small_mono; docs/model-and-training.md): single windows from the truth on the generated
# 'small' dataset (etsim dataset generate --config small --out out/datasets/small). Validation: the last 3
# train scenes. CPU budget, so not the paper's optimiser settings: lr 1e-3 (not 1e-4) and batch 4 (not
# 16), i.e. 4x the optimiser steps for the same compute; at batch 16 the first 56 steps do not move the
# validation error.
model: small_mono
dataset: out/datasets/small
epochs: 35
batch_size: 4
lr: 1.0e-3
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 20
