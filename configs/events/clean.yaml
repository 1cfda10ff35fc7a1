# v2e's 'clean' preset: ideal pixels apart from threshold mismatch; no low-pass, no noise, no dead time.
pos_thres: 0.2
neg_thres: 0.2
sigma_thres: 0.02
cutoff_hz: 0.0
leak_rate_hz: 0.0
leak_rate_cov_decades: 0.0
shot_noise_rate_hz: 0.0
hot_pixel_fraction: 0.0
refractory_period_s: 0.0
linlog_knee_dn: 20.0
random_initial_reference: false
