# A model that learns on a laptop CPU in about 1.5 hours: 4 stages (32-256), 1 cm voxels, 12k-point crops,
# batch 2. The numbers it reaches on 100 generated scenes are in the README ("Training on a CPU").
#   tabletop generate --preset crowd --num-scenes 100 --out data/crowd100 sensor.width=424 sensor.height=240 sensor.num_views=6
#   tabletop train --config training/configs/cpu.yaml data.train=[data/crowd100] data.val=[data/crowd100] \
#       data.variant=crowd --out runs/cpu
data:
  train: []
  val: []
  variant: vanilla
  label_map: toscene52+background
  voxel_size: 0.01
  max_points: 12000
  augment: true
  num_workers: 0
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
optim:
  lr: 0.05
  lr_step_every: 14
  gamma: 0.5
train:
  epochs: 40
  val_every: 10
  batch_size: 2
  seed: 0
  log_every: 0
  out_dir: runs/cpu
