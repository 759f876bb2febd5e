"""Hydra callback: at the end of a multirun write ``summary.csv`` and ``summary.md`` in the sweep
directory: each job's overrides and scores (a training job's on its test split, an evaluation's on
what it evaluated, a monitor's decisions), failed, interrupted and refused jobs with their error;
rows sorted by the overrides' values, numbers as numbers (``freq=50, 200, 800``).

The sweep directory is the sweep's own (``ur10fd.jobs.entry.RunFolders`` refuses, or with
``overwrite=true`` moves aside whole, an earlier sweep in it before the first job), so every job
folder below it is this sweep's. A job refused a folder that was not its own (it holds another
job's run) is recorded in ``refused/job<num>.json`` (:func:`ur10fd.jobs.entry.claim`) and listed
from there."""

from __future__ import annotations

import csv
import json
import logging
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from ur10fd.jobs.entry import REFUSED, release_sweep
from ur10fd.jobs.entry import RESULT_FILES as _ENTRY_RESULT_FILES

log = logging.getLogger("ur10fd.jobs.sweep")

METRICS = ("accuracy", "precision", "recall", "auroc", "cross_entropy")
#: what a finished job leaves (entry.RESULT_FILES without error.json, a failed or interrupted job's)
RESULT_FILES = tuple(f for f in _ENTRY_RESULT_FILES if f != "error.json")


def _scored_on(m: dict) -> str:
    """What a finished job's scores are of: ``test`` (a training job's test split, an evaluation
    of the test split), ``evaluated`` (an evaluation of other samples: ``split=all``, a named test
    set), ``decision`` (a monitor's decisions)."""
    if "accuracy_decision" in m:
        return "decision"
    if "metrics" in m and "test" not in m:
        return "test" if m.get("split") == "test" and m.get("test_set") in (None, "", "default") else "evaluated"
    return "test"


def collect(sweep_dir: Path) -> list[dict]:
    """One row per job below ``sweep_dir`` (a folder with ``.hydra/overrides.yaml``, or a record in
    ``refused/``), sorted by :func:`sort_key`."""
    from omegaconf import OmegaConf

    rows = []
    for job in sorted(p.parent.parent for p in sweep_dir.rglob(".hydra/overrides.yaml")):
        overrides = [str(o) for o in OmegaConf.load(job / ".hydra" / "overrides.yaml")]
        row: dict[str, Any] = {"job": str(job.relative_to(sweep_dir)), "overrides": " ".join(overrides),
                               "override_list": overrides}
        done = next((job / f for f in RESULT_FILES if (job / f).is_file()), None)
        if done is not None:
            m = json.loads(done.read_text())
            row.update(status="completed", epochs=m.get("epochs_run", ""), wall_time_s=round(m.get("wall_time_s", 0.0), 2))
            scores = m.get("test") or m.get("metrics") or {}
            if "accuracy_decision" in m:  # a monitor run
                scores = {"accuracy": m["accuracy_decision"]}
            row.update({k: scores.get(k) for k in METRICS})
            row.update(error="", split=_scored_on(m))
        elif (job / "error.json").is_file():
            err = json.loads((job / "error.json").read_text())
            row.update(status=err.get("status", "failed"), error=err.get("error", ""))  # failed | interrupted | refused
        else:
            row.update(status="incomplete", error="no metrics.json or error.json")
        rows.append(row)
    for rec in sorted((sweep_dir / REFUSED).glob("job*.json")) if (sweep_dir / REFUSED).is_dir() else ():
        try:
            r = json.loads(rec.read_text())
        except (OSError, ValueError):
            continue
        overrides = [str(o) for o in r.get("overrides", [])]
        rows.append({"job": f"{REFUSED}/{rec.name}", "overrides": " ".join(overrides), "override_list": overrides,
                     "status": "refused", "error": r.get("error", "")})
    return sorted(rows, key=sort_key(rows))


def sort_key(rows: list[dict]):
    """Rows ordered by their overrides' values, key by key in the order the keys first appear;
    a value that is a number compares as a number (50 < 200 < 800), before any text."""
    order: dict[str, int] = {}
    for r in rows:
        for o in r.get("override_list", []):
            order.setdefault(o.split("=", 1)[0], len(order))

    def value(v: str):
        try:
            return (0, float(v), "")
        except ValueError:
            return (1, 0.0, v)

    def key(r: dict):
        given = dict(o.split("=", 1) if "=" in o else (o, "") for o in r.get("override_list", []))
        return tuple(value(given[k]) if k in given else (2, 0.0, "") for k in order) + ((0, 0.0, r["job"]),)

    return key


def write_summary(sweep_dir: Path) -> list[dict]:
    rows = collect(sweep_dir)
    cols = ["job", "overrides", "status", "split", *METRICS, "epochs", "wall_time_s", "error"]
    with open(sweep_dir / "summary.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c, "") for c in cols})
    splits = sorted({r["split"] for r in rows if r["status"] == "completed"}) or ["test"]
    on = "/".join(splits)
    lines = [f"| overrides | status | {on} accuracy % | {on} precision % | {on} recall % | {on} AUC % | "
             f"{on} cross-entropy | epochs | wall s | error |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        if r["status"] == "completed":
            pct = " | ".join("" if r[k] is None else f"{100 * r[k]:.2f}" for k in METRICS[:4])
            ce = "" if r["cross_entropy"] is None else f"{r['cross_entropy']:.4f}"
            lines.append(f"| {r['overrides']} | completed | {pct} | {ce} | {r['epochs']} | {r['wall_time_s']} | |")
        else:
            lines.append(f"| {r['overrides']} | {r['status']} | | | | | | | | {r['error'].replace('|', '/')} |")
    (sweep_dir / "summary.md").write_text("\n".join(lines) + "\n")
    return rows


class SweepSummary(Callback):
    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        try:
            rows = write_summary(sweep_dir)
        finally:
            release_sweep(sweep_dir)  # the sweep is over: its folder keeps no lock
        failed = [r for r in rows if r["status"] != "completed"]
        print(f"ur10fd: sweep summary of {len(rows)} jobs ({len(failed)} failed) -> {sweep_dir / 'summary.md'}")
        if failed:
            sys.exit(1)
