# A tiny model that trains in seconds on a CPU: for smoke tests and debugging the data path.
#   tabletop train --config training/configs/smoke.yaml data.train=[DATASET_ROOT] --out runs/smoke
data:
  train: []
  val: []
  label_map: toscene52+background
  voxel_size: 0.005
  max_points: 4000
  augment: false
  num_workers: 0
model:
  widths: [16, 32, 64]
  enc_depths: [1, 1, 1]
  dec_depths: [1, 1, 1]
  neighbours: [8, 8, 8]
  grid_sizes: [0.02, 0.05]
  mnfs: true
  mnfs_radii: [0.02, 0.04, 0.08]
  mnfs_neighbours: [8, 8, 8]
  mnfs_channels: 16
optim:
  lr: 0.05
  lr_step_every: 10
  gamma: 0.5
train:
  epochs: 5
  batch_size: 2
  seed: 0
  log_every: 0
  out_dir: runs/smoke
