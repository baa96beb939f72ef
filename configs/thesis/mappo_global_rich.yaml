# Thesis MAPPO, global reward, rich layout, 7 rovers.
base: base.yaml
env:
  reward_type: global
  layout:
    mode: rich
algo:
  name: mappo
