"""The benchmark's five measurements (see :mod:`ur10fd.bench`)."""


from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch

from ur10fd.bench.timing import _median, _percentile, _say, paired, ratio_median
from ur10fd.learn.optim import build_optimizer
from ur10fd.resources import PACKAGE_DIR, conf_dir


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
    from ur10fd.config.schema import DataConfig
    from ur10fd.learn.data import OnTheFlyBatches, epoch_chunks
    from ur10fd.learn.tasks import get_task
    from ur10fd.sim.plant import Plant

    robot, traj, fault, _, _, scaler = _scenario()
    bpe = DataConfig().batches_per_epoch  # a training job's default (data.batches_per_epoch)
    task = get_task("fault_class")  # the trainer's targets come from its task

    def source(**kw):  # as ur10fd.jobs.training builds it: float32 kinematics, its task, the default chunks
        return OnTheFlyBatches(Plant(robot, fault, pose_dtype=torch.float32), traj, scaler, batch_size=batch_size,
                               batches_per_epoch=bpe, seed=1, task=task, **kw)

    chunked, unchunked = source(), source(chunk_batches=1)
    model = _model()
    opt = build_optimizer("adam", model.parameters(), lr=0.01)  # the trainer's own (fused) Adam
    loss_fn = torch.nn.CrossEntropyLoss()
    batches = list(chunked)  # one epoch of the generator's own batches to train on

    def epoch_of(src):  # what the trainer's loop asks of its source in one epoch
        def run():
            for _ in src:
                pass
        return run

    def epoch_of_steps():
        for X, y in batches:
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(model(X), y)
            loss.backward()
            opt.step()

    t = paired({"draw": epoch_of(chunked), "step": epoch_of_steps, "unchunked": epoch_of(unchunked)},
               repeats, warmup=2)
    per = {k: [v / bpe for v in vs] for k, vs in t.items()}  # seconds per batch
    shares = [d / (d + s) for d, s in zip(per["draw"], per["step"])]
    shares_1 = [d / (d + s) for d, s in zip(per["unchunked"], per["step"])]
    out = {"batch_size": batch_size, "repeats": repeats, "batches_per_epoch": bpe,
           "chunk_batches": chunked.chunk_batches, "chunks": epoch_chunks(bpe, chunked.chunk_batches),
           "samples_per_s": batch_size / _median(per["draw"]),
           "draw_ms": 1e3 * _median(per["draw"]), "step_ms": 1e3 * _median(per["step"]),
           "share_of_step": _median(shares),
           "unchunked_draw_ms": 1e3 * _median(per["unchunked"]), "unchunked_share_of_step": _median(shares_1),
           "note": "draw = one epoch of iter(OnTheFlyBatches) as the trainer builds it "
                   "(data.batches_per_epoch batches, fault_class targets, default chunks: one plant call "
                   "per chunk, sliced into batches) / batches; step = forward + backward + Adam step of the "
                   "6-13-13-7 bpnn, one epoch of the drawn batches / batches; share = draw / (draw + step), "
                   "median of per-repeat shares; unchunked = the same source with chunk_batches=1 (one "
                   "plant call per batch, as before chunking)"}
    _say(f"generation: {out['samples_per_s'] / 1e3:.0f} k samples/s, {100 * out['share_of_step']:.1f} % of a step "
         f"(chunks {out['chunks']}; one plant call per batch: {100 * out['unchunked_share_of_step']:.1f} %)")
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
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="train", overrides=overrides + [f"trainer.threads={threads}"])
    t0 = time.perf_counter()
    result = jobs.train(cfg, Path(out_dir))
    print(json.dumps({"peak": _peak_rss_kb(), "at_import": at_import, "wall_s": time.perf_counter() - t0,
                      "epochs": result["epochs_run"], "n_train": result["n_train"]}))


