"""Batched training jobs: the jobs of one group (one architecture, optimiser kind and data shape)
trained as one computation (:mod:`ur10fd.learn.batched`), each job's outputs exactly an
unbatched job's.

Every member is prepared by :func:`ur10fd.jobs.training.prepare`, as the job alone would be: its
seed, split, scaler, initialisation, batch source, TensorBoard run, checkpoint writer and
:class:`~ur10fd.learn.trainer.Trainer` (here only its bookkeeping: early stopping, best weights,
history, ``on_epoch``). :func:`fit_group` then steps every member together: one
:class:`~ur10fd.learn.batched.BatchedFeedForward`, one batched optimiser (per-member learning
rate, momentum, step rejection, schedule), each member's own batches stacked, validation in one
forward pass. A member that stops (early stop, budget) is masked: its weights, optimiser state and
batch source do not move, and its ``last.pt`` / ``best.pt`` are written when it stops. Its
checkpoints hold the unbatched optimiser's state, so either launcher resumes them.
:func:`ur10fd.jobs.training.finish` writes each member's ``metrics.json`` and figures.

Which jobs can share a computation (:func:`why_not`, :func:`group_key`): a fixed data set
(``data.source=fixed``), a ``FeedForward`` model without dropout, ``optim`` one of
:data:`OPTIMISERS`, the ``fault_class`` task, no ``resume``; a group's members share the model's
widths and activation, the dtype, the optimiser kind and its fixed constants, ``optim.perf`` and
the batch plan (samples per epoch, batch size, validation size). Anything else runs one by one.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import logging
import os
import signal
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Callable, Optional, Sequence

import torch
from omegaconf import DictConfig, OmegaConf

from ur10fd.learn.batched import (
    BatchedAdam,
    BatchedFeedForward,
    BatchedTrainGDX,
    adam_step,
    compile_adam_step,
    compile_loss_and_grad,
    select_members,
)
from ur10fd.learn.data import FixedBatches
from ur10fd.learn.models import FeedForward
from ur10fd.jobs.entry import SignalHandlers

log = logging.getLogger("ur10fd.train")

#: The optimisers a batched group can run (``optim.name``).
OPTIMISERS = ("adam", "traingdx", "trainscg")


def why_not(cfg: DictConfig) -> Optional[str]:
    """Why the training job of ``cfg`` cannot join a batched group (None: it can)."""
    if cfg.get("resume") is not None:
        return "it resumes a checkpoint"
    if cfg.data.source != "fixed":
        return f"data.source={cfg.data.source} (batched groups train on a fixed data set)"
    if cfg.optim.name not in OPTIMISERS:
        return f"optim={cfg.optim.name} (batched: {', '.join(OPTIMISERS)})"
    if cfg.task.name != "fault_class":
        return f"task={cfg.task.name} (batched: fault_class)"
    from ur10fd.config.build import is_sequence_model

    if is_sequence_model(cfg.model.name):
        return f"model={cfg.model.name} is a sequence model (batched: FeedForward models)"
    if cfg.model.get("hidden") is None or float(cfg.model.get("dropout", 0.0) or 0.0) > 0:
        return f"model={cfg.model.name} is not a FeedForward without dropout"
    return None


def config_key(cfg: DictConfig) -> str:
    """The config fields that decide a job's group before it is built: the model's shape, the
    optimiser kind and constants, the data plan, the scenario's size (rate, trajectory, robot,
    features) and the dtype. Jobs with one key are prepared together; :func:`group_key` then
    checks the shapes they built."""
    keep = {
        "model": {k: v for k, v in OmegaConf.to_container(cfg.model, resolve=True).items() if k not in ("init",)},
        "optim": {k: v for k, v in OmegaConf.to_container(cfg.optim, resolve=True).items()
                  if k in ("name", "betas", "eps", "perf", "full_batch")},
        "data": OmegaConf.to_container(cfg.data, resolve=True),
        "scenario": [OmegaConf.to_container(cfg[k], resolve=True) if OmegaConf.is_config(cfg[k]) else cfg[k]
                     for k in ("freq", "trajectory", "robot", "features") if k in cfg],
        "trainer": [cfg.trainer.dtype, cfg.trainer.threads], "task": cfg.task.name,
    }
    return OmegaConf.to_yaml(OmegaConf.create(keep))


def group_key(job) -> tuple:
    """What members of one computation must share, from a prepared job."""
    m = job.learner.model
    if not isinstance(m, FeedForward):
        return ("single", id(job))
    opt = job.learner.optimizer
    g = opt.param_groups[0]
    consts = (g.get("betas"), g.get("eps")) if job.cfg.optim.name == "adam" else ()
    tr, va = job.parts[0], job.parts[1]
    return (tuple([m.in_features] + [lin.out_features for lin in m.net if isinstance(lin, torch.nn.Linear)]),
            m.activation, str(next(m.parameters()).dtype), job.cfg.optim.name, consts,
            job.trainer.loss_scale, len(tr), getattr(job.source, "batch_size", None), len(va))


def _opt_value(job, key: str) -> float:
    return float(job.learner.optimizer.param_groups[0][key])


class _Row:
    """Stands in for a member's model in its trainer's bookkeeping while the group trains: the
    weights kept at an improving epoch are a marker (the group copies the row into ``best``), made
    a real state dict only when something reads it (a checkpoint, the end of the fit)."""

    def __init__(self, k: int):
        self.marker = {"__batched_row__": k}

    def state_dict(self) -> dict:
        return self.marker


def _is_marker(state) -> bool:
    return isinstance(state, dict) and "__batched_row__" in state  # (the trainer keeps a deep copy of it)


class _Member:
    """One member's view: its job, index, whether it still trains."""

    def __init__(self, k: int, job):
        self.k, self.job, self.trainer = k, job, job.trainer  # k: its row in the group's tensors
        self.index = k  # its place among the jobs given (the callbacks' k)
        self.state = "training" if not job.trainer.done else "fitted"
        self.error: Optional[BaseException] = None
        self.checkpoint_every = int(job.cfg.trainer.checkpoint_every)
        self.row = _Row(k)


