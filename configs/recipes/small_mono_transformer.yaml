# The Transformer ablation, checkpoints/small_mono_transformer: one stage, 20 epochs on `small`
# (etsim dataset generate --config small --out out/datasets/small).
stages:
  - small_mono_transformer
