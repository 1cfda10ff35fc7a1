# Stage 2 of the earlier small stereo line (its init_from is where stage 1 trains by default): the stage-1 weights
# (configs/train/small_stereo.yaml) trained unrolled, i.e. on whole
# 24-step sequences through the tracker's window schedule, each window starting from the model's own
# estimates (etsim.train.unroll), so it learns to correct the drift it carries in from earlier windows;
# with the warm-up windows [0, 2), [0, 4) before [0, 6), so no new step starts more than 2 steps of motion
# from an estimate. Validation: the last 3 train scenes, tracked whole. lr 1e-4 (the paper's; a tenth of
# stage 1's) for a fine-tune; batch 4 sequences.
model: small_stereo
dataset: out/datasets/small
init_from: out/train/small_stereo/model.pt
unroll: true
warmup: true
unroll_steps: 24
epochs: 30
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
