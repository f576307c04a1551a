# Class-agnostic `objects` model on SINGLE RGB-D frames (issue 17, Done-when 7; training/models_zoo/objects.md):
# cpu_vanilla.yaml's network and optimiser with the objects label map, trained on levelled single measured
# views (benchmarks/make_frame_set.py: each view as `tabletop segment`'s frame path sees it, 8 classes held
# out) mixed with a quarter of fused clouds of the same scenes. One core:
#   python benchmarks/make_frame_set.py --sidecars data/c10{1..6}/sidecar/TO-vanilla --fused \
#       --hold-out globe cap mug file_box camera fruit bottle doll --out data/frames
#   tabletop train --config training/configs/cpu_frames.yaml \
#       data.train=[data/frames/train,data/frames/fused_train] data.train_ratios=[0.75,0.25] \
#       data.val=[data/frames/val] --out runs/frames
# (train_ratios goes with the two train folders on the command line: a config without data must load alone)
data:
  train: []
  val: []
  variant: vanilla
  label_map: training/configs/objects_map.yaml
  epoch_length: 500
  voxel_size: 0.01
  max_points: 8000
  crop: object
  crop_object_share: 0.5
  augment: true
  num_workers: 0
  val_max_scenes: 24
model:
  widths: [32, 64, 128, 256]
  enc_depths: [1, 1, 2, 1]
  dec_depths: [1, 1, 1, 1]
  neighbours: [8, 16, 16, 16]
  grid_sizes: [0.02, 0.04, 0.08]
  mnfs: true
  mnfs_radii: [0.02, 0.04, 0.08]
  mnfs_neighbours: [8, 8, 8]
  mnfs_channels: 16
loss:
  class_weighting: inverse_freq
  class_weight_power: 0.5
optim:
  name: adamw
  lr: 0.002
  weight_decay: 0.01
  milestones: [5]
  gamma: 0.2
train:
  epochs: 6
  val_every: 1
  batch_size: 2
  seed: 0
  threads: 1
  log_every: 20
  out_dir: runs/cpu_frames
