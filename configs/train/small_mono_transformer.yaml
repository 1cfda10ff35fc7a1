# The Transformer ablation of the small mono model (checkpoints/small_mono_transformer), trained like
# small_mono (configs/train/small_mono.yaml) but for 20 epochs.
model: small_mono_transformer
dataset: out/datasets/small
epochs: 20
batch_size: 4
lr: 1.0e-3
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 20
