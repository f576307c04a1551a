# TO-Crowd-like: the same tables, many more objects (the dataset averages about 13 per scene).
scene:
  num_objects: [10, 25]
  min_gap: 0.005
  edge_margin: 0.02
output:
  variant: crowd
