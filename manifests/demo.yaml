# The demo dataset: a few small scenes, rendered fast enough for a CPU laptop.
name: demo
seed: 20251014
scenes: 6
scenes_per_shard: 3
room:
  size_x: [4.0, 6.0]
  size_y: [4.0, 6.0]
  height: [2.5, 3.0]
persons:
  count: [1, 3]
  spacing: 0.3
cameras:
  views: 4
  width: 224
  height: 168
  hfov_deg: [55.0, 70.0]
  distance: [2.2, 3.5]
  height_m: [1.0, 1.8]
  arc_deg: 120.0
render:
  preset: default
