# Real TO-Scene scenes mixed with synthetic ones from `tabletop generate` (loaders.torch.MixedDataset).
# Each epoch draws exactly epoch_length items: 70 % real, 30 % synthetic, shuffled per epoch.
#   tabletop train --config training/configs/mixed.yaml --out runs/mixed
data:
  train: [data/TO_scene, data/synth]    # a real TO-Scene root and a generated one (both TO-vanilla/train)
  train_ratios: [0.7, 0.3]
  train_label_maps: [toscene52, toscene52]
  epoch_length: 4000
  val: [data/TO_scene]                  # validate on real scenes only
  variant: vanilla
  label_map: toscene52
  voxel_size: 0.004
  max_points: 60000
  num_workers: 4
model:
  mnfs: true
optim:
  lr: 0.1
  lr_step_every: 10
  gamma: 0.5
train:
  epochs: 60
  batch_size: 16
  out_dir: runs/mixed
