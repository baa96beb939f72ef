# Which physical knob opens the kinematic-to-MuJoCo gap (results/fidelity_knobs): the fidelity ladder's
# kinematic IPPO policies (configs/ablations/fidelity.yaml: 3.0M agent-samples, 3 seeds, reused from
# results/fidelity) evaluated on the kinematic model and on the slide rover with one knob at a time moved:
# toward the kinematic model (stiffer gains and more force, a longer guidance period: the rover reaches its
# setpoint as the kinematic model assumes; finer timesteps than the slide rover's 0.01 s), or away from it
# (soft gains, a low force limit, a short guidance period, the diffdrive rover, the diffdrive rover on slippery
# ground, LIDAR noise, one step of action latency). The report ranks the knobs by how much each shrinks the gap.
#   mjswarm-ablate configs/ablations/fidelity_knobs.yaml --resume --workers 1 --threads 1 --reuse results/fidelity
# The training settings are the ladder's kinematic rung's exactly, so --reuse finds its policies by digest.
# The fault axis (issue #20, item 5) moves the thesis's untested assumptions on both backends, one knob at a time
# (env.faults: a rover failing mid-episode, pose-estimate noise on the policy's own position, LIDAR beam dropout).
name: fidelity_knobs
description: >
  The fidelity ladder's kinematic IPPO policies (3.0M agent-samples; LIDAR + position, last action, time and
  coverage memory; mixed reward, rich layouts, 7 rovers) evaluated on the kinematic model and on the MuJoCo
  slide rover with one fidelity knob at a time moved away from its defaults.
base: ../feedforward_ippo.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 10
  env.occupancy: raster  # IPPO's critic needs no grid; no evaluation renders
train_backends: [kinematic]
eval_backends: [kinematic, mujoco]
seeds: [0, 1, 2]
axes:
  - name: knob
    stage: eval
    backends: [mujoco]
    values:
      default: {env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5}
      stiff_gains: {env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5, env.mujoco.kp: 11520.0,
                    env.mujoco.kv: 960.0, env.mujoco.force_limit: 6000.0}
      long_guidance: {env.mujoco.rover: slide, env.mujoco.guidance_period: 1.0}
      fine_timestep: {env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5, env.mujoco.timestep: 0.002}
      timestep_5ms: {env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5, env.mujoco.timestep: 0.005}
      soft_gains: {env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5, env.mujoco.kp: 720.0,
                   env.mujoco.kv: 240.0}
      low_force: {env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5, env.mujoco.force_limit: 200.0}
      short_guidance: {env.mujoco.rover: slide, env.mujoco.guidance_period: 0.25}
      diffdrive: {env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5}
      diffdrive_slippery: {env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5,
                           env.mujoco.ground_friction: 0.3}
      lidar_noise: {env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5, env.lidar_noise: 0.05}
      latency1: {env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5, env.action_latency: 1}
  - name: fault
    stage: eval
    values:
      none: {}
      rover_failure: {env.faults.rover_failure_rate: 0.005}  # P(a rover fails within 100 steps) = 0.39
      pose_noise: {env.faults.pose_noise: 2.0}
      beam_dropout: {env.faults.beam_dropout: 0.2}
one_eval_axis_at_a_time: true
budgets:
  train_samples: 3000000
  eval_episodes: 20
  eval_num_envs: 10
  eval_seed: 20261215
  torch_threads: 1
report:
  knob_axis: knob
  effect_axes: [fault]
  notes: >
    The policies are the fidelity ladder's kinematic rung (results/fidelity): 3.0M agent-samples each, their
    curves flat over the last tenth (see that report). Evaluation: 20 deterministic episodes per (policy, knob)
    on rich layouts from evaluation seed 20261215, never used in training; every knob plays the same layouts.
    The slide rover's defaults: kp 2880 N/m, kv 480 N s/m, force limit 1500 N, 0.01 s timestep, 0.5 s guidance
    period; stiff_gains quadruples kp and doubles kv, soft_gains quarters kp and halves kv. Faults, on both backends
    (the slide rover's defaults on MuJoCo): rover_failure - each working rover fails with probability 0.005 per step
    (39% of rovers within an episode) and stops with its LIDAR dark; pose_noise - the rover's own position as its
    policy sees it (position feature, coverage-memory bins) off by N(0, 2 m) per axis each step; beam_dropout - each
    beam lost (all channels read nothing) with probability 0.2 per step.
