# Stage 6 of the shipped mono+depth model (configs/recipes/small_mono.yaml): the stage-5 weights
# (configs/train/small_mono_resample.yaml) with shift correlations at
# two more scales (configs/model/small_mono_multiscale.yaml: 1 px cells to +-3 px, 3 px cells to +-9 px),
# whose inputs start at zero weight, trained 16 epochs on the 64 scenes of `medium`, unrolled with the
# warm-up windows and resample, as stage 5. Why: the stage-5 model loses fast points at their first step
# (those moving more than 5 px in it) far more often than KLT; the 2 px cells of the first correlation
# end at +-6 px, and they are coarse for the sub-pixel motion of slow points.
model: small_mono_multiscale
resample: true
dataset: out/datasets/medium
init_from: out/train/small_mono_resample/model.pt
unroll: true
warmup: true
unroll_steps: 24
epochs: 16
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
checkpoint_every: 5
