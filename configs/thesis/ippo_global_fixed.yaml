# Thesis IPPO, global reward, fixed layout, 7 rovers.
base: base.yaml
env:
  reward_type: global
  layout:
    mode: fixed
  occupancy_grid: false
algo:
  name: ippo
