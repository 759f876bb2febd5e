"""``python -m ur10fd.commission log=joints.csv recording.pose_log=tracker.csv robot=ur10
[robot.calibration=...]``: commission a UR arm from a healthy run (Hydra).

Thin on purpose: compose the config, run :func:`ur10fd.jobs.commissioning.run_commission` in
Hydra's run directory (``commissioning.yaml``, ``commissioning.md``, ``commissioning.png``,
``summary.json``), print one closing line (the residual before and after, the clock offset, what
was identified).

``from ur10fd import commission`` is the Python function
(:func:`ur10fd.io.commissioning.commission`); once this module is imported the package's
``commission`` attribute is this module (Python's import system sets it), so the module is
callable too, with the function's arguments.
"""

from __future__ import annotations

import sys
import types

import hydra
from omegaconf import DictConfig

from ur10fd.config.schema import register_schema
from ur10fd.jobs.commissioning import validate_commission
from ur10fd.jobs.entry import preflight, run_job
from ur10fd.resources import conf_dir

register_schema()

CONF_DIR = str(conf_dir())


@hydra.main(config_path=CONF_DIR, config_name="commission", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from ur10fd.jobs.commissioning import closing_line, run_commission

    run_job("ur10fd.commission", lambda out, ov: run_commission(cfg, out), closing_line)


class _CallableModule(types.ModuleType):
    """This module, callable as :func:`ur10fd.io.commissioning.commission`."""

    def __call__(self, *args, **kwargs):
        from ur10fd.io.commissioning import commission

        return commission(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule

if __name__ == "__main__":
    preflight("ur10fd.commission", sys.argv[1:], "commission", validate_commission)
    main()
