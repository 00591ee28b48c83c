# The HAMSt3R paper's data recipe (ICCV 2025), as far as this engine goes:
# ~10k indoor scenes with ~5 people each, ~52 images per scene at up to 518 px, views from
# orbits around the people, free views and short camera moves. Cost measured end to end (~8 CPU-min
# and 93 MB per scene on CPU, 87 % of it RGB) and extrapolated to 10k scenes: docs/scale.md
# ("The paper's recipe"); reproduce with bench/generate.py --part recipe.
name: hamst3r
seed: 20250822
scenes: 10000
scenes_per_shard: 4
room:
  apartment_prob: 0.35
persons:
  count: [3, 7]
  count_mode: 5.0
  sitting_prob: 0.35
cameras:
  views: 52
  width: 518
  height: 392
  mix_rigs: true  # the 52 views split over every rig by weight
  rigs: {arc: 0.3, ring: 0.2, free: 0.35, video: 0.15}
  hfov_deg: [45.0, 80.0]
  distance: [1.6, 4.5]
  height_m: [0.8, 2.2]
  video_frames: [8, 8]
render:
  preset: default
workers:
  recycle_after: 8  # 52 views per scene: recycle Blender sooner
