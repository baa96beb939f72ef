# BenchMARL task thesis_rich_mujoco_slide (mjswarm.benchmarl.MjswarmTask.THESIS_RICH_MUJOCO_SLIDE): EnvConfig fields over the environment of
# mjswarm-tasks' thesis_rich_mujoco_slide, e.g. max_steps: 50 or mujoco: {rover: diffdrive}; {} keeps the task as it is.
{}
