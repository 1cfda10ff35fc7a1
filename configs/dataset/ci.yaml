# Seconds of work, for the tests: two small stereo scenes (one per split).
name: ci
seed: 0
train_scenes: 1
test_scenes: 1
kinds: [room]
camera: stereo
width: 128
height: 96
seconds: 0.4
tracking_rate: 240.0
motion_scale: 20.0
events: train
bound_px: 0.5
candidates: 60
