"""``python -m ur10fd.monitor checkpoint=PATH [log=FILE.csv] key=value ...``: online diagnosis (Hydra).

Thin on purpose: compose the config, run :func:`ur10fd.online.run_monitor` in Hydra's run
directory (``trace.csv``, ``scopes.png``, ``summary.json``), print one closing line with the
accuracy, the detection delay, the false alarms and the measured latency.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from ur10fd.config.monitor import validate
from ur10fd.config.schema import register_schema
from ur10fd.jobs.entry import preflight, run_job
from ur10fd.resources import conf_dir

register_schema()

CONF_DIR = str(conf_dir())


@hydra.main(config_path=CONF_DIR, config_name="monitor", version_base="1.3")
def main(cfg: DictConfig) -> float:
    from ur10fd.jobs import closing_line, run_monitor

    result = run_job("ur10fd.monitor", lambda out, ov: run_monitor(cfg, out, ov), closing_line)
    if result is None or result.get("accuracy_decision") is None:
        return float("nan")
    return float(result["accuracy_decision"])


if __name__ == "__main__":
    preflight("ur10fd.monitor", sys.argv[1:], "monitor", validate)
    main()
