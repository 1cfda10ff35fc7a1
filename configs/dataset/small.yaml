# Enough to train the CPU-sized model: tens of stereo scenes at DAVIS240 size (tracks are 31 x 31
# patches, so the model does not depend on the image size). Keys: etsim/data/config.py.
name: small
seed: 1
train_scenes: 20
test_scenes: 4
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
