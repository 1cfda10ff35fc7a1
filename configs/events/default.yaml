# v2e's command-line defaults (v2e_args.py): a DAVIS346 in good light. Keys: etsim/events/config.py.
pos_thres: 0.2
neg_thres: 0.2
sigma_thres: 0.03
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
