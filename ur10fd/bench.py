"""``python -m ur10fd.bench [--quick] [--out bench.json] [--threads 1]``: the performance benchmark.

One process, one run, five measurements, each reported as a ratio to its own baseline measured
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

A benchmark, not a test: ``tests/test_bench.py`` only checks that it runs and writes sane JSON.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np
import torch

from ur10fd.learn.optim import build_optimizer

REPO = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO / "bench.json"

#: The issue's targets: (key in ``targets``, comparison, threshold, what it means).
TARGETS = {
    "fk_ratio_min_batch_ge_10k": (">=", 2.0, "Robot.fk poses/s over numpy DH, worst of batch >= 10 000, float32 and float64"),
    "generation_share_of_step": ("<=", 0.30, "on-the-fly batch generation / (generation + training step)"),
    "trainer_over_bare_loop": ("<=", 1.30, "Trainer epoch time / bare torch loop epoch time"),
    "online_p99_us": ("<=", 100.0, "p99 latency of one sample through the monitor's stages, microseconds"),
    "memory_800hz_peak_mb": ("report", None, "peak RSS of an 800 Hz training job, MB (bounded: reported)"),
}


# --------------------------------------------------------------------------------------------
# Timing helpers
# --------------------------------------------------------------------------------------------
def _median(xs: Sequence[float]) -> float:
    return float(statistics.median(xs))


def _percentile(xs: Sequence[float], p: float) -> float:
    return float(np.percentile(np.asarray(xs, dtype=np.float64), p))


def paired(fns: dict[str, Callable[[], object]], repeats: int, warmup: int = 2, inner: int = 1) -> dict[str, list[float]]:
    """Seconds per call of every function, timed back to back inside each repeat (so a noisy
    neighbour hits all of them alike); ``inner`` calls per timing for very short functions."""
    for _ in range(warmup):
        for f in fns.values():
            f()
    out: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for k, f in fns.items():
            t0 = time.perf_counter()
            for _ in range(inner):
                f()
            out[k].append((time.perf_counter() - t0) / inner)
    return out


def ratio_median(num: list[float], den: list[float]) -> float:
    """Median over repeats of num[i] / den[i]."""
    return _median([a / b for a, b in zip(num, den)])


# --------------------------------------------------------------------------------------------
# The numpy reference: the closed-form DH product, fused over the batch
# --------------------------------------------------------------------------------------------
def numpy_dh_fk(q_rad: np.ndarray, dh=None) -> np.ndarray:
    """``prod_i Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` for q_rad (N, dof) radians -> (N, 4, 4)
    metres, in q's dtype (float32 or float64): one batched 4x4 product per joint."""
    from ur10fd.sim.kinematics import UR10_DH

    dh = dh or UR10_DH
    n, dt = q_rad.shape[0], q_rad.dtype
    c, s = np.cos(q_rad), np.sin(q_rad)
    A = np.zeros((n, 4, 4), dtype=dt)
    A[:, 3, 3] = 1.0
    T = None
    for i in range(dh.dof):
        ca, sa, a, d = math.cos(dh.alpha_rad[i]), math.sin(dh.alpha_rad[i]), dh.a_m[i], dh.d_m[i]
        ci, si = c[:, i], s[:, i]
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ci, -si * ca, si * sa, a * ci
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = si, ci * ca, -ci * sa, a * si
        A[:, 2, 1], A[:, 2, 2], A[:, 2, 3] = sa, ca, d
        T = A.copy() if T is None else np.matmul(T, A)
    return T


# --------------------------------------------------------------------------------------------
# 1. Forward kinematics
# --------------------------------------------------------------------------------------------
def bench_fk(robot, batches: Sequence[int], repeats_for: Callable[[int], int], pk_max_batch: int) -> list[dict]:
    from ur10fd.sim.kinematics import dh_fk

    rows = []
    g = torch.Generator().manual_seed(0)
    for dtype in (torch.float32, torch.float64):
        for n in batches:
            q64 = (torch.rand(n, robot.dof, generator=g, dtype=torch.float64) * 2 - 1) * 2 * math.pi
            q = q64.to(dtype)
            qn = q.numpy()
            inner = 20 if n == 1 else 1
            t = paired({"fk": lambda: robot.fk(q), "numpy_dh": lambda: numpy_dh_fk(qn)}, repeats_for(n), 2, inner)
            # pytorch-kinematics in its own pairing: interleaved with the fast path, its large
            # temporaries evict the caches and slow the next fk call by 2-4x on this machine.
            with_pk = n <= pk_max_batch
            if with_pk:
                tp = paired({"pk_reference": lambda: robot.fk_reference(q), "numpy_dh": lambda: numpy_dh_fk(qn)},
                            max(3, repeats_for(n) // 3), 1, inner)
            # Sanity: the numpy reference and the fast path agree with the closed form.
            k = min(n, 1000)
            ref = dh_fk(q64[:k])
            err_fk = float((robot.fk(q[:k]).double() - ref).abs().max())
            err_np = float(np.abs(numpy_dh_fk(qn[:k]).astype(np.float64) - ref.numpy()).max())
            row = {
                "dtype": str(dtype).replace("torch.", ""), "batch": n, "repeats": len(t["fk"]),
                "fk_poses_per_s": n / _median(t["fk"]),
                "numpy_dh_poses_per_s": n / _median(t["numpy_dh"]),
                "fk_us_per_call": 1e6 * _median(t["fk"]),
                "numpy_dh_us_per_call": 1e6 * _median(t["numpy_dh"]),
                "ratio_fk_over_numpy": ratio_median(t["numpy_dh"], t["fk"]),
                "max_abs_err_vs_closed_form": {"fk": err_fk, "numpy_dh": err_np},
            }
            if with_pk:
                row["pk_reference_poses_per_s"] = n / _median(tp["pk_reference"])
                row["ratio_pk_over_numpy"] = ratio_median(tp["numpy_dh"], tp["pk_reference"])
            rows.append(row)
            _say(f"fk {row['dtype']} batch {n}: {row['fk_poses_per_s'] / 1e6:.2f} M poses/s, "
                 f"x{row['ratio_fk_over_numpy']:.2f} numpy DH")
    return rows


# --------------------------------------------------------------------------------------------
# Shared fixtures: the study's scenario at 200 Hz, a fitted scaler, the study's network shape
# --------------------------------------------------------------------------------------------
def _scenario(sample_hz: float = 200.0):
    from ur10fd.learn.data import default_robot, plant_dataset, stratified_split
    from ur10fd.learn.normalisation import MinMaxScaler
    from ur10fd.sim.faults import Offset
    from ur10fd.sim.plant import Plant
    from ur10fd.sim.trajectory import make_trajectory

    robot = default_robot()
    traj = make_trajectory("linear")
    fault = Offset(0.5)
    ds = plant_dataset(Plant(robot, fault), traj, sample_hz)
    tr, va, te = stratified_split(ds.y, seed=0)
    scaler = MinMaxScaler(feature_names=ds.feature_names).fit(ds.X[tr])
    return robot, traj, fault, ds, (tr, va, te), scaler


def _model(seed: int = 0):
    from ur10fd.learn.models import build_model

    torch.manual_seed(seed)
    return build_model("bpnn", 6, 7)


# --------------------------------------------------------------------------------------------
# 2. On-the-fly batch generation and its share of a training step
# --------------------------------------------------------------------------------------------
def bench_generation(batch_size: int, repeats: int) -> dict:
    from ur10fd.learn.data import OnTheFlyBatches
    from ur10fd.sim.plant import Plant

    robot, traj, fault, _, _, scaler = _scenario()
    source = OnTheFlyBatches(Plant(robot, fault, pose_dtype=torch.float32), traj, scaler, batch_size=batch_size,
                             batches_per_epoch=1, seed=1)
    model = _model()
    opt = build_optimizer("adam", model.parameters(), lr=0.01)  # the trainer's own (fused) Adam
    loss_fn = torch.nn.CrossEntropyLoss()
    X, y = source.draw(batch_size)

    def step():
        opt.zero_grad(set_to_none=True)
        loss = loss_fn(model(X), y)
        loss.backward()
        opt.step()

    t = paired({"draw": lambda: source.draw(batch_size), "step": step}, repeats, warmup=3)
    shares = [d / (d + s) for d, s in zip(t["draw"], t["step"])]
    out = {"batch_size": batch_size, "repeats": repeats,
           "samples_per_s": batch_size / _median(t["draw"]),
           "draw_ms": 1e3 * _median(t["draw"]), "step_ms": 1e3 * _median(t["step"]),
           "share_of_step": _median(shares),
           "note": "step = forward + backward + Adam step of the 6-13-13-7 bpnn on the drawn batch; "
                   "share = draw / (draw + step), median of per-repeat shares"}
    _say(f"generation: {out['samples_per_s'] / 1e3:.0f} k samples/s, {100 * out['share_of_step']:.1f} % of a step")
    return out


# --------------------------------------------------------------------------------------------
# 3. The trainer against a bare loop
# --------------------------------------------------------------------------------------------
def bench_trainer(epochs: int, repeats: int, batch_size: int = 256) -> dict:
    import copy

    from ur10fd.learn.data import FixedBatches
    from ur10fd.learn.trainer import Trainer

    _, _, _, ds, (tr, va, _), scaler = _scenario()
    U = scaler(ds.X).to(torch.float32)
    X_tr, y_tr, X_va, y_va = U[tr], ds.y[tr], U[va], ds.y[va]
    init = _model().state_dict()

    def fresh():
        model = _model()
        model.load_state_dict(copy.deepcopy(init))
        return model, build_optimizer("adam", model.parameters(), lr=0.01), FixedBatches(X_tr, y_tr, 7, batch_size, seed=1)

    def with_trainer():
        model, opt, source = fresh()
        # patience > epochs: every run does the same number of epochs
        Trainer(model, opt, source, X_va, y_va, epochs, epochs + 1).fit()

    def bare():
        model, opt, source = fresh()
        loss_fn = torch.nn.CrossEntropyLoss()
        for _ in range(epochs):
            model.train()
            for X, y in source:
                opt.zero_grad(set_to_none=True)
                loss = loss_fn(model(X), y)
                loss.backward()
                opt.step()
            model.eval()
            with torch.no_grad():
                loss_fn(model(X_va), y_va)

    t = paired({"trainer": with_trainer, "bare": bare}, repeats, warmup=1)
    out = {"epochs_per_repeat": epochs, "repeats": repeats, "batch_size": batch_size,
           "n_train": int(len(tr)), "batches_per_epoch": math.ceil(len(tr) / batch_size),
           "trainer_epoch_ms": 1e3 * _median(t["trainer"]) / epochs,
           "bare_epoch_ms": 1e3 * _median(t["bare"]) / epochs,
           "ratio_trainer_over_bare": ratio_median(t["trainer"], t["bare"]),
           "note": "same model init, Adam lr 0.01, FixedBatches (seed data, 200 Hz, batch 256) in both; "
                   "validation forward every epoch in both; the Trainer also keeps a best-weights copy, "
                   "history and early-stopping state (no loggers, progress or checkpoints attached)"}
    _say(f"trainer: {out['trainer_epoch_ms']:.2f} ms/epoch, x{out['ratio_trainer_over_bare']:.3f} bare loop")
    return out


# --------------------------------------------------------------------------------------------
# 4. Online per-sample latency
# --------------------------------------------------------------------------------------------
def bench_online(samples: int, warmup: int = 200) -> dict:
    """The monitor's own loop (``ur10fd.online.run_stream``): the study's exported network's
    architecture (a 6-13-13-7 bpnn), a joint-3 fault at 200 Hz, one sample per step; latency from
    the sample's input to its decision, end to end (the source's step included) and diagnosis alone (pose -> features -> scaler -> network -> posteriors -> decision)."""
    import math as _m

    from ur10fd.io.checkpoint import Diagnoser
    from ur10fd.online import DecisionLogic, SampleDiagnoser, ScenarioSource, run_stream
    from ur10fd.sim.plant import Plant

    robot, traj, fault, _, _, scaler = _scenario()
    model = _model().eval()
    diag = SampleDiagnoser(Diagnoser(model, scaler, "pose_rpy", [f"c{k}" for k in range(7)], None, "bench", "bench"))
    # a trajectory long enough for warm-up + samples at 200 Hz
    from ur10fd.sim.trajectory import make_trajectory

    duration = (samples + warmup) / 200.0
    long_traj = make_trajectory("linear", duration_s=duration)
    source = ScenarioSource(Plant(robot, fault), long_traj, 200.0, 3)
    tr = run_stream(source, diag, DecisionLogic(7))
    e2e = (tr.latency_ns[warmup:] / 1e3).tolist()
    dia = (tr.diagnosis_ns[warmup:] / 1e3).tolist()
    assert len(e2e) >= 1 and not _m.isnan(e2e[0])
    out = {"samples": len(e2e), "warmup": warmup,
           "p50_us": _median(e2e), "p90_us": _percentile(e2e, 90), "p99_us": _percentile(e2e, 99),
           "diagnosis_p50_us": _median(dia), "diagnosis_p99_us": _percentile(dia, 99),
           "note": "ur10fd.online.run_stream, one sample per step at 200 Hz, bpnn 6-13-13-7; end to end = "
                   "the plant's sample handed out + diagnosis + decision (the simulated arm's FK is the plant's, "
                   "computed once before the loop)"}
    _say(f"online: p50 {out['p50_us']:.1f} us, p99 {out['p99_us']:.1f} us per sample "
         f"(diagnosis alone p99 {out['diagnosis_p99_us']:.1f} us)")
    return out


# --------------------------------------------------------------------------------------------
# 5. Peak memory of an 800 Hz training job (in a child process)
# --------------------------------------------------------------------------------------------
MEMORY_OVERRIDES = ["freq=800", "trainer.max_epochs=20", "trainer.figures=false", "trainer.tensorboard=false",
                    "trainer.progress=none"]


def _peak_rss_kb() -> dict:
    """This process's peak resident memory, kB: ``VmHWM`` (the high-water mark of its own address
    space, reset by exec) and ``ru_maxrss`` (which Linux carries over from the parent through
    fork + exec, so a child of a large process reports at least the parent's size)."""
    import resource

    out = {"ru_maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "vm_hwm_kb": None}
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                out["vm_hwm_kb"] = int(line.split()[1])
    except OSError:
        pass
    return out


def _memory_child(out_dir: str, overrides: list[str], threads: int) -> None:
    """Run in the child: one training job, then print its peak RSS (and the RSS before it)."""
    at_import = _peak_rss_kb()
    from hydra import compose, initialize_config_dir

    from ur10fd import jobs
    from ur10fd.config.schema import register_schema

    register_schema()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = compose(config_name="train", overrides=overrides + [f"trainer.threads={threads}"])
    t0 = time.perf_counter()
    result = jobs.train(cfg, Path(out_dir))
    print(json.dumps({"peak": _peak_rss_kb(), "at_import": at_import, "wall_s": time.perf_counter() - t0,
                      "epochs": result["epochs_run"], "n_train": result["n_train"]}))


def bench_memory(overrides: list[str], threads: int) -> dict:
    import tempfile

    with tempfile.TemporaryDirectory(prefix="ur10fd-bench-") as tmp:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
        cmd = [sys.executable, "-m", "ur10fd.bench", "--_memory-child", tmp, "--threads", str(threads), "--",
               *overrides]
        r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp)
        if r.returncode != 0:
            raise RuntimeError(f"memory child failed ({r.returncode}): {r.stderr.strip().splitlines()[-1:]}")
        child = json.loads(r.stdout.strip().splitlines()[-1])
        base = subprocess.run([sys.executable, "-c", "import json, torch, ur10fd.jobs, ur10fd.bench as b; "
                               "print(json.dumps(b._peak_rss_kb()))"],
                              capture_output=True, text=True, env=env, cwd=tmp)
        baseline = json.loads(base.stdout.strip().splitlines()[-1]) if base.returncode == 0 else None

    def best(d):  # VmHWM where Linux has it, else ru_maxrss
        return (d["vm_hwm_kb"] or d["ru_maxrss_kb"]) / 1024

    peak = best(child["peak"])
    out = {"overrides": overrides, "peak_rss_mb": peak, "peak_ru_maxrss_mb": child["peak"]["ru_maxrss_kb"] / 1024,
           "baseline_import_rss_mb": None if baseline is None else best(baseline),
           "training_increment_mb": None if baseline is None else peak - best(baseline),
           "epochs": child["epochs"], "n_train": child["n_train"], "wall_s": child["wall_s"],
           "note": "peak resident memory (VmHWM; ru_maxrss also recorded, it includes the parent's size on Linux) "
                   "of a child process running ur10fd.jobs.train on the composed config; baseline = a child "
                   "that only imports torch and ur10fd.jobs"}
    _say(f"memory: 800 Hz job peak RSS {out['peak_rss_mb']:.0f} MB "
         f"(+{out['training_increment_mb'] or float('nan'):.0f} MB over imports)")
    return out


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
    out = {}
    for key, value in got.items():
        op, thr, what = TARGETS[key]
        met = None if op == "report" else (value >= thr if op == ">=" else value <= thr)
        out[key] = {"value": value, "target": None if thr is None else f"{op} {thr}", "met": met, "what": what}
    return out


def table(res: dict) -> str:
    lines = ["| FK dtype | batch | Robot.fk poses/s | numpy DH poses/s | fk / numpy | pytorch-kinematics / numpy |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for r in res.get("fk", []):
        pk = f"{r['ratio_pk_over_numpy']:.2f}" if "ratio_pk_over_numpy" in r else "-"
        lines.append(f"| {r['dtype']} | {r['batch']:,} | {r['fk_poses_per_s']:,.0f} | {r['numpy_dh_poses_per_s']:,.0f} | "
                     f"**{r['ratio_fk_over_numpy']:.2f}** | {pk} |")
    lines += ["", "| target | measured | target | met |", "| --- | ---: | ---: | --- |"]
    fmt = {"fk_ratio_min_batch_ge_10k": "{:.2f}", "generation_share_of_step": "{:.1%}",
           "trainer_over_bare_loop": "{:.3f}", "online_p99_us": "{:.1f} us", "memory_800hz_peak_mb": "{:.0f} MB"}
    for key, t in res.get("targets", {}).items():
        met = "reported" if t["met"] is None else ("yes" if t["met"] else "**no**")
        lines.append(f"| {t['what']} | {fmt[key].format(t['value'])} | {t['target'] or '-'} | {met} |")
    extra = []
    if res.get("generation"):
        g = res["generation"]
        extra.append(f"generation: {g['samples_per_s']:,.0f} samples/s (batch {g['batch_size']}), "
                     f"draw {g['draw_ms']:.2f} ms vs step {g['step_ms']:.2f} ms")
    if res.get("trainer"):
        t = res["trainer"]
        extra.append(f"trainer: {t['trainer_epoch_ms']:.2f} ms/epoch vs bare {t['bare_epoch_ms']:.2f} ms/epoch")
    if res.get("online"):
        o = res["online"]
        extra.append(f"online: p50 {o['p50_us']:.1f} us, p99 {o['p99_us']:.1f} us (diagnosis alone p99 {o['diagnosis_p99_us']:.1f} us)")
    if res.get("memory"):
        m = res["memory"]
        extra.append(f"memory: peak RSS {m['peak_rss_mb']:.0f} MB, imports alone {m['baseline_import_rss_mb']:.0f} MB "
                     f"({m['epochs']} epochs on {m['n_train']} samples, {m['wall_s']:.1f} s)")
    mi = res["machine"]
    extra.append(f"machine: {mi['cpu']}, {mi['logical_cpus']} logical CPUs, torch {mi['torch']} on {mi['torch_threads']} "
                 f"thread(s), numpy {mi['numpy']}, load average at start {mi['load_average_at_start']}")
    return "\n".join(lines + [""] + [f"- {e}" for e in extra])


def _say(msg: str) -> None:
    print(f"ur10fd.bench: {msg}", file=sys.stderr, flush=True)


SECTIONS = ("fk", "generation", "trainer", "online", "memory")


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


if __name__ == "__main__":
    sys.exit(main())
