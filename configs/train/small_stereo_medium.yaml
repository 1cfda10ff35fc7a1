# Stage 3 of the earlier small stereo line (its init_from is where stage 2 trains by default): the stage-2 weights
# (configs/train/small_stereo_unrolled.yaml) trained on, unrolled with
# the warm-up windows as in stage 2, over the 64 training scenes of the `medium` dataset
# (configs/dataset/medium.yaml: another seed, so no scene in common with small's test split). Why: on
# small's scenes the validation error flattens while the training loss keeps falling: more scenes, not
# more epochs. Validation: medium's last 3 scenes, tracked whole.
model: small_stereo
dataset: out/datasets/medium
init_from: out/train/small_stereo_unrolled/model.pt
unroll: true
warmup: true
unroll_steps: 24
epochs: 12
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
