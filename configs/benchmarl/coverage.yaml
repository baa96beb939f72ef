# BenchMARL task coverage (mjswarm.benchmarl.MjswarmTask.COVERAGE): EnvConfig fields over the environment of
# mjswarm-tasks' coverage, e.g. max_steps: 50 or mujoco: {rover: diffdrive}; {} keeps the task as it is.
{}
