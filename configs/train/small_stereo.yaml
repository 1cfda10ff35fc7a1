# The shipped small stereo model (checkpoints/small_stereo): trained on the CPU on the generated 'small' dataset
# (etsim dataset generate --config small --out out/datasets/small). Validation: the last 3 train scenes.
# lr 1e-3 rather than the paper's 1e-4: a 0.35 M-parameter model with about 500 CPU steps in all.
model: small_stereo
dataset: out/datasets/small
epochs: 30
batch_size: 16
lr: 1.0e-3
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 16
