"""Bench section ``sweep``: one 8-seed training sweep run by the basic launcher and by
``hydra/launcher=batched`` on this machine, one after the other in one bench run; the ratio of
their wall times (each a fresh ``python -m ur10fd.train -m`` process: imports, the overrides'
checks, every job's config, data, training, outputs, the sweep summary)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

#: The sweep: the study's network with Adam (the `adam` protocol of Table V) at 200 Hz, 0.5 deg,
#: seeds 0-7, every output a user gets (checkpoints, TensorBoard, figures).
SWEEP = ("experiment=table_v_adam", "freq=200", "fault_deg=0.5", "seed=0,1,2,3,4,5,6,7")
QUICK = ("experiment=table_v_adam", "freq=50", "fault_deg=0.5", "seed=0,1", "trainer.max_epochs=3")
LAUNCHERS = {"basic": ("hydra/launcher=basic",),
             "batched": ("hydra/launcher=batched", "hydra.launcher.compile=true")}


def _sweep(args: Sequence[str], folder: Path) -> dict:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", "-m", *args, f"hydra.sweep.dir={folder}"],
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        return {"error": (r.stderr.strip().splitlines() or ["no output"])[-1][:300], "wall_s": wall}
    accs = [json.loads(p.read_text())["test"]["accuracy"] for p in sorted(folder.glob("*/metrics.json"))]
    return {"wall_s": wall, "jobs": len(accs), "mean_test_accuracy": sum(accs) / max(len(accs), 1)}


def bench_sweep(quick: bool = False, launchers: dict = LAUNCHERS) -> dict:
    args = QUICK if quick else SWEEP
    if quick:  # a smoke run: no compile
        launchers = {name: tuple(a for a in extra if "compile" not in a) for name, extra in launchers.items()}
    out = {"sweep": " ".join(args)}
    with tempfile.TemporaryDirectory(prefix="ur10fd-bench-sweep-") as tmp:
        for name, extra in launchers.items():
            out[name] = _sweep([*args, *extra], Path(tmp) / name)
    if "error" not in out["basic"] and "error" not in out["batched"]:
        out["batched_over_basic"] = out["basic"]["wall_s"] / out["batched"]["wall_s"]
    return out
