# v2e's 'noisy' preset: low light (slow photoreceptor, strong shot noise and leak), larger mismatch.
pos_thres: 0.2
neg_thres: 0.2
sigma_thres: 0.05
cutoff_hz: 30.0
filter_tolerance: 0.01
leak_rate_hz: 0.1
leak_rate_cov_decades: 0.1
shot_noise_rate_hz: 5.0
hot_pixel_fraction: 0.0
refractory_period_s: 0.0
linlog_knee_dn: 20.0
random_initial_reference: true
