# Thesis IPPO, local reward, fixed layout, 7 rovers.
base: base.yaml
env:
  reward_type: local
  layout:
    mode: fixed
  occupancy_grid: false
algo:
  name: ippo
