# The EventVO environment's defaults (etsim/envs/config.py): a DAVIS346 at 240 tracking steps per second.
width: 346
height: 260
tracking_rate_hz: 240.0
episode_seconds: 10.0
max_features: 64            # M feature slots per action
action_mode: features       # features: ids + camera-frame points + valid; pose: the agent's own T_wc
events: default             # event preset (configs/events/) or event config YAML path
render:                     # adaptive rendering between tracking steps
  bound_px: 0.5
  min_rate_hz: 240.0
  max_rate_hz: 20000.0
depth_noise:                # mono+depth: Z (1 + N(0, rel_sigma)), then a share of pixels reads 0
  rel_sigma: 0.0
  dropout: 0.0
odometry:                   # the VO backend's RANSAC (etsim/vo/odometry.py)
  threshold_m: 0.02
  iterations: 100
  min_inliers: 8
  keyframe_steps: 48        # the reference keyframe is renewed after this many steps
  keyframe_min_overlap: 0.5 # or when fewer of its features are inliers now
  velocity_steps: 12        # the constant-velocity fallback spans the fits of the last 12 steps
pilot:
  mode: closed_loop         # closed_loop: steered from the estimated pose; open_loop: the scene's trajectory
  max_speed_m_s: 3.0
  max_angular_speed_deg_s: 360.0
  correction_time_s: 0.25   # the estimated offset from the path is corrected with this time constant (0: in one step)
oracle:                     # info["oracle"]: ground-truth body-attached features
  refill_below: 0.75
  border_px: 2
termination:
  max_drift_m: 1.0          # position error of the estimate
  bounds_margin_m: 0.5      # around the reference path's bounding box