def _batched_optimiser(kind: str, model: BatchedFeedForward, jobs: Sequence) -> object:
    if kind == "adam":
        g = jobs[0].learner.optimizer.param_groups[0]
        return BatchedAdam(model, lr=[_opt_value(j, "lr") for j in jobs], betas=tuple(g["betas"]), eps=float(g["eps"]),
                           weight_decay=[_opt_value(j, "weight_decay") for j in jobs])
    if kind == "traingdx":
        return BatchedTrainGDX(model, **{key: [_opt_value(j, key) for j in jobs]
                                         for key in ("lr", "momentum", "lr_inc", "lr_dec", "max_perf_inc")})
    if kind == "trainscg":
        from ur10fd.learn.batched_scg import BatchedTrainSCG

        st = [j.learner.optimizer.param_groups[0] for j in jobs]
        return BatchedTrainSCG(model, sigma=[float(g["sigma"]) for g in st], lambda_=[float(g["lambda_"]) for g in st])
    raise ValueError(f"optim={kind} cannot run in a batched group (batched: {', '.join(OPTIMISERS)})")


def fit_group(jobs: Sequence, *, compile: bool = False, fast_tanh: bool = False, compact: bool = True,
              should_stop: Optional[Callable[[], bool]] = None,
              on_fitted: Optional[Callable[[int], None]] = None,
              on_failed: Optional[Callable[[int, BaseException], None]] = None) -> bool:
    """Train the prepared ``jobs`` (one :func:`group_key`) as one computation.

    Each member's ``last.pt`` and (best weights restored) ``best.pt`` are written when it stops,
    then ``on_fitted(k)``; a member whose epoch raises (a diverged loss) is masked out and
    ``on_failed(k, exc)`` is called, the others go on. ``should_stop()`` is asked at every epoch
    boundary: when true every member still training writes ``last.pt`` there (an exact resume
    point) and ``False`` is returned (``True``: every member ran to its end). ``compact``: once half
    the rows belong to stopped members, the group goes on with the others only (a stopped member
    costs nothing more; an early-stopped protocol's long tail runs at the size of its survivors)."""
    jobs = list(jobs)
    K = len(jobs)
    members = [_Member(k, j) for k, j in enumerate(jobs)]
    kind = jobs[0].cfg.optim.name
    scale = jobs[0].trainer.loss_scale
    model = BatchedFeedForward.from_members([j.learner.model for j in jobs], fast_tanh=fast_tanh)
    opt = _batched_optimiser(kind, model, jobs)
    for m in members:  # a member restored from a checkpoint would start there (not used by the launcher)
        if m.trainer.epoch > 0:
            raise ValueError("fit_group starts every member at epoch 0")
    def steps():
        if kind == "adam":
            return compile_adam_step(model, opt, scale) if compile else (
                lambda X, y, active=None: adam_step(model, opt, X, y, active, scale))
        return compile_loss_and_grad(model, scale) if compile else (lambda X, y: model.loss_and_grad(X, y, scale))

    step = loss_grad = steps()
    X_val = torch.stack([j.trainer.X_val for j in jobs]).to(model.dtype)
    y_val = torch.stack([j.trainer.y_val for j in jobs])
    task = jobs[0].trainer.task
    t0 = time.perf_counter()
    batches = GroupBatches([j.source for j in jobs], model.dtype)

    best = model.flat.clone()  # each member's kept weights (its trainer holds a marker meanwhile)

    def materialise(m: _Member) -> None:
        """The member's own model, optimiser and kept weights made real (before a checkpoint)."""
        if _is_marker(m.trainer.best_model_state):
            _load_row(m, best[m.k])
            m.trainer.best_model_state = copy.deepcopy(m.job.learner.model.state_dict())
        _sync(model, opt, m)

    for m in members:
        saver, payload = m.job.saver, m.job.saver.payload
        saver.payload = lambda which, m=m, payload=payload: (materialise(m), payload(which))[1]
        m.trainer.model = m.row

    def fitted(m: _Member) -> None:
        m.state = "fitted"
        m.job.saver.save("last")  # (materialised: the member's model holds its last weights)
        del m.job.saver.payload  # the writer's own again
        m.trainer.model = m.job.learner.model
        m.trainer.restore_best()
        m.job.saver.save("best")
        if on_fitted is not None:
            on_fitted(m.index)

    for m in members:
        if m.state == "fitted":
            fitted(m)
    while True:
        active = [m for m in members if m.state == "training"]
        if not active:
            return True
        if should_stop is not None and should_stop():
            for m in active:
                if m.trainer.epoch > 0:
                    m.job.saver.save("last")
                m.trainer.model = m.job.learner.model
            return False
        mask = torch.tensor([m.state == "training" for m in members])
        mask_arg = None if len(active) == K else mask
        lrs = {m.k: _opt_value(m.job, "lr") for m in active}
        for m in active:
            m.trainer.mid_epoch = True
        totals, count = [0.0] * K, 0
        for X, y in batches.epoch([m.state == "training" for m in members]):
            B = int(y.shape[1])
            if kind == "adam":
                losses = step(X, y, mask_arg)
            else:
                losses = opt.step(lambda X=X, y=y: loss_grad(X, y), mask_arg)
            vals = losses.tolist()
            for m in active:
                totals[m.k] += vals[m.k] / scale * B
            count += B
        for m in active:
            sch = m.job.learner.scheduler
            if sch is not None:
                with warnings.catch_warnings():  # the member's own optimiser never steps: it only holds the lr
                    warnings.filterwarnings("ignore", message="Detected call of `lr_scheduler.step", category=UserWarning)
                    sch.step()
                opt.lr[m.k] = _opt_value(m.job, "lr")
            elif kind == "traingdx":
                m.job.learner.optimizer.param_groups[0]["lr"] = float(opt.lr[m.k])
        logits = model(X_val)  # (K, n_val, C)
        v_loss, v_acc = _validation(logits, y_val, task, scale)
        for m in active:
            k = m.k
            val_loss, val_acc = v_loss[k], v_acc[k]
            if val_loss < m.trainer.best_val_loss or m.trainer.select == "last":
                best[k].copy_(model.flat[k])  # the weights end_epoch keeps (before its on_epoch may save them)
            try:
                m.trainer.end_epoch(totals[k] / max(count, 1), val_loss, val_acc, lrs[k], t0)
            except Exception as exc:  # noqa: BLE001 - this member fails, the group goes on
                m.state, m.error = "failed", exc
                m.trainer.model = m.job.learner.model
                m.job.tb.close()
                if on_failed is not None:
                    on_failed(m.index, exc)
                continue
            if m.trainer.done:
                if m.trainer.progress is not None:
                    m.trainer.progress.close()
                fitted(m)
        live = [m for m in members if m.state == "training"]
        if compact and 0 < len(live) <= K // 2:  # half the rows are stopped members: drop them
            rows = [m.k for m in live]
            model, opt = select_members(model, opt, rows)
            best, X_val, y_val = best[rows].clone(), X_val[rows], y_val[rows]
            batches.select(rows)
            for n, m in enumerate(live):
                m.k = n
            members, K = live, len(live)
            step = loss_grad = steps()