def bench_memory(overrides: list[str], threads: int) -> dict:
    import tempfile

    with tempfile.TemporaryDirectory(prefix="ur10fd-bench-") as tmp:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(PACKAGE_DIR.parent), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
        cmd = [sys.executable, "-m", "ur10fd.bench", "--_memory-child", tmp, "--threads", str(threads), "--",
               *overrides]
        r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp)
        if r.returncode != 0:
            raise RuntimeError(f"memory child failed ({r.returncode}): {r.stderr.strip().splitlines()[-1:]}")
        child = json.loads(r.stdout.strip().splitlines()[-1])
        base = subprocess.run([sys.executable, "-c", "import json, torch, ur10fd.jobs, ur10fd.bench.sections as b; "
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
# 6. The `workspace` diagnoser: generation on fresh random motions, and the monitor's latency
# --------------------------------------------------------------------------------------------
def _workspace_setup():
    """experiment=workspace as the training job builds it: its scenario, its batch source's scaler
    and model shape (the training code's own builders)."""
    from ur10fd.config.build import build_learner, build_scenario
    from ur10fd.config.compose import compose_config

    cfg = compose_config("train", ["experiment=workspace"])
    sc = build_scenario(cfg)
    learner = build_learner(cfg, sc)
    return cfg, sc, learner


def bench_generation_workspace(batch_size: int, repeats: int, batches_per_epoch: int = 20) -> dict:
    """On-the-fly generation with experiment=workspace's scenario (a new random motion per chunk,
    range faults, pose noise drawn per sample, residual_polar features, z-score) against a training
    step of its 20-128-128-128-7 MLP with Adam: the generation's share of a step."""
    from ur10fd.learn.data import OnTheFlyBatches, fit_draw
    from ur10fd.learn.normalisation import ZScoreScaler

    cfg, sc, learner = _workspace_setup()
    plant = sc.plant(torch.float32)
    X = fit_draw(plant, sc.trajectory, sc.features.name, seed=0, fresh_motions=True)
    scaler = ZScoreScaler().fit(X)

    def source():
        return OnTheFlyBatches(plant, sc.trajectory, scaler, sc.features.name, batch_size=batch_size,
                               batches_per_epoch=batches_per_epoch, seed=1, task=learner.task, fresh_motions=True)

    src = source()
    model, opt, loss_fn = learner.model, learner.optimizer, torch.nn.CrossEntropyLoss()
    batches = list(src)

    def draw():
        for _ in src:
            pass

    def steps():
        for Xb, yb in batches:
            opt.zero_grad(set_to_none=True)
            loss_fn(model(Xb), yb).backward()
            opt.step()

    t = paired({"draw": draw, "step": steps}, repeats, warmup=1)
    per = {k: [v / batches_per_epoch for v in vs] for k, vs in t.items()}
    shares = [d / (d + s) for d, s in zip(per["draw"], per["step"])]
    out = {"batch_size": batch_size, "repeats": repeats, "batches_per_epoch": batches_per_epoch,
           "features": sc.features.name, "samples_per_s": batch_size / _median(per["draw"]),
           "draw_ms": 1e3 * _median(per["draw"]), "step_ms": 1e3 * _median(per["step"]),
           "share_of_step": _median(shares),
           "note": "experiment=workspace: OnTheFlyBatches with data.fresh_motions (a new random motion per chunk), "
                   "fault=range, measurement=noisy, residual_polar + zscore; step = forward + backward + Adam of "
                   "its MLP; share = draw / (draw + step), median of per-repeat shares"}
    _say(f"generation (workspace, random motions): {out['samples_per_s'] / 1e3:.0f} k samples/s, "
         f"{100 * out['share_of_step']:.1f} % of a step")
    return out


def bench_online_workspace(samples: int, warmup: int = 200, name: str = "workspace") -> dict:
    """The monitor's loop with a shipped diagnoser (``workspace``: residual features, the nominal
    FK of the commanded joints computed per sample inside the diagnosis; ``workspace_seq``: a
    sequence model, its state carried sample to sample by the streaming diagnoser), a joint-5
    fault on a held-out random motion at 125 Hz."""
    import math as _m

    from ur10fd.io.checkpoint import load_diagnoser
    from ur10fd.online import DecisionLogic, SampleDiagnoser, ScenarioSource, run_stream
    from ur10fd.online.streaming import StreamDiagnoser
    from ur10fd.sim.faults import Offset
    from ur10fd.sim.motions import Random
    from ur10fd.sim.plant import Plant
    from ur10fd.sim.testsets import HELDOUT_SEED_BASE

    d = load_diagnoser(name)
    diag = StreamDiagnoser(d) if d.sequence or not d.returns_posteriors else SampleDiagnoser(d)
    hz = 125.0
    motion = Random(seed=HELDOUT_SEED_BASE, duration_s=(samples + warmup) / hz + 1.0, robot=d.robot)
    source = ScenarioSource(Plant(d.robot, Offset(0.5)), motion, hz, 5)
    tr = run_stream(source, diag, DecisionLogic(d.dof + 1))
    e2e = (tr.latency_ns[warmup:] / 1e3).tolist()
    dia = (tr.diagnosis_ns[warmup:] / 1e3).tolist()
    assert len(e2e) >= 1 and not _m.isnan(e2e[0])
    out = {"model": name, "samples": len(e2e), "warmup": warmup, "fast_path": diag.fast, "features": d.feature,
           "p50_us": _median(e2e), "p90_us": _percentile(e2e, 90), "p99_us": _percentile(e2e, 99),
           "diagnosis_p50_us": _median(dia), "diagnosis_p99_us": _percentile(dia, 99),
           "note": f"ur10fd.online.run_stream with load_diagnoser('{name}'), 125 Hz, one sample per step; the "
                   "diagnosis includes the nominal FK of the commanded joints (residual features)"
                   + ("; the streaming step of the sequence model" if d.sequence else "")}
    _say(f"online ({name}): p50 {out['p50_us']:.1f} us, p99 {out['p99_us']:.1f} us per sample")
    return out
