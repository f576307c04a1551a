# Paper-like settings (Point Transformer + MNFS on TO-Scene, 4 mm voxels, 60k-point crops).
# The paper trains on 4 GPUs with batch 32; train.batch_size is the GLOBAL batch here:
#   torchrun --nproc_per_node 4 $(which tabletop) train --config training/configs/default.yaml \
#       data.train=[/data/TO_scene] data.val=[/data/TO_scene] --out runs/vanilla
data:
  train: []                # dataset roots (TO-Scene layout), split lists or scene folders
  val: []
  variant: vanilla
  train_split: train
  val_split: val
  label_map: toscene52
  voxel_size: 0.004
  max_points: 60000
  augment: true
  num_workers: 4
model:
  name: point_transformer
  widths: [32, 64, 128, 256, 512]
  enc_depths: [1, 2, 3, 5, 2]
  dec_depths: [1, 1, 1, 1, 1]
  neighbours: [8, 16, 16, 16, 16]
  grid_sizes: [0.008, 0.016, 0.032, 0.064]
  share_planes: 8
  norm: batch
  mnfs: true
  mnfs_radii: [0.02, 0.04, 0.08]
  mnfs_neighbours: [16, 16, 16]
  mnfs_channels: 32
loss:
  seg_weight: 1.0
  offset_weight: 1.0
  direction_weight: 1.0
optim:
  lr: 0.1
  momentum: 0.9
  weight_decay: 0.0001
  lr_step_every: 10
  gamma: 0.5
  grad_clip: 10.0
train:
  epochs: 100
  batch_size: 32
  seed: 0
  amp: true
  amp_dtype: bfloat16
  val_every: 1
  save_every: 10
  log_every: 50
  out_dir: runs/default
