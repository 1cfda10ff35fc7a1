# 64 more training scenes for the small models, from another seed than `small` (no scene in common with
# small's test split, which stays the benchmark). Keys: etsim/data/config.py.
name: medium
seed: 2
train_scenes: 64
test_scenes: 0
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
