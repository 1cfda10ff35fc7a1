# Stage 4 of the shipped stereo model (configs/recipes/small_stereo.yaml): the small stereo model with
# the concat fusion (configs/model/small_stereo_concat.yaml) started from the mono+depth model's stage-9
# weights (configs/train/small_mono_fast_longer.yaml), which track 2D far better than the earlier stereo line
# (validation 1.74 px against 10.27 px). Everything but the disparity head carries over
# (etsim.train.transfer: the patch CNN without the depth channel, the correlation MLP without the
# depth-motion column, the fusion with the right view's columns at zero, the backbone, the x, y and
# confidence heads). Then trained as mono's stages 7-9: `medium`, unrolled with the warm-up windows,
# patches re-read at each refinement, every sequence at 1x and 2x speed. The disparity at the queries
# starts 0.3 px from the truth (disparity_noise_px), about what the tracker's stereo match gives there
# (its median error is 0.16 px, 90 % under 0.62 px): with the default 1 px the disparity head learns to
# move good matches by about 1.3 px.
model: small_stereo_concat
resample: true
dataset: out/datasets/medium
init_from: out/train/small_mono_fast_longer/model.pt
unroll: true
warmup: true
unroll_steps: 24
time_strides: [1, 2]
epochs: 8
batch_size: 4
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 12
disparity_noise_px: 0.3
checkpoint_every: 5