class GroupBatches:
    """The members' batch sources as one: each epoch's batches stacked (K, B, F) and (K, B).

    Members on :class:`~ur10fd.learn.data.FixedBatches` (the case the launcher groups): their data
    stacked once, each active member's epoch order drawn from its own generator exactly as its
    source would draw it (``torch.randperm`` per epoch; nothing for a full batch), and every batch
    one gather for the whole group. A stopped member draws nothing (its source's state stays where
    it stopped) and its rows are whatever is at hand (masked). Other sources: iterated together."""

    def __init__(self, sources: Sequence, dtype: torch.dtype):
        self.sources = list(sources)
        self.fixed = all(type(s) is FixedBatches for s in self.sources) and len(
            {(len(s.y), s.batch_size, s.shuffle) for s in self.sources}) == 1
        if self.fixed:
            self.X = torch.stack([s.X for s in self.sources]).to(dtype)  # (K, n, F)
            self.y = torch.stack([s.y for s in self.sources])
            self.n, self.batch_size = self.X.shape[1], self.sources[0].batch_size

    def epoch(self, active: Sequence[bool]):
        if not self.fixed:
            yield from self._zipped(active)
            return
        if self.batch_size is None:
            yield self.X, self.y
            return
        order = torch.stack([torch.randperm(self.n, generator=s._g) if a and s.shuffle else torch.arange(self.n)
                             for s, a in zip(self.sources, active)])
        # the whole epoch in its order, one gather; its batches are slices (views) of it
        X = torch.gather(self.X, 1, order.unsqueeze(-1).expand(-1, -1, self.X.shape[2]))
        y = torch.gather(self.y, 1, order)
        for i in range(0, self.n, self.batch_size):
            yield X[:, i:i + self.batch_size], y[:, i:i + self.batch_size]

    def select(self, rows: Sequence[int]) -> None:
        """Keep the members ``rows`` (in that order)."""
        self.sources = [self.sources[r] for r in rows]
        if self.fixed:
            self.X, self.y = self.X[list(rows)], self.y[list(rows)]

    def _zipped(self, active: Sequence[bool]):
        its = [iter(s) if a else None for s, a in zip(self.sources, active)]
        while True:
            got = [next(it, None) if it is not None else None for it in its]
            first = next((b for b in got if b is not None), None)
            if first is None:
                return
            if any(b is None for b, a in zip(got, active) if a):
                raise RuntimeError("the members' batch sources ran out at different batches")
            yield (torch.stack([b[0] if b is not None else torch.zeros_like(first[0]) for b in got]),
                   torch.stack([b[1] if b is not None else torch.zeros_like(first[1]) for b in got]))


