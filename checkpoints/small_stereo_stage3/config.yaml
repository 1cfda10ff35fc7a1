{model: small_stereo, dataset: out/datasets/medium, split: train, val_scenes: 3, epochs: 12, batch_size: 4, lr: 0.0001,
  lr_min: 1.0e-06, weight_decay: 0.0005, grad_clip: 1.0, points: 12, init_noise_px: 1.0, disparity_noise_px: 1.0,
  flip: true, unroll: true, unroll_steps: 24, warmup: true, init_from: checkpoints/small_stereo/model.pt, seed: 0,
  amp: auto, device: auto, workers: 0, checkpoint_every: 5}
