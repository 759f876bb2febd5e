"""``python -m ur10fd.bench [--quick] [--out bench.json] [--threads 1]``: the performance benchmark.

One process, one run, eight measurements, each reported as a ratio to its own baseline measured
in the same run (the machines this runs on are shared and noisy: absolute rates drift, paired
ratios much less). Every figure is a median over repeats, warm-up calls excluded; the FK, batch
generation and trainer comparisons time both sides back to back inside each repeat and take the
median of the per-repeat ratios.

- ``fk``: poses/s of :meth:`Robot.fk` (the project's fast path on the pytorch-kinematics chain)
  against :func:`numpy_dh_fk` (a numpy DH product fused over the batch), batch 1 ... 1 000 000,
  float32 and float64; pytorch-kinematics' own ``forward_kinematics`` for context.
- ``generation``: samples/s of :meth:`OnTheFlyBatches.draw` and its share of a training step
  (draw + forward + backward + optimiser step).
- ``trainer``: epoch time of :class:`ur10fd.learn.trainer.Trainer` against a bare torch loop over the
  same batches, model, optimiser (validation every epoch in both).
- ``online``: per-sample latency (p50, p99) of the monitor's stages, one sample per call:
  inject -> fk -> features -> scaler -> model -> softmax.
- ``memory``: peak resident memory of an 800 Hz training job, run in a child process.
- ``generation_workspace``: the same share with ``experiment=workspace``'s generator (a new random
  motion per chunk, range faults, pose noise, ``residual_polar`` features) and its MLP's step.
- ``batched``: model-samples/s of K models trained as one computation (:mod:`ur10fd.learn.batched`,
  eager and compiled, K = 1, 8, 32) against K plain jobs' (``ur10fd.bench.batched``).
- ``online_workspace``: the monitor's per-sample latency with the shipped ``workspace`` diagnoser
  (the nominal FK of the commanded joints inside every diagnosis).
- ``online_seq``: the same with the shipped sequence model ``workspace_seq`` (its streaming step,
  the ``evidence`` features' Jacobian per sample).

A benchmark, not a test: ``tests/test_bench.py`` only checks that it runs and writes sane JSON.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import time
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import torch

from ur10fd.bench.sections import (  # noqa: F401 (the measurements, re-exported)
    MEMORY_OVERRIDES,
    _memory_child,
    bench_fk,
    bench_generation,
    bench_generation_workspace,
    bench_memory,
    bench_online,
    bench_online_workspace,
    bench_trainer,
    numpy_dh_fk,
)
from ur10fd.bench.timing import _median, _say, paired, ratio_median  # noqa: F401

#: Where ``python -m ur10fd.bench`` writes by default: the working folder (the repository's root
#: when run by ``make bench``).
DEFAULT_OUT = Path("bench.json")

#: The issue's targets: (key in ``targets``, comparison, threshold, what it means).
TARGETS = {
    "fk_ratio_min_batch_ge_10k": (">=", 2.0, "Robot.fk poses/s over numpy DH, worst of batch >= 10 000, float32 and float64"),
    "generation_share_of_step": ("<=", 0.30, "on-the-fly batch generation / (generation + training step)"),
    "trainer_over_bare_loop": ("<=", 1.30, "Trainer epoch time / bare torch loop epoch time"),
    "online_p99_us": ("<=", 100.0, "p99 latency of one sample through the monitor's stages, microseconds"),
    "generation_workspace_share_of_step": ("<=", 0.30, "experiment=workspace generation (fresh random motions) / (generation + its training step)"),
    "batched_k32_over_plain_jobs": (">=", 15.0, "batched training (compiled, exact tanh) model-samples/s at K = 32 over 32 plain jobs"),
    "online_workspace_p99_us": ("<=", 100.0, "p99 latency of one sample, the monitor with the workspace diagnoser (nominal FK included), us"),
    "online_seq_p99_us": ("<=", 150.0, "p99 latency of one sample, the monitor with the workspace_seq sequence model (streaming step), us"),
    "batched_k32_fast_tanh_over_plain_jobs": (">=", 15.0, "the same with fast_tanh (tanh as 2 sigmoid(2z) - 1; hydra.launcher.fast_tanh=true)"),
    "sweep_batched_over_basic": (">=", 6.0, "8-seed training sweep (experiment=table_v_adam, 200 Hz), basic launcher wall time / hydra/launcher=batched"),
    "memory_800hz_peak_mb": ("report", None, "peak RSS of an 800 Hz training job, MB (bounded: reported)"),
}



# --------------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------------
def machine_info(threads: int) -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"cpu": cpu, "logical_cpus": os.cpu_count(), "torch_threads": threads,
            "python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__,
            "platform": platform.platform(), "hostname": platform.node(),
            "load_average_at_start": load, "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
            "flush_denormal": True}


def evaluate_targets(res: dict) -> dict:
    got = {}
    if res.get("fk"):
        big = [r["ratio_fk_over_numpy"] for r in res["fk"] if r["batch"] >= 10_000]
        if big:
            got["fk_ratio_min_batch_ge_10k"] = min(big)
    if res.get("generation"):
        got["generation_share_of_step"] = res["generation"]["share_of_step"]
    if res.get("trainer"):
        got["trainer_over_bare_loop"] = res["trainer"]["ratio_trainer_over_bare"]
    if res.get("online"):
        got["online_p99_us"] = res["online"]["p99_us"]
    if res.get("memory"):
        got["memory_800hz_peak_mb"] = res["memory"]["peak_rss_mb"]
    if res.get("generation_workspace"):
        got["generation_workspace_share_of_step"] = res["generation_workspace"]["share_of_step"]
    if res.get("online_workspace"):
        got["online_workspace_p99_us"] = res["online_workspace"]["p99_us"]
    if res.get("online_seq"):
        got["online_seq_p99_us"] = res["online_seq"]["p99_us"]
    k32 = [r for r in res.get("batched", []) if r.get("mode") == "compiled" and r.get("K") == 32]
    if k32:
        got["batched_k32_over_plain_jobs"] = k32[0]["ratio_vs_plain_jobs"]
    k32f = [r for r in res.get("batched", []) if r.get("mode") == "compiled, fast_tanh" and r.get("K") == 32]
    if k32f:
        got["batched_k32_fast_tanh_over_plain_jobs"] = k32f[0]["ratio_vs_plain_jobs"]
    if res.get("sweep", {}).get("batched_over_basic") is not None:
        got["sweep_batched_over_basic"] = res["sweep"]["batched_over_basic"]
    out = {}
    for key, value in got.items():
        op, thr, what = TARGETS[key]
        met = None if op == "report" else (value >= thr if op == ">=" else value <= thr)
        out[key] = {"value": value, "target": None if thr is None else f"{op} {thr}", "met": met, "what": what}
    return out


def _generation_line(label: str, g: dict) -> str:
    return (f"{label}: {g['samples_per_s']:,.0f} samples/s (batch {g['batch_size']}), "
            f"draw {g['draw_ms']:.2f} ms vs step {g['step_ms']:.2f} ms")


def _online_line(label: str, o: dict) -> str:
    return (f"{label}: p50 {o['p50_us']:.1f} us, p99 {o['p99_us']:.1f} us "
            f"(diagnosis alone p99 {o['diagnosis_p99_us']:.1f} us)")


def table(res: dict) -> str:
    lines = ["| FK dtype | batch | Robot.fk poses/s | numpy DH poses/s | fk / numpy | pytorch-kinematics / numpy |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for r in res.get("fk", []):
        pk = f"{r['ratio_pk_over_numpy']:.2f}" if "ratio_pk_over_numpy" in r else "-"
        lines.append(f"| {r['dtype']} | {r['batch']:,} | {r['fk_poses_per_s']:,.0f} | {r['numpy_dh_poses_per_s']:,.0f} | "
                     f"**{r['ratio_fk_over_numpy']:.2f}** | {pk} |")
    lines += ["", "| target | measured | target | met |", "| --- | ---: | ---: | --- |"]
    fmt = {"fk_ratio_min_batch_ge_10k": "{:.2f}", "generation_share_of_step": "{:.1%}",
           "trainer_over_bare_loop": "{:.3f}", "online_p99_us": "{:.1f} us", "memory_800hz_peak_mb": "{:.0f} MB",
           "generation_workspace_share_of_step": "{:.1%}", "online_workspace_p99_us": "{:.1f} us",
           "online_seq_p99_us": "{:.1f} us", "batched_k32_over_plain_jobs": "{:.2f}x", "batched_k32_fast_tanh_over_plain_jobs": "{:.2f}x",
           "sweep_batched_over_basic": "{:.2f}x"}
    for key, t in res.get("targets", {}).items():
        met = "reported" if t["met"] is None else ("yes" if t["met"] else "**no**")
        lines.append(f"| {t['what']} | {fmt[key].format(t['value'])} | {t['target'] or '-'} | {met} |")
    extra = []
    if res.get("generation"):
        extra.append(_generation_line("generation", res["generation"]))
    if res.get("trainer"):
        t = res["trainer"]
        extra.append(f"trainer: {t['trainer_epoch_ms']:.2f} ms/epoch vs bare {t['bare_epoch_ms']:.2f} ms/epoch")
    if res.get("online"):
        extra.append(_online_line("online", res["online"]))
    if res.get("memory"):
        m = res["memory"]
        extra.append(f"memory: peak RSS {m['peak_rss_mb']:.0f} MB, imports alone {m['baseline_import_rss_mb']:.0f} MB "
                     f"({m['epochs']} epochs on {m['n_train']} samples, {m['wall_s']:.1f} s)")
    if res.get("generation_workspace"):
        g = res["generation_workspace"]
        extra.append(_generation_line(f"generation (workspace, fresh random motions, {g['features']})", g))
    if res.get("online_workspace"):
        o = res["online_workspace"]
        extra.append(_online_line(f"online (workspace, {o['features']}, fast path {o['fast_path']})", o))
    if res.get("online_seq"):
        o = res["online_seq"]
        extra.append(_online_line(f"online (workspace_seq, {o['features']}, fast path {o['fast_path']})", o))
    for r in res.get("batched", []):
        if "error" in r:
            extra.append(f"batched {r['mode']}: {r['error']}")
        else:
            extra.append(f"batched {r['mode']}, K = {r['K']}: {r['model_samples_per_s']:,.0f} model-samples/s, "
                         f"{r['ratio_vs_plain_jobs']:.2f}x {r['K']} plain jobs")
    if res.get("sweep"):
        sw = res["sweep"]
        for name in ("basic", "batched"):
            r = sw.get(name, {})
            extra.append(f"sweep `{sw['sweep']}`, {name} launcher: " + (r["error"] if "error" in r else
                         f"{r['wall_s']:.1f} s for {r['jobs']} jobs, mean test accuracy {100 * r['mean_test_accuracy']:.2f} %"))
    mi = res["machine"]
    extra.append(f"machine: {mi['cpu']}, {mi['logical_cpus']} logical CPUs, torch {mi['torch']} on {mi['torch_threads']} "
                 f"thread(s), numpy {mi['numpy']}, load average at start {mi['load_average_at_start']}")
    return "\n".join(lines + [""] + [f"- {e}" for e in extra])


SECTIONS = ("fk", "generation", "trainer", "online", "memory", "generation_workspace", "online_workspace", "online_seq",
            "batched", "sweep")


def run(out: Path = DEFAULT_OUT, quick: bool = False, threads: int = 1, sections: Sequence[str] = SECTIONS) -> dict:
    """Run the chosen sections, write ``out`` (JSON) and return the results."""
    torch.set_flush_denormal(True)
    torch.set_num_threads(threads)
    res: dict = {"ur10fd_bench_version": 1, "quick": quick,
                 "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                 "machine": machine_info(threads)}
    t0 = time.perf_counter()
    if "memory" in sections:  # first, while this process is small (see _peak_rss_kb)
        overrides = ["freq=50", "trainer.max_epochs=2", *MEMORY_OVERRIDES[2:]] if quick else MEMORY_OVERRIDES
        res["memory"] = bench_memory(overrides, threads)
    if "fk" in sections:
        from ur10fd.learn.data import default_robot

        batches = (1, 1000) if quick else (1, 1_000, 10_000, 1_000_000)
        reps = (lambda n: 3) if quick else (lambda n: 5 if n >= 1_000_000 else (21 if n >= 10_000 else 51))
        res["fk"] = bench_fk(default_robot(), batches, reps, pk_max_batch=1000 if quick else 10_000)
    if "generation" in sections:
        res["generation"] = bench_generation(1024, 5 if quick else 51)
    if "trainer" in sections:
        res["trainer"] = bench_trainer(epochs=1 if quick else 5, repeats=2 if quick else 11)
    if "online" in sections:
        res["online"] = bench_online(samples=100 if quick else 5000, warmup=20 if quick else 500)
    if "online_workspace" in sections:  # beside the other latency, before the sections that churn memory
        res["online_workspace"] = bench_online_workspace(samples=100 if quick else 5000, warmup=20 if quick else 500)
    if "online_seq" in sections:
        res["online_seq"] = bench_online_workspace(samples=100 if quick else 5000, warmup=20 if quick else 500,
                                                   name="workspace_seq")
    if "generation_workspace" in sections:
        res["generation_workspace"] = bench_generation_workspace(1024, 3 if quick else 21)
    if "batched" in sections:
        from ur10fd.bench.batched import bench_batched

        res["batched"] = bench_batched(ks=(1, 8) if quick else (1, 8, 32), repeats=5 if quick else 101, compile=not quick)
    if "sweep" in sections:
        from ur10fd.bench.sweep import bench_sweep

        res["sweep"] = bench_sweep(quick)
    res["targets"] = evaluate_targets(res)
    res["wall_s"] = time.perf_counter() - t0
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2) + "\n")
    return res


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m ur10fd.bench", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"where to write the JSON (default {DEFAULT_OUT})")
    p.add_argument("--quick", action="store_true", help="tiny sizes and few repeats (a smoke run, not a measurement)")
    p.add_argument("--threads", type=int, default=1,
                   help="torch intra-op threads (default 1, as a training job's trainer.threads)")
    p.add_argument("--sections", default=",".join(SECTIONS), help=f"comma-separated subset of {','.join(SECTIONS)}")
    p.add_argument("--_memory-child", dest="memory_child", default=None, help=argparse.SUPPRESS)
    p.add_argument("overrides", nargs="*", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.threads < 1:
        p.error(f"--threads must be >= 1, got {a.threads}")
    if a.memory_child is not None:
        torch.set_flush_denormal(True)
        _memory_child(a.memory_child, list(a.overrides), a.threads)
        return 0
    sections = [s.strip() for s in a.sections.split(",") if s.strip()]
    bad = [s for s in sections if s not in SECTIONS]
    if bad:
        p.error(f"unknown section(s) {', '.join(bad)}; choose from {', '.join(SECTIONS)}")
    res = run(a.out, a.quick, a.threads, sections)
    text = table(res)
    md = a.out.with_suffix(".md")
    md.write_text(f"<!-- generated by python -m ur10fd.bench from {a.out.name}; do not edit -->\n{text}\n")
    print(text)
    print(f"\nur10fd.bench: wrote {a.out} and {md} ({res['wall_s']:.0f} s)")
    return 0

