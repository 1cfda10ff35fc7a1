# The paper's mono configuration (AdamW 1e-4, weight decay 5e-4, cosine to 1e-6, batch 16). Needs a GPU.
model: paper_mono
dataset: out/datasets/evd
epochs: 100
batch_size: 16
lr: 1.0e-4
lr_min: 1.0e-6
weight_decay: 5.0e-4
points: 16
