# The CPU recipe that learns (docs/training.md): about 1 hour of training on one core of a 2-core machine;
# the shipped `default` model (training/models_zoo/default.md) is this file on 300 generated scenes.
# Differences from cpu.yaml, each measured in docs/training.md: crops of 8k points, half of them centred on a
# random object (cpu.yaml's random 12k crops were 84 % background and 13 % held no object; 90 % object-centred
# crops made a model trained on scenes with rooms take the floor and furniture for objects) and an
# inverse-square-root class-frequency weighted cross-entropy (unweighted, small classes were never learnt),
# and AdamW (SGD 0.05 had learnt only the class prior after 2 epochs: val mIoU 0.025).
#   tabletop generate --out data/van --preset vanilla --num-scenes 300 --seed 101 \
#       sensor.width=424 sensor.height=240 sensor.num_views=6 physics.collision=convex
#   tabletop train --config training/configs/cpu_vanilla.yaml data.train=[data/van] data.val=[data/van] --out runs/van
data:
  train: []
  val: []
  variant: vanilla
  label_map: toscene52+background
  voxel_size: 0.01
  max_points: 8000
  crop: object
  crop_object_share: 0.5
  augment: true
  num_workers: 0
  val_max_scenes: 12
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
  milestones: [11, 13]
  gamma: 0.2
train:
  epochs: 14
  val_every: 2
  batch_size: 2
  seed: 0
  threads: 1
  log_every: 20
  out_dir: runs/cpu_vanilla
