# The shipped stereo model, checkpoints/small_stereo: `etsim train --recipe small_stereo [--out DIR]`.
# It starts from the mono+depth model of stage 9 (etsim.train.transfer), so its first nine stages are
# small_mono's: with the same DIR, the ones `etsim train --recipe small_mono` finished are skipped.
# The last stage's model.pt is checkpoints/small_stereo/model.pt.
stages:
  - small_mono
  - small_mono_unrolled
  - small_mono_medium
  - small_mono_medium_long
  - small_mono_resample
  - small_mono_multiscale
  - small_mono_fast
  - small_mono_fast_long
  - small_mono_fast_longer
  - small_stereo_from_mono  # stereo stage 4: the concat-fusion stereo model from the stage-9 mono+depth weights
  - small_stereo_long       # stereo stage 5: 8 more epochs, the learning rate restarted
