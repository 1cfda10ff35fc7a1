# 64 more training scenes from a seed no other dataset uses (ci 0, small 1, medium and evd 2, small_test
# 7): new scenes of the same generator as medium's, for training past them. Keys: etsim/data/config.py.
name: medium2
seed: 3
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
