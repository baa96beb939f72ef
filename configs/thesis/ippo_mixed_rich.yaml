# Thesis IPPO, mixed reward, rich layout, 7 rovers.
base: base.yaml
env:
  reward_type: mixed
  layout:
    mode: rich
  occupancy_grid: false
algo:
  name: ippo
