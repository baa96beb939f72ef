# BenchMARL task scalability (mjswarm.benchmarl.MjswarmTask.SCALABILITY): EnvConfig fields over the environment of
# mjswarm-tasks' scalability, e.g. max_steps: 50 or mujoco: {rover: diffdrive}; {} keeps the task as it is.
{}
