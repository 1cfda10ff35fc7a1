# A larger held-out test set for the small models: 100 scenes of `small`'s generator and settings, all
# test, from a seed no dataset uses (small 1, medium and evd 2, ci 0: a scene's seed is (seed, index), so
# seed 2's first scenes would be medium's training scenes); 300 sequences in 77 scenes, 20 min on 2 cores.
# small's own test split has 3 scenes with test sequences (13 sequences), too few to rank two trackers:
# two sequences of fast motion over a repeating floor texture move the mean FA_5px by 0.06
# (docs/tracking-eval.md). Keys: etsim/data/config.py.
name: small_test
seed: 7
train_scenes: 0
test_scenes: 100
kinds: [room, tabletop, outdoor, objects]
camera: stereo
width: 240
height: 180
seconds: 0.5
tracking_rate: 240.0
motion_scale: 12.0
events: train
bound_px: 0.5
candidates: 120
