# ur10fd online diagnosis: `python -m ur10fd.monitor checkpoint=NAME|PATH [log=FILE.csv] key=value ...`.
# Typed by ur10fd.config.monitor.MonitorConfig (every key, its default and its meaning); an
# unknown key or a wrong type is refused before any work. Outputs (trace.csv, scopes.png,
# summary.json) go to Hydra's run directory.
defaults:
  - monitor_schema
  - scenario: default
  - hydra: default
  - _self_
