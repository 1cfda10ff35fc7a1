# The paper's scale (EvD-PointOdyssey: 2,847 train / 312 test sequences from 100 / 11 scenes, at
# 240 Hz, mono+depth and stereo): stereo DAVIS346 scenes, about 28 sequences each. Needs hours of
# CPU: use --workers or --ray.
name: evd
seed: 2
train_scenes: 100
test_scenes: 11
kinds: [room, tabletop, outdoor, objects]
camera: stereo
width: 346
height: 260
seconds: 3.0
tracking_rate: 240.0
motion_scale: 8.0
events: train
bound_px: 0.5
candidates: 150
