"""``python -m ur10fd.evaluate checkpoint=PATH [scenario keys]``: score a saved model on any
scenario without retraining, with the checkpoint's own scaler (Hydra; ``-m`` sweeps scenarios).

PATH is a ur10fd checkpoint (``.../checkpoints/best.pt``) or the study's exported-network JSON.
Scenario keys left unset take the checkpoint's training values.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

from ur10fd.config.schema import register_schema
from ur10fd.jobs.evaluation import validate_eval
from ur10fd.jobs.entry import preflight, run_job
from ur10fd.resources import conf_dir

register_schema()

CONF_DIR = str(conf_dir())


@hydra.main(config_path=CONF_DIR, config_name="evaluate", version_base="1.3")
def main(cfg: DictConfig) -> float:
    from ur10fd import jobs

    def closing(result: dict, out_dir: Path) -> str:
        m, s = result["metrics"], result["scenario"]
        where = f"{result['test_set']} ({result['n_motions']} motions)" if result.get("test_set") else "its motion"
        window = f", window {result['window']}" if result.get("window", 1) > 1 else ""
        head = f"{result['checkpoint']} on {where}, {s['freq']:g} Hz, fault {s['fault_text']}, {s['measurement_text']}{window}"
        if result.get("task", "fault_class") == "fault_class":
            return (f"{head}: accuracy {100 * m['accuracy']:.2f} %, macro AUC {100 * m['auroc']:.2f} % on "
                    f"{m['n_samples']} samples -> {out_dir}")
        from ur10fd.learn.tasks import TASKS

        keys = TASKS.get(result["task"]).summary_keys
        scores = ", ".join(f"{k} {m[k]:.4g}" for k in keys if isinstance(m.get(k), (int, float)))
        return f"{head}: task {result['task']}: {scores} -> {out_dir}"

    result = run_job("ur10fd.evaluate", lambda out, ov: jobs.evaluate(cfg, out, ov), closing)
    if result is None:
        return float("nan")
    m = result["metrics"]
    return float(m.get("accuracy", m.get("exact_match", m.get("mae_deg", float("nan")))))


if __name__ == "__main__":
    preflight("ur10fd.evaluate", sys.argv[1:], "evaluate", validate_eval)
    main()
