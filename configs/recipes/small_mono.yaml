# The shipped mono+depth model, checkpoints/small_mono: `etsim train --recipe small_mono [--out DIR]`.
# Each stage trains into DIR/<stage> (default out/train/<stage>) from the model of the stage before;
# stages 1-2 on the `small` dataset, 3-10 on `medium` (etsim dataset generate --config small|medium
# --out out/datasets/small|medium). The last stage's model.pt is checkpoints/small_mono/model.pt.
stages:
  - small_mono              # 1: single windows from the truth
  - small_mono_unrolled     # 2: unrolled through the tracker's window schedule, warm-up windows
  - small_mono_medium       # 3: the 64 scenes of `medium`
  - small_mono_medium_long  # 4: 30 more epochs, the learning rate restarted
  - small_mono_resample     # 5: patches re-read at each refinement (resample: true)
  - small_mono_multiscale   # 6: shift correlations at 1 and 3 px cells too
  - small_mono_fast         # 7: every sequence also at twice its speed
  - small_mono_fast_long    # 8: 14 more epochs, restarted
  - small_mono_fast_longer  # 9: 12 more epochs, restarted
  - small_mono_whole        # 10: each sequence unrolled whole
