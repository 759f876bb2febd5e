# @package hydra
run:
  dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
sweep:
  dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
  subdir: ${hydra.job.override_dirname}
job:
  chdir: false
  config:
    override_dirname:
      exclude_keys: [resume, trainer.progress, trainer.threads, hydra.launcher.n_jobs]
callbacks:
  sweep_summary:
    _target_: ur10fd.jobs.sweep.SweepSummary
