# The README's `make demo`: a tiny model from scratch on the demo shards, a few CPU minutes.
# `hamtrain fit --config training/configs/demo.yaml --data out/demo --out out/train`
data:
  resolutions: [[224, 168]]
  pairs_per_scene: 4
model:
  size: tiny
  freeze_encoder: false   # no pretrained encoder offline: a frozen random encoder would not learn
optim:
  lr: 3.0e-4
  warmup_steps: 20
train:
  steps: 100000
  minutes: 3
  batch_size: 2
  checkpoint_every: 50
  image_every: 50
