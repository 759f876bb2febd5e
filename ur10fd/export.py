"""``python -m ur10fd.export checkpoint=PATH``: TorchScript and ONNX files of a model with its
scaler folded in (raw features in, logits and posteriors out). Thin: the job is
:func:`ur10fd.jobs.exporting.run_export`."""

from __future__ import annotations

import sys

import hydra

from ur10fd.jobs.entry import preflight, run_job
from ur10fd.config.schema import register_schema
from ur10fd.jobs.exporting import validate_export
from ur10fd.resources import conf_dir

register_schema()
CONF_DIR = str(conf_dir())


@hydra.main(config_path=CONF_DIR, config_name="export", version_base="1.3")
def main(cfg) -> None:
    from ur10fd.jobs.exporting import closing_line, run_export

    run_job("ur10fd.export", lambda out, ov: run_export(cfg, out), closing_line)


if __name__ == "__main__":
    preflight("ur10fd.export", sys.argv[1:], "export", validate_export)
    main()
