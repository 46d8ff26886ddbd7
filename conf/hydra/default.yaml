# Single runs: logs/<experiment>/runs/<timestamp>/. Multiruns: every job of one invocation in
# one sweep folder beside Hydra's multirun.yaml, logs/multiruns/<timestamp>/<job>_<experiment>/,
# which `gava-lab results logs/multiruns/<timestamp>` summarises.
run:
  dir: ${paths.log_dir}/${task_name}/runs/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: ${paths.log_dir}/multiruns/${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}_${task_name}
job:
  name: ${task_name}
  chdir: false
job_logging:
  handlers:
    file:
      filename: ${hydra.runtime.output_dir}/${task_name}.log
