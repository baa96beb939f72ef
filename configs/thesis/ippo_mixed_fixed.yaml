# Thesis IPPO, mixed reward, fixed layout, 7 rovers.
base: base.yaml
env:
  reward_type: mixed
  layout:
    mode: fixed
  occupancy_grid: false
algo:
  name: ippo
