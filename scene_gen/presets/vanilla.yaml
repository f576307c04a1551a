# TO-Vanilla-like: one table with its immediate surroundings and a few objects on it.
# Values not given here keep the defaults documented in scene_gen/dataset/config.py.
scene:
  num_objects: [3, 6]
output:
  variant: vanilla
