# Thesis MAPPO, mixed reward, rich layout, 7 rovers.
base: base.yaml
env:
  reward_type: mixed
  layout:
    mode: rich
algo:
  name: mappo
