# Thesis IPPO, local reward, rich layout, 7 rovers.
base: base.yaml
env:
  reward_type: local
  layout:
    mode: rich
  occupancy_grid: false
algo:
  name: ippo
