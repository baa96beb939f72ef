# BenchMARL task thesis_fixed (mjswarm.benchmarl.MjswarmTask.THESIS_FIXED): EnvConfig fields over the environment of
# mjswarm-tasks' thesis_fixed, e.g. max_steps: 50 or mujoco: {rover: diffdrive}; {} keeps the task as it is.
{}
