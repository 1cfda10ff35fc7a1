# Stage 4 of the shipped mono+depth model (configs/recipes/small_mono.yaml): the stage-3 weights
# (configs/train/small_mono_medium.yaml) trained 30 epochs more on the
# same 64 scenes of `medium`, unrolled with the warm-up windows, the learning rate restarted. Why: at the
# end of stage 3 the training loss is at the validation loss and the validation error still falls:
# longer, not yet more scenes. Validation: medium's last 3 scenes, tracked whole.
model: small_mono
dataset: out/datasets/medium
init_from: out/train/small_mono_medium/model.pt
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
