# BenchMARL task thesis_rich_mujoco_diffdrive (mjswarm.benchmarl.MjswarmTask.THESIS_RICH_MUJOCO_DIFFDRIVE): EnvConfig fields over the environment of
# mjswarm-tasks' thesis_rich_mujoco_diffdrive, e.g. max_steps: 50 or mujoco: {rover: diffdrive}; {} keeps the task as it is.
{}
