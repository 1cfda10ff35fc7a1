# The default sensor with nominal thresholds drawn per sequence from U(0.15, 0.3), as training data
# generators do (EvTexture, CARLA and IEBCS use 0.3; v2e and esim_torch 0.2).
pos_thres: 0.2
neg_thres: 0.2
sigma_thres: 0.03
threshold_range: [0.15, 0.3]
cutoff_hz: 300.0
filter_tolerance: 0.01
leak_rate_hz: 0.01
leak_rate_cov_decades: 0.1
shot_noise_rate_hz: 0.001
hot_pixel_fraction: 0.0
hot_pixel_rate_hz: 100.0
refractory_period_s: 0.0005
linlog_knee_dn: 20.0
random_initial_reference: true