def _validation(logits: torch.Tensor, y: torch.Tensor, task, scale: float) -> tuple[list[float], list[float]]:
    """Every member's validation loss (the task's, as its trainer computes it: the mean over the
    set, times ``scale`` and back) and headline, from logits (K, n, C): one pass for the group
    for the softmax cross-entropy and accuracy of ``fault_class``; the task's own functions per
    member otherwise."""
    K = logits.shape[0]
    if getattr(task, "name", "") == "fault_class":
        loss = torch.nn.functional.cross_entropy(logits.reshape(-1, logits.shape[-1]), y.reshape(-1),
                                                 reduction="none").view(K, -1).mean(1)
        if scale != 1.0:
            loss = loss * scale
        acc = (logits.argmax(-1) == y).to(torch.float64).mean(1)
        return (loss.double() / scale).tolist(), acc.tolist()
    losses = [float(task.loss(logits[k], y[k]) * scale) / scale for k in range(K)]
    return losses, [task.headline(logits[k], y[k]) for k in range(K)]


@torch.no_grad()
def _load_row(m: _Member, row: torch.Tensor) -> None:
    torch.nn.utils.vector_to_parameters(row.clone(), m.job.learner.model.parameters())


def _sync(model: BatchedFeedForward, opt, m: _Member) -> None:
    """Member k's weights and optimiser state into its own model and optimiser: what its
    checkpoint writer reads."""
    _load_row(m, model.flat[m.k])
    m.job.learner.optimizer.load_state_dict(opt.member_state_dict(m.k))


