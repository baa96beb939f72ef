# Thesis MAPPO, global reward, fixed layout, 7 rovers.
base: base.yaml
env:
  reward_type: global
  layout:
    mode: fixed
algo:
  name: mappo
