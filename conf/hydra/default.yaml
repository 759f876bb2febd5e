# @package hydra
# Unique folders, one tree per entry point (outputs/train, outputs/evaluate, ...): sub-second time plus a random suffix (ur10fd_uid, resolved once per run or sweep;
# registered by ur10fd.jobs.entry). A folder that holds an earlier run is refused unless
# overwrite=true moves that run aside (the run_folders callback, before Hydra writes into it).
run:
  dir: outputs/${hydra.job.name}/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}-${ur10fd_uid:}
sweep:
  dir: multirun/${hydra.job.name}/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}-${ur10fd_uid:}
  # job<num>-<hash> where the name would be too long; <name>.same-as-job<N> (refused) for a job whose
  # overrides differ from job N's only in exclude_keys below
  subdir: ${ur10fd_subdir:${hydra.job.override_dirname},${hydra.job.num},${hydra.sweep.dir}}
job:
  chdir: false
  config:
    override_dirname:
      exclude_keys: [resume, overwrite, trainer.progress, trainer.threads, hydra.launcher.n_jobs]
callbacks:
  run_folders:
    _target_: ur10fd.jobs.entry.RunFolders
  sweep_summary:
    _target_: ur10fd.jobs.sweep.SweepSummary
# --help: the config groups a user picks from (not the typed *_schema nodes the options build on)
help:
  template: |
    ${hydra.help.header}
    == Configuration groups ==
    Compose your configuration from those groups (group=option)

    ${ur10fd_groups:}

    == Config ==
    Override anything in the config (foo.bar=value)

    $CONFIG

    ${hydra.help.footer}
