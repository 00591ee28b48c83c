# The paper's setting: DUNE ViT-B/14 encoder (frozen), ViT-B decoders initialised from MASt3R,
# 50 % human-centric (our shards) + 50 % generic multi-view data (pointmaps + matching only),
# images at most 518 px, several aspect ratios (one per batch), bf16 on GPU.
# Fill in the paths; run with torchrun for several GPUs:
#   torchrun --nproc_per_node 8 -m training.cli fit --config training/configs/hamst3r_base.yaml --out runs/base
data:
  sources:
    - {path: /data/hamgen/train, kind: hamgen, weight: 0.5}
    - {path: /data/hamgen/rooms-no-people, kind: hamgen, weight: 0.25, generic: true}
    # mask_sky: MASt3R trains MegaDepth with mask_sky (frames mark sky by <frame>.sky.png or depth < 0)
    - {path: /data/dust3r/megadepth, kind: dust3r, weight: 0.25, mask_sky: true}
  heldout: /data/hamgen/heldout
  resolutions: [[518, 392], [518, 336], [518, 294], [392, 518], [518, 518]]
  pairs_per_scene: 8
  shuffle_buffer: 256
model:
  size: base
  encoder_weights: /weights/dune_vitb14_448.pth
  decoder_weights: /weights/MASt3R_ViTLarge_BaseDecoder_512_catmlpdpt_metric.pth
  freeze_encoder: true
loss:
  metric_scale: true
  sky_loss_value: 2.0   # MASt3R's Regr3D: sky pixels teach low confidence
  # MASt3R's published n_corres 8192, nneg 0.5: up to 4096 matches per pair, the rest of the
  # 8192 rows non-matching pixels that only enlarge InfoNCE's denominators
  match_max: 8192
  match_nneg: 0.5
  seg_points: 12544
optim:
  lr: 1.0e-4
  weight_decay: 0.05
  warmup_steps: 2000
  accum_steps: 2
train:
  steps: 100000
  batch_size: 8
  workers: 8
  checkpoint_every: 1000
  image_every: 1000
  eval_every: 5000
