# The learning-signal run of docs/training.md: tiny model, <= 30 CPU minutes, 2 threads.
data:
  resolutions: [[224, 168]]
  pairs_per_scene: 4
  heldout_pairs: 24
model:
  size: tiny
  freeze_encoder: false
optim:
  lr: 5.0e-4
  warmup_steps: 30
train:
  steps: 100000
  minutes: 28
  batch_size: 2
  threads: 2
  checkpoint_every: 100
  image_every: 100
