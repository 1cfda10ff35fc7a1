# The shipped small stereo model (checkpoints/small_stereo): trained on the CPU on the generated 'small' dataset
# (etsim dataset generate --config small --out out/datasets/small). Validation: the last 3 train scenes.
model: small_stereo
dataset: out/datasets/small
epochs: 40
batch_size: 16
lr: 5.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 16