# ---- the launcher's side: a sweep's jobs as groups (hydra_plugins.ur10fd_batched_launcher) --------
PROG = "ur10fd.train"


def prepare_member(task_cfg: DictConfig):
    """A Hydra task function (run by Hydra's ``run_job`` in the job's folder, ``.hydra/`` written):
    claim the folder and prepare the job; a job that cannot start records ``error.json`` and
    returns None (the sweep goes on), as does a job refused its folder (recorded by the claim)."""
    from ur10fd.jobs import entry, training

    claimed = entry.claim(PROG)
    if claimed is None:
        return None
    out_dir, overrides, _ = claimed
    try:
        return training.prepare(task_cfg, out_dir, overrides)
    except Exception as exc:  # noqa: BLE001 - the job boundary, as run_job's
        entry.failed(PROG, exc, out_dir, overrides)
        entry.release(out_dir)
        return None
    except entry.Interrupted as exc:  # a signal during its data generation: stopped at once, recorded
        stop = entry.job_signals()
        if stop is not None:
            stop.closing = True
        entry.interrupted(PROG, exc, out_dir, overrides)
        entry.release(out_dir)
        raise


def plan(configs: Sequence[DictConfig], n_workers: int = 1, max_group: int = 64) -> list[list[int]]:
    """The sweep's jobs (their composed configs) as tasks: lists of job indices, a batched group
    (jobs of one :func:`config_key`, at most ``max_group``) or a single job (``why_not``). Groups
    are split until there are ``n_workers`` tasks where that is possible; the largest tasks
    come first (the workers take them in order)."""
    groups: dict[str, list[int]] = {}
    singles: list[list[int]] = []
    for i, cfg in enumerate(configs):
        if why_not(cfg) is not None:
            singles.append([i])
        else:
            groups.setdefault(config_key(cfg), []).append(i)
    tasks: list[list[int]] = []
    for idx in groups.values():
        for s in range(0, len(idx), max_group):
            tasks.append(idx[s:s + max_group])

    def cost(t: list[int]) -> float:
        """A task's work: its members' epochs x samples per epoch (the rate), plus a fixed cost."""
        c = configs[t[0]]
        return len(t) * (float(c.trainer.max_epochs) * float(c.freq) + 5e3)

    # split the largest group while it holds more than a worker's share of the work (or there are
    # fewer tasks than workers): the workers finish together instead of one waiting on the largest
    total = sum(cost(t) for t in tasks) + sum(cost(t) for t in singles)
    while n_workers > 1:
        big = max(tasks, key=cost, default=None)
        if big is None or len(big) < 2 or (cost(big) <= total / n_workers and len(tasks) + len(singles) >= n_workers):
            break
        tasks.remove(big)
        tasks += [big[:len(big) // 2], big[len(big) // 2:]]
    return sorted(tasks + singles, key=cost, reverse=True)


def run_task(indices: Sequence[int], configs: Sequence[DictConfig], hydra_context, task_function,
             options: dict) -> list:
    """Run one task of :func:`plan` in this process: a single job as Hydra's basic launcher runs it,
    a group through :func:`prepare_member`, :func:`fit_group` and
    :func:`ur10fd.jobs.training.finish`. Returns the jobs' ``JobReturn``s in ``indices``' order
    (the sweep objective, validation accuracy, or nan for a job that failed)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.utils import JobStatus, configure_log, run_job

    run = lambda cfg, fn: run_job(hydra_context=hydra_context, task_function=fn, config=cfg,  # noqa: E731
                                  job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")
    if len(indices) == 1 and why_not(configs[indices[0]]) is not None:
        return [run(configs[indices[0]], task_function)]
    from ur10fd.jobs import entry, training

    rets = []
    with entry.signals() as stop:
        stop.start()
        try:
            for i in indices:
                rets.append(run(configs[i], prepare_member))
        except entry.Interrupted as exc:  # while a member was prepared: it and those prepared before it recorded
            stop.closing = True
            for n, r in enumerate(rets):
                job = r.return_value if r.status == JobStatus.COMPLETED else None
                if job is not None:
                    entry.interrupted(PROG, training.interrupted(job, entry.Interrupted(exc.signum)), job.out_dir,
                                      list(configs[indices[n]].hydra.overrides.task))
                    entry.release(job.out_dir)
            raise SystemExit(128 + exc.signum) from None
        jobs = {n: r.return_value for n, r in enumerate(rets) if r.status == JobStatus.COMPLETED}
        for n, r in enumerate(rets):
            if n not in jobs or jobs[n] is None:
                r.return_value, r.status = float("nan"), JobStatus.COMPLETED
                jobs.pop(n, None)
        finished: set[int] = set()

        def job_logging(n: Optional[int]) -> None:  # a member's own log file; None: the sweep's
            cfg = configs[indices[0 if n is None else n]]
            HydraConfig.instance().set_config(cfg)
            configure_log(cfg.hydra.hydra_logging if n is None else cfg.hydra.job_logging, cfg.hydra.verbose)

        def done(n: int, job) -> None:
            job_logging(n)
            out, ov = job.out_dir, list(configs[indices[n]].hydra.overrides.task)
            try:
                result = training.finish(job)
                print(f"{PROG}: {training.closing_line(result, out)}")
                rets[n].return_value = float(result["val"]["accuracy"])
            except Exception as exc:  # noqa: BLE001
                entry.failed(PROG, exc, out, ov)
                rets[n].return_value = float("nan")
            finished.add(n)
            entry.release(out)
            job_logging(None)

        def fail(n: int, job, exc: BaseException) -> None:
            job_logging(n)
            entry.failed(PROG, exc, job.out_dir, list(configs[indices[n]].hydra.overrides.task))
            rets[n].return_value = float("nan")
            finished.add(n)
            entry.release(job.out_dir)
            job_logging(None)

        subgroups: dict[tuple, list[int]] = {}
        for n, job in jobs.items():
            subgroups.setdefault(group_key(job), []).append(n)
        complete = True
        try:
            with stop.deferred():
                for members in subgroups.values():
                    if not complete:
                        break
                    group = [jobs[n] for n in members]
                    log.info("batched group of %d jobs: %s", len(group), ", ".join(
                        " ".join(configs[indices[n]].hydra.overrides.task) or "(defaults)" for n in members))
                    try:
                        complete = fit_group(group, compile=options.get("compile", False),
                                             fast_tanh=options.get("fast_tanh", False), should_stop=stop.requested,
                                             on_fitted=lambda k, m=members: done(m[k], jobs[m[k]]),
                                             on_failed=lambda k, exc, m=members: fail(m[k], jobs[m[k]], exc))
                    except Exception as exc:  # noqa: BLE001 - the group's computation failed: every member still open
                        for n in members:
                            if n not in finished:
                                fail(n, jobs[n], exc)
        except entry.Interrupted:  # a second signal mid-epoch: at once, each open member's last resume point
            complete = False
        if not complete:  # a signal: every open member records where it stopped and its resume point
            stop.closing = True
            for n, job in jobs.items():
                if n not in finished:
                    finished.add(n)
                    exc = training.interrupted(job, entry.Interrupted(stop.signum))
                    entry.interrupted(PROG, exc, job.out_dir, list(configs[indices[n]].hydra.overrides.task))
                    entry.release(job.out_dir)
            raise SystemExit(128 + stop.signum)
    return rets


# ---- a sweep's processes stop with it (hydra.launcher.n_jobs > 1) ---------------------------------
# The launcher's worker processes (joblib's loky) die with the launcher's process, a kill -9
# included: Linux's parent-death signal (SIGKILL) and, where that is not to be had, a thread that
# polls the parent's pid. Each holds the sweep folder with its parent (entry.join_sweep): a rerun
# into the folder is refused while any process of the sweep lives. SIGTERM / SIGINT sent to the
# launcher's process reach every worker (SweepSignals); each stops its jobs as one job stops: at
# an epoch boundary, last.pt, error.json and its one line with the resume hint; a task not begun
# is not begun. The workers have a process group of their own, so a terminal's Ctrl-C reaches
# them once, through the launcher, not twice.

#: prctl(2) option: the signal a process gets when its parent dies
PR_SET_PDEATHSIG = 1
#: how often a worker looks for its parent where there is no parent-death signal, seconds
WATCH_EVERY = 0.2


class Stopped:
    """What a task of the plan returns when a signal stopped it: the exit status (128 + the
    signal) and whether any of its jobs had started (each then recorded and said where it stopped)."""

    def __init__(self, status: int, started: bool):
        self.status, self.started = int(status), bool(started)

    def __repr__(self) -> str:
        return f"Stopped({self.status}, started={self.started})"


def _die() -> None:
    if hasattr(signal, "SIGKILL"):
        os.kill(os.getpid(), signal.SIGKILL)
    os._exit(137)


def _parent_death_signal() -> bool:
    """Ask the kernel for SIGKILL when the parent dies (Linux); False where there is none."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch(parent: int, every: float) -> None:
    while True:
        time.sleep(every)
        if os.getppid() != parent:  # reparented: the parent is gone
            _die()


def die_with(parent: int, every: float = WATCH_EVERY) -> None:
    """This process ends when process ``parent`` (its parent) ends, however it ends: the kernel's
    parent-death signal where there is one, and a daemon thread that polls the parent's pid (the
    portable fallback, and a second guard). Ends it at once if the parent is gone already."""
    _parent_death_signal()
    if os.name != "posix":  # (no reparenting to watch for)
        return
    if os.getppid() != parent:
        _die()
    threading.Thread(target=_watch, args=(parent, every), name="ur10fd-watch-parent", daemon=True).start()


_WORKER: dict = {"sweep": None, "signum": None}


def _worker_signal(signum: int, frame) -> None:  # between tasks: the next task does not start
    if _WORKER["signum"] is None:
        _WORKER["signum"] = signum


def worker_start(parent: int, sweep_dir: Optional[str]) -> None:
    """The initializer of each of the launcher's worker processes (see above)."""
    die_with(parent)
    if hasattr(os, "setpgid"):
        with contextlib.suppress(OSError):
            os.setpgid(0, 0)
    for s in (signal.SIGTERM, signal.SIGINT):
        signal.signal(s, _worker_signal)
    _WORKER["sweep"] = sweep_dir
    if sweep_dir is not None:
        from ur10fd.jobs import entry

        if not entry.join_sweep(sweep_dir):  # the sweep is over, or the folder is another sweep's now
            _die()


def _noted_stop(sweep_dir: Optional[str]) -> Optional[int]:
    """The signal the sweep's parent noted in the sweep's lock (SweepSignals), or None."""
    if sweep_dir is None:
        return None
    from ur10fd.jobs import entry

    try:
        text = (Path(sweep_dir) / entry.SWEEP_LOCK).read_text()
    except (OSError, UnicodeDecodeError):
        return None
    for line in text.splitlines():
        if line.startswith("stop "):
            return int(line.split()[1])
    return None


def worker_stopped() -> Optional[int]:
    """In a worker: the signal that stops this sweep (its own, or its parent's note), or None."""
    if _WORKER["signum"] is None:
        _WORKER["signum"] = _noted_stop(_WORKER["sweep"])
    return _WORKER["signum"]


def run_stoppable(indices: Sequence[int], configs: Sequence[DictConfig], hydra_context, task_function,
                  options: dict, stopped: Callable[[], Optional[int]]):
    """:func:`run_task` as a unit a signal stops: its jobs' ``JobReturn``s, or :class:`Stopped`
    (the task not begun: ``stopped()`` says the sweep is stopping; or its jobs stopped by a signal,
    each recorded as a job alone records it). A signal before the first job starts waits for it
    (:func:`ur10fd.jobs.entry.job_prelude`), then stops it before its first epoch."""
    from ur10fd.jobs import entry

    try:
        with entry.job_prelude():
            signum = stopped()
            if signum is not None:
                return Stopped(128 + signum, started=False)
            return run_task(indices, configs, hydra_context, task_function, options)
    except entry.Interrupted as exc:  # (signals().start(): before any job of the task was prepared)
        return Stopped(128 + exc.signum, started=False)
    except SystemExit as exc:  # a job's or the group's stop: recorded, its line printed
        return Stopped(exc.code if isinstance(exc.code, int) else 1, started=True)


def run_in_worker(indices, configs, hydra_context, task_function, options):
    """:func:`run_stoppable` in a worker process: once a task is stopped, no later one starts."""
    out = run_stoppable(indices, configs, hydra_context, task_function, options, worker_stopped)
    if isinstance(out, Stopped) and _WORKER["signum"] is None:
        _WORKER["signum"] = out.status - 128
    return out


class SweepSignals(SignalHandlers):
    """SIGTERM / SIGINT in the launcher's process: recorded (:attr:`signum`) and, inside
    :meth:`forwarding`, passed on to every worker process that joined the sweep (each signal once
    to each worker: a second signal makes the workers abort at once, as a second signal does to a
    job alone), and noted in the sweep's lock for a worker not yet started or between tasks."""

    def __init__(self, sweep_dir: Optional[str] = None) -> None:
        self.sweep_dir = sweep_dir
        self.received: list[int] = []
        self._previous: dict = {}
        self._sent: dict[int, int] = {}
        self._noted = 0
        self._wake = threading.Event()
        self._done = threading.Event()

    @property
    def signum(self) -> Optional[int]:
        return self.received[0] if self.received else None

    def _handle(self, signum: int, frame) -> None:
        self.received.append(signum)
        self._wake.set()

    @contextlib.contextmanager
    def forwarding(self):
        """While the workers run: a thread passes each signal on (and to a worker started later)."""
        thread = threading.Thread(target=self._loop, name="ur10fd-sweep-signals", daemon=True)
        self._done.clear()
        thread.start()
        try:
            yield self
        finally:
            self._done.set()
            self._wake.set()
            thread.join()

    def _loop(self) -> None:
        while not self._done.is_set():
            self._wake.wait(0.1)
            self._wake.clear()
            if self.received:
                self._forward()

    def _forward(self) -> None:
        import multiprocessing

        from ur10fd.jobs import entry

        received = list(self.received)
        if self.sweep_dir is not None and self._noted == 0:
            with contextlib.suppress(OSError):  # before the workers are read: one that joins later sees the note
                with open(Path(self.sweep_dir) / entry.SWEEP_LOCK, "a") as fh:
                    fh.write(f"stop {received[0]}\n")
            self._noted = 1
        # a worker is signalled once it has joined (its handlers are in place; before that the
        # default action would kill it mid-start and joblib would end the others with it)
        joined = set(entry.lock_holders(self.sweep_dir, entry.SWEEP_LOCK)) if self.sweep_dir is not None else None
        for p in multiprocessing.active_children():
            pid = p.pid
            if pid is None or (joined is not None and pid not in joined):
                continue
            for s in received[self._sent.get(pid, 0):]:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, s)
            self._sent[pid] = len(received)
