# ur10fd online diagnosis: `python -m ur10fd.monitor checkpoint=NAME|PATH [log=FILE.csv] key=value ...`.
# Typed by ur10fd.config.monitor.MonitorConfig (every key, its default and its meaning); an
# unknown key or a wrong type is refused before any work. Outputs (trace.csv, scopes.png,
# summary.json) go to Hydra's run directory. decision.*: the class decision on posteriors
# (smoothing, alpha, n, enter, exit) and, for a model that answers per joint, the per-joint
# hysteresis (joint_on, joint_off, joint_on_samples, joint_off_samples; offset_on_deg,
# offset_off_deg for a fault_size model).
defaults:
  - monitor_schema
  - scenario: default
  - decision: kofn
  - hydra: default
  - _self_
