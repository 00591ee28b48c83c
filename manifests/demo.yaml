# The demo dataset: a few small scenes, rendered fast enough for a CPU laptop.
name: demo
seed: 20251014
scenes: 6
scenes_per_shard: 3
room:
  # Small domestic rooms keep the demo fast; see docs/rooms.md for every key.
  types: {living: 1.0, bedroom: 1.0, dining: 0.6, office: 0.6, kitchen: 0.5}
  area_m2:
    living: [14.0, 24.0]
    bedroom: [10.0, 16.0]
    dining: [11.0, 18.0]
    office: [10.0, 15.0]
    kitchen: [10.0, 15.0]
  height: [2.5, 3.0]
  apartment_prob: 0.2
  clutter: [0.6, 1.2]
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
