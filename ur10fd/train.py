"""``python -m ur10fd.train [-m] key=value ...``: train one model per job (Hydra).

Thin on purpose: compose the config, run :func:`ur10fd.jobs.train` in Hydra's run directory,
print one closing line. A bad value stops the job with one line; in a sweep, a failing job is
recorded (``error.json``, the sweep summary) and the other jobs still run.
"""

from __future__ import annotations

import sys
import hydra
from omegaconf import DictConfig

from ur10fd.config.schema import register_schema, validate
from ur10fd.jobs.entry import preflight, run_job
from ur10fd.resources import conf_dir

register_schema()

CONF_DIR = str(conf_dir())


@hydra.main(config_path=CONF_DIR, config_name="train", version_base="1.3")
def main(cfg: DictConfig) -> float:
    from ur10fd import jobs

    result = run_job("ur10fd.train", lambda out, ov: jobs.train(cfg, out, ov), jobs.training.closing_line)
    # The sweep objective (an Optuna sweeper maximises it): validation, never test, so a
    # hyper-parameter search selects on validation only (the task's headline: accuracy for fault_class).
    return float("nan") if result is None else jobs.training.objective(result)


if __name__ == "__main__":
    preflight("ur10fd.train", sys.argv[1:], "train", validate)
    main()
