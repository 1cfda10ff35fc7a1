# Stage 2 for the small mono model: the shipped stage-1 weights (configs/train/small_mono.yaml ->
# checkpoints/small_mono) trained unrolled, i.e. on whole 24-step sequences through the tracker's window
# schedule, each window starting from the model's own estimates (etsim.train.unroll), so it learns to
# correct the drift it carries in from earlier windows. Validation: the last 3 train scenes, unrolled over
# whole sequences (the tracker's errors). lr 1e-4 (the paper's; a tenth of stage 1's) for a fine-tune;
# batch 4 sequences (CPU budget). Measured on the 'small' dataset: no gain over stage 1 (README, Model),
# so checkpoints/ ships stage 1.
model: small_mono
dataset: out/datasets/small
init_from: checkpoints/small_mono/model.pt
unroll: true
unroll_steps: 24
epochs: 30
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
