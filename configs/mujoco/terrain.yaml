# The terrain rung, default rover: the slide rover on each layout's seeded heightfield (hills, craters,
# roughness; env.mujoco.terrain), ground-relative LIDAR, rendered occupancy. Everything else: mujoco/slide.
base: slide.yaml
env:
  mujoco:
    world: terrain
