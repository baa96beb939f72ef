# The default learner with independent critics (IPPO): the same actor and policy input as
# configs/default.yaml, a critic on the rover's own policy input instead of the occupancy grid.
base: default.yaml
env:
  occupancy_grid: false
algo:
  name: ippo
