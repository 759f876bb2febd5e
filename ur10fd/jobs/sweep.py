"""Hydra callback: at the end of a multirun write ``summary.csv`` and ``summary.md`` in the sweep directory: each job's overrides and test
metrics, failed jobs with their error.

The sweep directory is the sweep's own (``ur10fd.jobs.entry.RunFolders`` refuses, or with
``overwrite=true`` moves aside whole, an earlier sweep in it before the first job), so every job
folder below it is this sweep's."""

from __future__ import annotations

import csv
import json
import logging
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from ur10fd.jobs.entry import RESULT_FILES as _ENTRY_RESULT_FILES

log = logging.getLogger("ur10fd.jobs.sweep")

METRICS = ("accuracy", "precision", "recall", "auroc", "cross_entropy")
#: what a completed job of each entry point leaves: train / evaluate, monitor, export
#: what a finished job leaves (entry.RESULT_FILES without error.json, a failed or interrupted job's)
RESULT_FILES = tuple(f for f in _ENTRY_RESULT_FILES if f != "error.json")


def collect(sweep_dir: Path) -> list[dict]:
    """One row per job directory below ``sweep_dir`` (those with metrics.json or error.json)."""
    rows = []
    from omegaconf import OmegaConf

    for job in sorted(p.parent.parent for p in sweep_dir.rglob(".hydra/overrides.yaml")):
        overrides = [str(o) for o in OmegaConf.load(job / ".hydra" / "overrides.yaml")]
        row: dict[str, Any] = {"job": str(job.relative_to(sweep_dir)), "overrides": " ".join(overrides)}
        done = next((job / f for f in RESULT_FILES if (job / f).is_file()), None)
        if done is not None:
            m = json.loads(done.read_text())
            row.update(status="completed", epochs=m.get("epochs_run", ""), wall_time_s=round(m.get("wall_time_s", 0.0), 2))
            scores = m.get("test") or m.get("metrics") or {}
            if "accuracy_decision" in m:  # a monitor run
                scores = {"accuracy": m["accuracy_decision"]}
            row.update({k: scores.get(k) for k in METRICS})
            row["error"] = ""
        elif (job / "error.json").is_file():
            err = json.loads((job / "error.json").read_text())
            row.update(status=err.get("status", "failed"), error=err.get("error", ""))  # failed | interrupted
        else:
            row.update(status="incomplete", error="no metrics.json or error.json")
        rows.append(row)
    return rows


def write_summary(sweep_dir: Path) -> list[dict]:
    rows = collect(sweep_dir)
    cols = ["job", "overrides", "status", *METRICS, "epochs", "wall_time_s", "error"]
    with open(sweep_dir / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c, "") for c in cols})
    lines = ["| overrides | status | accuracy % | precision % | recall % | AUC % | cross-entropy | epochs | wall s | error |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        if r["status"] == "completed":
            pct = " | ".join("" if r[k] is None else f"{100 * r[k]:.2f}" for k in METRICS[:4])
            ce = "" if r["cross_entropy"] is None else f"{r['cross_entropy']:.4f}"
            lines.append(f"| {r['overrides']} | completed | {pct} | {ce} | {r['epochs']} | {r['wall_time_s']} | |")
        else:
            lines.append(f"| {r['overrides']} | {r['status']} | | | | | | | | {r['error']} |")
    (sweep_dir / "summary.md").write_text("\n".join(lines) + "\n")
    return rows


class SweepSummary(Callback):
    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        rows = write_summary(sweep_dir)
        failed = [r for r in rows if r["status"] != "completed"]
        print(f"ur10fd: sweep summary of {len(rows)} jobs ({len(failed)} failed) -> {sweep_dir / 'summary.md'}")
        if failed:
            sys.exit(1)
