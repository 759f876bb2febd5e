"""The training job.

:func:`train` builds every stage from the config (trajectory -> faults -> kinematics -> features
-> normalisation -> model), trains, evaluates validation and test once at the end with the best
weights, and writes ``metrics.json``, ``checkpoints/{best,last}.pt``, TensorBoard events and PNG
figures under ``out_dir``.

Every task trains (``task=``): the targets are ``task.targets_from(samples)`` (the faulty-joint
masks and each joint's offset in deg), ``metrics.json`` holds the task's scores (and its named
per-class / per-joint entries: ``per_class_recall`` for a classifier, ``per_joint_f1``,
``per_joint_mae_deg``), the confusion matrix, ROC and PR curves are the classifier's only (the
curves figure and the TensorBoard scalars name the task's loss and headline). With
``fault=multi`` the fixed data set is every faulty-joint subset the fault can draw along the
whole motion (:func:`ur10fd.learn.data.plant_samples`), split stratified by subset.

A sequence model (``model=gru``, ``tcn``, ``window_mlp``; :func:`ur10fd.config.build.data_plan`)
trains on causal windows ``(B, data.window, F)`` of motions split *by motion*: with a trajectory
kind that makes new motions (``trajectory=random``) ``data.n_motions`` random motions (default 20
for single faults, 10 for ``fault=multi``), each run once per class (per faulty-joint subset for
``fault=multi``), so a motion's own joint angles tell no class from another; with a one-motion
kind the motion runs once per class (subset) and is cut into ``data.n_motions`` time blocks
(default 20). The split is by motion (block): every run of a held-out motion is held out.
``data.source=fixed`` serves every window ``data.stride`` apart of the train motions
(:class:`~ur10fd.learn.sequences.FixedWindows`), ``on_the_fly`` fresh windows
(:class:`~ur10fd.learn.sequences.OnTheFlyWindows`). The loss flattens time into the batch
(``data.warmup`` first samples of a window left out); validation and test score every sample of
the held-out motions, each run whole (causal, from its first sample).

Under :func:`ur10fd.jobs.entry.run_job` (``python -m ur10fd.train``) SIGTERM / SIGINT stop the job:
during data generation at once (nothing is written yet), from then on at the next epoch boundary,
with ``last.pt`` written there (an exact resume point) and :class:`~ur10fd.jobs.entry.Interrupted`
raised for ``run_job`` to record.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import torch
from omegaconf import DictConfig, OmegaConf

from ur10fd import __version__
from ur10fd.config.build import (
    DataPlan,
    Scenario,
    absolute_paths,
    as_config,
    build_learner,
    build_scenario,
    data_plan,
    sync_fault_knobs,
    upgrade_config,
)
from ur10fd.config.components import build
from ur10fd.config.schema import TrainConfig, to_plain, validate
from ur10fd.config.traps import warn_chance_traps  # issue 21 item 7: chance-level traps (owned by config/traps.py)
from ur10fd.io import checkpoint, plots
from ur10fd.io.jsonio import write_json
from ur10fd.io.tensorboard import TensorBoardRun
from ur10fd.jobs.entry import Interrupted, disk_full, job_signals
from ur10fd.learn.data import (
    DataSet,
    FixedBatches,
    OnTheFlyBatches,
    fit_draw,
    plant_dataset,
    run_masks,
    stratified_split,
)
from ur10fd.learn.metrics import posteriors, reliability, roc_curves
from ur10fd.learn.posterior_calibration import PosteriorCalibration, nll, resolve_kind
from ur10fd.learn.posterior_calibration import fit as fit_calibration
from ur10fd.learn.normalisation import Scaler, scaler_from_state, scaler_kind
from ur10fd.learn.sequences import (
    FixedWindows,
    MotionSet,
    OnTheFlyWindows,
    group_parts,
    plant_runs,
    stack_motions,
    time_blocks,
    window_count,
)
from ur10fd.learn.tasks import TASKS, headline_objective
from ur10fd.learn.trainer import Progress, Trainer

log = logging.getLogger("ur10fd.train")

#: Keys a resumed run may change; everything else comes from the checkpoint. (``overwrite`` is
#: about the run folder, not the run: it is the command's, never the checkpoint's.)
RESUME_MUTABLE = ("trainer.", "resume", "overwrite", "posterior_calibration")


def resolve_resume(cfg: DictConfig, overrides: Sequence[str]) -> tuple[DictConfig, Optional[dict]]:
    """With ``resume=PATH``: the checkpoint's config plus the user's ``trainer.*`` overrides (and
    ``overwrite``). Any other override is refused (the data, model and optimiser are the
    checkpoint's)."""
    if cfg.resume is None:
        return cfg, None
    ckpt = checkpoint.load(cfg.resume)
    if ckpt.get("weights") == "best":
        raise ValueError(f"resume={cfg.resume!r} is a best.pt (best weights with the last optimiser state); "
                         "resume from checkpoints/last.pt")
    keep = []
    for ov in overrides:
        key = ov.split("=", 1)[0].lstrip("+~")
        if key.startswith("hydra."):
            continue
        if not key.startswith(RESUME_MUTABLE):
            raise ValueError(f"{key} cannot be changed when resuming: the run continues with its checkpoint's config "
                             "(only trainer.* and overwrite may change)")
        keep.append(ov)
    base = as_config(upgrade_config(ckpt.get("config_unresolved") or ckpt["config"]), TrainConfig)
    mutable = OmegaConf.from_dotlist([o.lstrip("+") for o in keep])
    merged = OmegaConf.merge(base, mutable)
    merged.resume = cfg.resume
    merged.overwrite = bool(cfg.get("overwrite", False))
    return merged, ckpt


def nothing_to_do(resume: str, overrides: Sequence[str]) -> Optional[str]:
    """The one line for ``resume=`` of a finished run that has no epoch left to train (its
    ``trainer.max_epochs`` spent or stopped early, with the ``trainer.*`` values of
    ``overrides``), None otherwise: a checkpoint that is not a finished run's ``last.pt`` (its
    folder without the ``metrics.json`` of that epoch: the resume completes it), a larger budget,
    or anything the job itself must refuse (it then does, in one line)."""
    import json

    from ur10fd.jobs.entry import _override_values, override_arg

    try:
        ckpt = checkpoint.load(resume)
        state, trainer_cfg = ckpt["trainer"], dict(ckpt["config"]["trainer"])
        epoch = int(state["epoch"])
        metrics_path = Path(resume).parent.parent / "metrics.json"
        metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
        if ckpt.get("weights") == "best" or metrics.get("status") != "completed" or metrics.get("epochs_run") != epoch:
            return None
        given = {}
        for key in ("max_epochs", "patience"):
            values = _override_values(list(overrides), f"trainer.{key}")
            given[key] = int(values[-1]) if values else int(trainer_cfg[key])
        stopped = int(state["bad_epochs"]) >= given["patience"]
    except Exception:  # noqa: BLE001 - not for this check to judge: the job loads it and says what is wrong
        return None
    if epoch < given["max_epochs"] and not stopped:
        return None
    if epoch >= given["max_epochs"]:
        why = f"max epochs reached: {epoch} of trainer.max_epochs={given['max_epochs']}"
        more = f"raise trainer.max_epochs (e.g. {override_arg('resume', resume)} trainer.max_epochs={2 * epoch})"
    else:
        why = (f"stopped early at epoch {epoch}: no validation improvement for trainer.patience={given['patience']} "
               "epochs")
        more = "raise trainer.patience"
    return (f"nothing to do: {resume} is a finished run ({why}, best epoch {state['best_epoch']}); its results are "
            f"in {metrics_path}; to train on, {more}")


def stop_reason(trainer: Trainer) -> str:
    """Why a finished fit stopped, and which weights it kept (``train.log``'s and ``metrics.json``'s)."""
    if trainer.select == "last":
        kept = f"the weights of the last epoch ({trainer.best_epoch}) kept (trainer.select=last)"
    else:
        kept = f"best epoch {trainer.best_epoch} restored"
    if trainer.stopped_early:
        return (f"early stop at epoch {trainer.epoch} (no validation improvement for {trainer.patience} epochs), "
                f"{kept}")
    return f"max epochs reached ({trainer.epoch} of {trainer.max_epochs}), {kept}"


def tensorboard_name(cfg: DictConfig, overrides: Sequence[str]) -> str:
    """The TensorBoard run name of a training job: ``train-`` and its key overrides (those that
    change what is trained: not ``resume``, ``overwrite``, ``trainer.progress`` / ``threads`` /
    ``figures`` / ``tensorboard``), e.g. ``train-experiment=quick,freq=50,seed=1``;
    ``train-resume-...`` for a resumed run, ``train-defaults`` without any; at most 120
    characters (longer: cut, with 8 hex of its SHA-1)."""
    import hashlib

    skip = ("resume", "overwrite", "trainer.progress", "trainer.threads", "trainer.figures", "trainer.tensorboard")
    keep = [o.lstrip("+") for o in overrides if not o.lstrip("+~").startswith("hydra")
            and o.lstrip("+~").split("=", 1)[0] not in skip]
    head = "train-resume" if cfg.get("resume") else "train"
    body = ",".join(keep) or (str(cfg.get("tag") or "") or "defaults")
    name = f"{head}-{body}".replace("/", "_").replace("\\", "_")
    if len(name) > 120:
        name = f"{name[:111]}-{hashlib.sha1(name.encode()).hexdigest()[:8]}"
    return name


def _hparams(cfg: DictConfig) -> dict:
    return {"freq": cfg.freq, "fault_deg": cfg.fault_deg, "amplitude_deg": cfg.disturbance.amplitude_deg,
            "disturbance_hz": cfg.disturbance.freq_hz, "seed": cfg.seed, "features": cfg.features.name,
            "task": cfg.task.name, "model": cfg.model.name, "hidden": str(list(cfg.model.get("hidden", []))),
            "activation": cfg.model.get("activation", ""), "optim": cfg.optim.name, "lr": cfg.optim.get("lr", 0.0),
            "source": cfg.data.source, "trajectory": cfg.trajectory.name, "robot": cfg.robot.urdf,
            "scaler": cfg.scaler.name}


@dataclass
class TrainingJob:
    """One training job with every stage built (:func:`prepare`), ready for its fit: the plain
    :class:`~ur10fd.learn.trainer.Trainer` (:func:`train`) or a batched group
    (:mod:`ur10fd.jobs.batched_training`), then :func:`finish`."""

    cfg: DictConfig
    out_dir: Path
    ckpt: Optional[dict]
    t0: float
    sc: Scenario
    parts: tuple
    U: torch.Tensor
    Y: torch.Tensor
    learner: object
    source: object
    tb: TensorBoardRun
    saver: "_Checkpoints"
    trainer: Trainer
    seq: Optional["SequenceData"] = None  # a sequence model's motions (U, Y are None then; parts index motions)


@dataclass
class SequenceData:
    """A sequence model's data: the motions (raw features, masks, offsets ...), the train /
    validation / test motion indices, how they were split (``plan.split``: ``motions`` or
    ``time_blocks``), and once the scaler and the task are known each motion's scaled features
    (float32) and per-sample targets."""

    plan: DataPlan
    motions: MotionSet
    parts: tuple
    X: Optional[list] = None
    Y: Optional[list] = None

    def prepared(self, scaler: Scaler, task) -> "SequenceData":
        self.X, self.Y = self.motions.scaled(scaler), self.motions.targets(task)
        return self

    def stacked(self, part: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The motions of ``parts[part]`` as one batch, run whole: X (M, N, F), Y (M, N, ...), valid (M, N)."""
        return stack_motions(self.X, self.Y, self.parts[part].tolist())

    def n_samples(self, part: int) -> int:
        return sum(self.motions.lengths[m] for m in self.parts[part].tolist())


def train(cfg: DictConfig, out_dir: Path, overrides: Sequence[str] = ()) -> dict:
    """Run one training job; returns the content of ``metrics.json``."""
    stop = job_signals()
    job = None
    try:
        with contextlib.ExitStack() as held:
            job = prepare(cfg, out_dir, overrides, stop=stop, held=held)
            try:
                _fit(job.trainer, job.saver, job.tb)
                if job.trainer.interrupted:
                    raise Interrupted(stop.signum)
                return finish(job)
            except Interrupted as exc:
                raise interrupted(job, exc)
    except OSError as exc:
        if disk_full(exc):
            raise _disk_full(job, cfg, exc)
        raise


def _disk_full(job: Optional[TrainingJob], cfg: DictConfig, exc: OSError) -> OSError:
    """``exc`` (ENOSPC / EDQUOT) with the resume point the job leaves as ``exc.resume`` (and
    ``resume_epoch``): the last ``last.pt`` written whole (a failed write leaves the one before it
    and no temporary file), else the checkpoint it resumed from, else None; TensorBoard closed
    (best effort). :func:`ur10fd.jobs.entry.failed` says it in one line."""
    exc.resume, exc.resume_epoch = None, None
    if job is not None:
        with contextlib.suppress(Exception):
            job.tb.close()
        last = job.saver.dir / "last.pt"
        if job.saver.saved_epoch is not None and last.is_file():
            exc.resume, exc.resume_epoch = last, job.saver.saved_epoch
    if exc.resume is None and cfg.get("resume"):
        exc.resume = Path(str(cfg.resume))
        if job is not None and job.ckpt is not None:
            exc.resume_epoch = int(job.ckpt["trainer"]["epoch"])
    return exc


def prepare(cfg: DictConfig, out_dir: Path, overrides: Sequence[str] = (), stop=None,
            held: Optional[contextlib.ExitStack] = None) -> TrainingJob:
    """Every stage of one job built from its config, its outputs opened (TensorBoard, the
    checkpoint writer), a resume restored. Data generation runs before the first file is written:
    a signal there stops the job at once (nothing half-written); from the first file on (with
    ``stop``, the job's :class:`~ur10fd.jobs.entry.JobSignals`, deferred in ``held``) a signal
    only sets a flag, read at the next epoch boundary."""
    validate(cfg)
    cfg, ckpt = resolve_resume(cfg, overrides)
    if ckpt is not None:
        validate(cfg)  # the checkpoint's config with the new trainer.* values
        _scaler_node(cfg, ckpt["scaler"])
    else:
        absolute_paths(cfg)
    sync_fault_knobs(cfg)
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.set_flush_denormal(True)
    if cfg.trainer.threads > 0:
        torch.set_num_threads(cfg.trainer.threads)
    torch.manual_seed(cfg.seed)
    dtype = getattr(torch, cfg.trainer.dtype)

    sc = build_scenario(cfg)
    plan = data_plan(cfg, sc)
    warn_chance_traps(cfg, sc, log)  # issue 21 item 7: one warning line before training
    names = sc.features.feature_names(sc.robot.dof)
    seq, U, Y, val_mask = None, None, None, None
    if not plan.sequence:
        ds, (tr, va, te) = _split_data(cfg, sc)
        scaler = scaler_from_state(ckpt["scaler"]) if ckpt else _fit_scaler(cfg, sc, ds, tr, names)
        U = scaler(ds.X).to(dtype)
        learner = build_learner(cfg, sc)  # the model first: its initialisation follows torch.manual_seed(cfg.seed)
        if dtype != torch.float32:
            learner.model.to(dtype)  # in place: the optimiser keeps its parameters
        Y = learner.task.targets_from(ds)  # fault_class: the class labels of ds.mask
        source = _batch_source(cfg, sc, scaler, U[tr], Y[tr], learner)
        X_val, Y_val = U[va], Y[va]
    else:
        motions, (tr, va, te) = sequence_motions(cfg, sc, plan)
        seq = SequenceData(plan, motions, (tr, va, te))
        if ckpt:
            scaler = scaler_from_state(ckpt["scaler"])
        else:
            scaler = build("scaler", cfg.scaler, feature_names=tuple(names)).fit(motions.rows(tr.tolist()))
        learner = build_learner(cfg, sc)
        if dtype != torch.float32:
            learner.model.to(dtype)
        seq.prepared(scaler, learner.task)
        source = _window_source(cfg, sc, plan, scaler, seq, learner)
        X_val, Y_val, val_mask = seq.stacked(1)
    if stop is not None and held is not None:
        held.enter_context(stop.deferred())
    tb = TensorBoardRun(out_dir / "tensorboard", enabled=cfg.trainer.tensorboard, name=tensorboard_name(cfg, overrides))
    saver = _Checkpoints(cfg, sc, learner, scaler, source, out_dir / "checkpoints")

    task = learner.task

    def on_epoch(record: dict) -> None:
        _tb_epoch(tb, record, task)
        if record["epoch"] % cfg.trainer.checkpoint_every == 0:
            saver.save("last")

    progress = Progress(cfg.trainer.max_epochs, cfg.trainer.progress, cfg.trainer.log_every,
                        **({} if task.name == "fault_class" else
                           {"headline": f"val_{task.headline_key}", "percent": task.headline_percent}))
    trainer = Trainer(learner.model, learner.optimizer, source, X_val, Y_val, cfg.trainer.max_epochs,
                      cfg.trainer.patience, on_epoch=on_epoch, progress=progress, scheduler=learner.scheduler,
                      loss_scale=1.0 / learner.n_outputs if cfg.optim.perf == "element" else 1.0,
                      task=task, should_stop=None if stop is None else stop.requested,
                      select=cfg.trainer.select, sequence=plan.sequence, warmup=cfg.data.warmup, val_mask=val_mask)
    saver.trainer = trainer
    if ckpt is not None:
        _restore(ckpt, cfg, learner, trainer, source)
    return TrainingJob(cfg, out_dir, ckpt, t0, sc, (tr, va, te), U, Y, learner, source, tb, saver, trainer, seq)


def sequence_motions(cfg: DictConfig, sc: Scenario, plan: Optional[DataPlan] = None) -> tuple[MotionSet, tuple]:
    """A sequence model's motions and their train / validation / test split (motion indices),
    deterministic from the config (one generator seeded with ``seed``): ``data.n_motions`` random
    motions, each run once per class (``fault=multi``: per faulty-joint subset), or the one motion
    run once per class cut into ``data.n_motions`` time blocks; split by motion (block), every run
    of it in the same part (see the module's docstring)."""
    plan = plan or data_plan(cfg, sc)
    plant, d = sc.plant(), cfg.data
    masks = run_masks(plant)
    if plan.split == "motions":
        ms = plant_runs(plant, sc.trajectory, sc.sample_hz, plan.n_motions, masks, sc.features.name, seed=cfg.seed,
                        onset_prob=d.onset_prob, fresh_motions=True)
    else:
        runs = plant_runs(plant, sc.trajectory, sc.sample_hz, 1, masks, sc.features.name, seed=cfg.seed,
                          onset_prob=d.onset_prob, fresh_motions=False)
        ms = time_blocks(runs, plan.n_motions)
    return ms, group_parts(ms.group, d.train_fraction, d.val_fraction, seed=cfg.seed)


def _window_source(cfg: DictConfig, sc: Scenario, plan: DataPlan, scaler: Scaler, seq: SequenceData, learner):
    """A sequence model's batches: every window of the train motions (fixed), or fresh windows."""
    d = cfg.data
    if d.source == "on_the_fly":
        return OnTheFlyWindows(sc.plant(torch.float32), sc.trajectory, scaler, sc.features.name, plan.window,
                               sc.sample_hz, d.batch_size, d.batches_per_epoch, seed=cfg.seed + 1, task=learner.task,
                               onset_prob=d.onset_prob, fresh_motions=True if d.fresh_motions else None,
                               windows_per_call=d.windows_per_call)
    tr = seq.parts[0].tolist()
    n_windows = window_count([seq.motions.lengths[m] for m in tr], plan.window, plan.stride)
    if n_windows == 0:
        raise ValueError(f"data.window={plan.window} is longer than every training motion (the longest has "
                         f"{max(seq.motions.lengths[m] for m in tr)} samples): lower data.window")
    batch_size = None if cfg.optim.full_batch else d.batch_size
    if d.n_batches and not cfg.optim.full_batch:
        batch_size = math.ceil(n_windows / d.n_batches)
    return FixedWindows(seq.X, seq.Y, learner.n_outputs, plan.window, plan.stride, batch_size=batch_size,
                        seed=cfg.seed + 1, motions=tr)


def interrupted(job: TrainingJob, exc: "Interrupted") -> "Interrupted":
    """``exc`` with where the job stopped and the resume point it left (TensorBoard closed)."""
    trainer, saver = job.trainer, job.saver
    exc.epoch = trainer.epoch if trainer.epoch > 0 else None
    if saver.saved_epoch is not None:
        exc.resume, exc.resume_epoch = saver.dir / "last.pt", saver.saved_epoch
    job.tb.close()
    return exc


def finish(job: TrainingJob) -> dict:
    """After the fit (best weights restored, ``best.pt`` written): validation and test once,
    ``metrics.json``, the figures and TensorBoard's summary; returns the metrics."""
    cfg, learner, trainer, saver, sc = job.cfg, job.learner, job.trainer, job.saver, job.sc
    tr, va, te = job.parts
    task, dof = learner.task, sc.robot.dof
    learner.model.eval()
    with torch.no_grad():
        (logits_va, y_va), (logits_te, y_te) = _outputs(job, 1), _outputs(job, 2)
    names = task.output_names(dof)
    m_val, m_test = task.scores(logits_va, y_va), task.scores(logits_te, y_te)
    calibrated = _calibrate(job, logits_va, y_va, logits_te, y_te, m_test)  # fault_class: fitted, in best.pt
    if job.seq is None:
        sizes = {"n_train": int(len(tr)), "n_val": int(len(va)), "n_test": int(len(te))}
    else:
        sizes = {"n_train": job.seq.n_samples(0), "n_val": int(len(y_va)), "n_test": int(len(y_te)),
                 "sequence": _sequence_summary(job)}
    result = {
        "status": "completed", "val": m_val, "test": m_test,
        **task.named_scores(m_test, dof),
        "epochs_run": trainer.epoch, "best_epoch": trainer.best_epoch, "stopped_early": trainer.stopped_early,
        "stop_reason": stop_reason(trainer), "wall_time_s": time.perf_counter() - job.t0,
        **sizes,
        "class_names": names, "feature_names": list(saver.static["feature_names"]), "config": saver.plain_cfg,
        "output_dir": str(job.out_dir), "ur10fd_version": __version__,
        **calibrated,
    }
    _figures_and_tensorboard(cfg, job.tb, trainer, logits_te, y_te, m_val, m_test, names, job.out_dir, task,
                             calibrated.get("reliability"))
    result["wall_time_s"] = time.perf_counter() - job.t0
    result["warnings"] = warn_chance_traps(cfg, sc, log, again=True)  # issue 21 item 7: said again at the end
    write_json(job.out_dir / "metrics.json", result)
    # the log ends with why the fit stopped and the result (the closing line)
    log.info("stopped: %s", result["stop_reason"])
    log.info("finished: %s", closing_line(result, job.out_dir))
    return result


def _calibrate(job: TrainingJob, logits_va, y_va, logits_te, y_te, m_test: dict) -> dict:
    """A ``fault_class`` model's posterior calibration (``calibration=``; default temperature),
    fitted on the validation split's outputs of the kept weights and written into ``best.pt``
    (``last.pt`` keeps none: its weights are another epoch's); the test split's expected
    calibration error with and without it into ``m_test`` (``ece``, ``ece_uncalibrated``), and
    metrics.json's ``calibration`` and ``reliability`` (the test split's bins). Another task:
    nothing (``{}``)."""
    task = job.learner.task
    kind = resolve_kind(job.cfg.get("posterior_calibration"), task.name)
    if task.name != "fault_class":
        return {}
    cal: PosteriorCalibration = fit_calibration(kind, logits_va, y_va, fitted_on="the validation split")
    job.saver.calibration = cal.to_entry()
    job.saver.save("best")
    log.info("posterior calibration: %s", cal.describe())
    z = logits_te.detach().to(torch.float64)
    zc = cal.apply(z)  # the calibrated logits: a vector scaling may move a decision, a temperature never
    rel = reliability(torch.softmax(zc, dim=-1), y_te)
    raw = reliability(torch.softmax(z, dim=-1), y_te)
    m_test["ece"], m_test["ece_uncalibrated"] = rel["ece"], raw["ece"]
    summary = cal.summary() | ({"test_cross_entropy": nll(zc, y_te),
                                "test_accuracy": float((zc.argmax(-1) == y_te).double().mean())} if len(y_te) else {})
    return {"calibration": summary,
            "reliability": {"split": "test", "binning": rel["binning"], "n_bins": rel["n_bins"],
                            "calibrated": rel, "uncalibrated": raw}}


def _outputs(job: TrainingJob, part: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The model's outputs (samples, C) and the targets of the validation (1) or test (2) part:
    its rows, or every sample of its motions, each run whole."""
    model = job.learner.model
    if job.seq is None:
        idx = job.parts[part]
        return model(job.U[idx]), job.Y[idx]
    X, Y, valid = job.seq.stacked(part)
    return model(X.to(job.trainer.X_val.dtype))[valid], Y[valid]


def _sequence_summary(job: TrainingJob) -> dict:
    seq, d = job.seq, job.cfg.data
    group = seq.motions.group
    out = {"window": seq.plan.window, "split": seq.plan.split, "warmup": int(d.warmup),
           "n_motions": {p: int(len(torch.unique(group[i]))) for p, i in zip(("train", "val", "test"), seq.parts)},
           "n_runs": {p: int(len(i)) for p, i in zip(("train", "val", "test"), seq.parts)},
           "motion_samples": {"min": min(seq.motions.lengths), "max": max(seq.motions.lengths)},
           "sample_hz": float(job.sc.sample_hz)}
    if isinstance(job.source, FixedWindows):
        out |= {"stride": seq.plan.stride, "n_windows_train": job.source.n_windows}
    else:
        out |= {"windows_per_epoch": len(job.source) * job.source.batch_size,
                "windows_per_call": job.source.windows_per_call}
    return out


def closing_line(result: dict, out_dir: Path) -> str:
    """The one line a finished training job prints."""
    return (f"{_task_class(result).summary(result['test'])} ({result['epochs_run']} epochs, best "
            f"{result['best_epoch']}, {result['wall_time_s']:.1f} s) -> {out_dir}")


def objective(result: dict) -> float:
    """A finished job's sweep objective (to maximise): the task's validation headline, never the
    test's (validation accuracy for ``fault_class``, exact match for the multi-label tasks,
    minus the offset MAE for ``fault_size``)."""
    return headline_objective(_task_class(result).name, result["val"])


def _task_class(result: dict):
    node = (result.get("config") or {}).get("task") or "fault_class"
    return TASKS.get(node.get("name", "fault_class") if isinstance(node, dict) else node)


def _split_data(cfg: DictConfig, sc) -> tuple:
    """The scenario's data set and its stratified split; refuses a split that misses a class."""
    ds = plant_dataset(sc.plant(), sc.trajectory, sc.sample_hz, sc.features.name, seed=cfg.seed)
    parts = stratified_split(ds.y, cfg.data.train_fraction, cfg.data.val_fraction, seed=cfg.seed)
    n_classes = len(torch.unique(ds.y))
    for part, idx in zip(("train", "validation", "test"), parts):
        if len(torch.unique(ds.y[idx])) < n_classes:
            raise ValueError(f"freq={cfg.freq} gives {len(ds) // n_classes} samples per class: the {part} "
                             "split misses a class; raise freq or trajectory.duration_s")
    return ds, parts


#: The scaler kinds fitted on :func:`ur10fd.learn.data.fit_draw` (fresh motions) instead of the
#: configured motion's train split when ``data.fresh_motions``: a standard deviation measured on one
#: motion understates the spread of the joint-dependent features over the motions trained on (the
#: min-max bounds stay the study's: the train split's, clipped).
FIT_ON_DRAW = ("zscore",)


def _fit_scaler(cfg: DictConfig, sc: Scenario, ds: DataSet, tr: torch.Tensor, names) -> Scaler:
    """The configured scaler (``scaler/``), fitted on the train split; with ``data.fresh_motions``
    and a kind of :data:`FIT_ON_DRAW`, on a deterministic draw of fresh motions from the batch
    source's plant and seed stream (own generator, seed + 2: the source's batches, the model's
    initialisation and a resume are untouched; a resume reloads the fitted scaler)."""
    scaler = build("scaler", cfg.scaler, feature_names=tuple(names))
    if cfg.data.source == "on_the_fly" and cfg.data.fresh_motions and cfg.scaler.name in FIT_ON_DRAW:
        X = fit_draw(sc.plant(torch.float32), sc.trajectory, sc.features.name, seed=cfg.seed + 2, fresh_motions=True)
        return scaler.fit(X)
    return scaler.fit(ds.X[tr])


def _scaler_node(cfg: DictConfig, state: dict) -> None:
    """A resumed checkpoint's config without a ``scaler`` node (written before the group): the
    node of the scaler it holds, so the run's new checkpoints and metrics name it."""
    if OmegaConf.is_missing(cfg, "scaler"):
        kind = scaler_kind(state)
        node = {"name": kind, "eps": float(state.get("eps", 1e-9 if kind == "minmax" else 1e-6))}
        node["clip"] = state.get("clip", True) if kind == "minmax" else state.get("clip")
        cfg.scaler = node


def _batch_source(cfg: DictConfig, sc, scaler: Scaler, U_train, Y_train, learner):
    """The trainer's batches: the fixed train split (the study's), or fresh plant samples."""
    batch_size = None if cfg.optim.full_batch else cfg.data.batch_size
    if cfg.data.n_batches and cfg.data.source == "fixed" and not cfg.optim.full_batch:
        batch_size = math.ceil(len(Y_train) / cfg.data.n_batches)
    if cfg.data.source == "fixed":
        return FixedBatches(U_train, Y_train, learner.n_outputs, batch_size=batch_size, seed=cfg.seed + 1)
    return OnTheFlyBatches(sc.plant(torch.float32), sc.trajectory, scaler, sc.features.name, batch_size or 1024,
                           cfg.data.batches_per_epoch, seed=cfg.seed + 1, task=learner.task,
                           fresh_motions=cfg.data.fresh_motions)


class _Checkpoints:
    """Writes ``last.pt`` / ``best.pt``: everything a resume or a later experiment needs."""

    def __init__(self, cfg: DictConfig, sc, learner, scaler: Scaler, source, ckpt_dir: Path):
        self.learner, self.scaler, self.source, self.dir = learner, scaler, source, ckpt_dir
        self.plain_cfg = to_plain(cfg)
        self.source_cfg = OmegaConf.to_container(cfg, resolve=False)  # fault_deg= etc. still feed the fault
        self.static = {"feature_names": list(sc.features.feature_names(sc.robot.dof)),
                       "class_names": learner.task.output_names(sc.robot.dof),
                       "robot": {"name": sc.robot.name, "dof": sc.robot.dof, "joint_names": sc.robot.joint_names}}
        self.in_features = sc.features.dim_for(sc.robot.dof)
        self.trainer: Optional[Trainer] = None
        self.saved_epoch: Optional[int] = None  # the epoch of the last.pt this job wrote
        self.calibration: Optional[dict] = None  # the kept weights' posterior calibration (best.pt's), once fitted

    def payload(self, which: str) -> dict:
        lr, tr = self.learner, self.trainer
        state = tr.best_model_state if which == "best" else lr.model.state_dict()
        return {"format_version": checkpoint.FORMAT_VERSION, "ur10fd_version": __version__, "epoch": tr.epoch,
                "weights": which,
                "model": {"name": lr.model_name, "kwargs": lr.model_kwargs, "in_features": self.in_features,
                          "n_classes": lr.n_outputs, "state": state},
                "optimizer": lr.optimizer.state_dict(), "trainer": tr.state_dict(),
                "scheduler": None if lr.scheduler is None else lr.scheduler.state_dict(),
                "rng": checkpoint.rng_state(self.source.state_dict()), "config": self.plain_cfg,
                "config_unresolved": self.source_cfg, "scaler": self.scaler.state_dict(), **self.static,
                **({"calibration": self.calibration} if which == "best" and self.calibration is not None else {})}

    def save(self, which: str) -> None:
        checkpoint.save_atomic(self.payload(which), self.dir / f"{which}.pt")
        if which == "last":
            self.saved_epoch = self.trainer.epoch


def _restore(ckpt: dict, cfg: DictConfig, learner, trainer: Trainer, source) -> None:
    """Continue exactly where ``ckpt`` stopped: weights, optimiser, schedule, trainer, every RNG."""
    learner.model.load_state_dict(ckpt["model"]["state"])
    learner.optimizer.load_state_dict(ckpt["optimizer"])
    if learner.scheduler is not None:
        learner.scheduler.load_state_dict(ckpt["scheduler"])
        learner.scheduler.T_max = cfg.trainer.max_epochs  # a larger budget stretches the cosine, not restarts it
    trainer.load_state_dict(ckpt["trainer"])
    trainer.stopped_early = trainer.bad_epochs >= trainer.patience
    checkpoint.set_rng_state(ckpt["rng"])
    source.load_state_dict(ckpt["rng"]["source"])
    log.info("resumed from %s at epoch %d", cfg.resume, trainer.epoch)


def _fit(trainer: Trainer, saver: _Checkpoints, tb: TensorBoardRun) -> None:
    """Train, then write ``last.pt`` and (best weights restored) ``best.pt``; a fit stopped at an
    epoch boundary by a signal (``trainer.interrupted``) writes ``last.pt`` only."""
    try:
        trainer.fit()
        if trainer.interrupted:
            if trainer.epoch > 0:  # an epoch boundary: an exact resume point (before the first: nothing to keep)
                saver.save("last")
            return
    except BaseException:
        # nothing already done is lost: between epochs the state is whole and is saved; inside an
        # epoch it is not, so last.pt keeps the last periodic checkpoint (an exact resume point)
        if not trainer.mid_epoch:
            try:
                saver.save("last")
            except OSError as err:  # e.g. a full disk: last.pt keeps the last checkpoint written (whole)
                log.warning("cannot write %s (%s): it keeps the last checkpoint written", saver.dir / "last.pt",
                            err.strerror or type(err).__name__)
        else:
            log.warning("interrupted inside epoch %d: %s keeps the last checkpoint written", trainer.epoch + 1,
                        saver.dir / "last.pt")
        with contextlib.suppress(Exception):  # the error that stopped the fit is the one to report
            tb.close()
        raise
    saver.save("last")
    trainer.restore_best()
    saver.save("best")


def _tb_epoch(tb: TensorBoardRun, record: dict, task) -> None:
    """One epoch's scalars: the classifier's as ever; another task's headline under its own name."""
    if task.name == "fault_class":
        tb.epoch(record)
    elif tb.writer is not None:
        step = int(record["epoch"])
        tb.writer.add_scalar("loss/train", record["train_loss"], step)
        tb.writer.add_scalar("loss/val", record["val_loss"], step)
        tb.writer.add_scalar(f"{task.headline_key}/val", record["val_accuracy"], step)
        tb.writer.add_scalar("lr", record["lr"], step)


def _kept(trainer) -> tuple[Optional[int], str]:
    """(the epoch whose weights a finished fit kept, its label) for the curves."""
    return trainer.best_epoch, ("last epoch kept" if trainer.select == "last" else "best epoch restored")


def _curves(history, task, trainer=None):
    """The loss and headline curves, labelled for the task (the classifier's figure as ever), the
    kept epoch marked."""
    epoch, kept = _kept(trainer) if trainer is not None else (None, "")
    fig = plots.curves_figure(history, epoch, kept)
    if task.name != "fault_class":
        a1, a2 = fig.axes[:2]
        a1.set_ylabel(task.loss_label)
        a2.clear()
        scale = 100.0 if task.headline_percent else 1.0
        a2.plot([h["epoch"] for h in history], [scale * h["val_accuracy"] for h in history], label="validation")
        a2.set_xlabel("epoch")
        a2.set_ylabel(task.headline_label)
        if epoch is not None:
            a2.axvline(epoch, color="0.4", ls="--", lw=1.0, label=f"{kept} ({epoch})")
        a2.legend()
    return fig


def _figures_and_tensorboard(cfg, tb, trainer, logits_te, Y_te, m_val, m_test, names, out_dir: Path,
                             task=None, rel: Optional[dict] = None) -> None:
    if task is not None and task.name != "fault_class":
        _task_figures(cfg, tb, trainer, m_val, m_test, out_dir, task)
        return
    if cfg.trainer.figures or cfg.trainer.tensorboard:
        fpr, tpr = roc_curves(logits_te, Y_te)
        figs = {"confusion_matrix": plots.confusion_figure(m_test["confusion_matrix"], names, "Test confusion matrix"),
                "roc": plots.roc_figure(fpr, tpr, names, _per_class_auc(fpr, tpr), "Test one-vs-rest ROC"),
                "curves": plots.curves_figure(trainer.history, *_kept(trainer))}
        if rel is not None:
            figs["reliability"] = plots.reliability_figure({"calibrated": rel["calibrated"],
                                                            "uncalibrated": rel["uncalibrated"]}, "Test reliability")
        for tag, fig in figs.items():
            tb.figure(f"figures/{tag}", fig, trainer.epoch)
            if cfg.trainer.figures:
                plots.save(fig, out_dir / "figures" / f"{tag}.png")
            else:
                plots.plt.close(fig)
    tb.pr_curves(posteriors(logits_te.double()), Y_te, names, trainer.epoch)
    tb.hparams(_hparams(cfg), {f"hparam/test_{k}": float(m_test[k]) for k in
                               ("accuracy", "precision", "recall", "auroc", "cross_entropy")}
               | {"hparam/val_accuracy": float(m_val["accuracy"])})
    tb.close()


def _task_figures(cfg, tb, trainer, m_val, m_test, out_dir: Path, task) -> None:
    """A task other than the classifier: the curves figure (no confusion matrix, ROC or PR
    curves: they are the classifier's), the hparams entry with the task's scalar scores."""
    if cfg.trainer.figures or cfg.trainer.tensorboard:
        fig = _curves(trainer.history, task, trainer)
        tb.figure("figures/curves", fig, trainer.epoch)
        if cfg.trainer.figures:
            plots.save(fig, out_dir / "figures" / "curves.png")
        else:
            plots.plt.close(fig)
    metrics = {f"hparam/test_{k}": float(m_test[k]) for k in task.summary_keys if k in m_test}
    tb.hparams(_hparams(cfg), metrics | {f"hparam/val_{task.headline_key}": float(m_val[task.headline_key])})
    tb.close()


def _per_class_auc(fpr, tpr) -> list[float]:
    return [float(torch.trapezoid(t, f)) for f, t in zip(fpr, tpr)]


