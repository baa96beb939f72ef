# BenchMARL task thesis_rich (mjswarm.benchmarl.MjswarmTask.THESIS_RICH): EnvConfig fields over the environment of
# mjswarm-tasks' thesis_rich, e.g. max_steps: 50 or mujoco: {rover: diffdrive}; {} keeps the task as it is.
{}
