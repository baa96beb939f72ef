# Thesis IPPO, global reward, rich layout, 7 rovers.
base: base.yaml
env:
  reward_type: global
  layout:
    mode: rich
  occupancy_grid: false
algo:
  name: ippo
