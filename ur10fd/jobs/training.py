"""The training job.

:func:`train` builds every stage from the config (trajectory -> faults -> kinematics -> features
-> normalisation -> model), trains, evaluates validation and test once at the end with the best
weights, and writes ``metrics.json``, ``checkpoints/{best,last}.pt``, TensorBoard events and PNG
figures under ``out_dir``.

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
    Scenario,
    absolute_paths,
    as_config,
    build_learner,
    build_scenario,
    sync_fault_knobs,
    upgrade_config,
)
from ur10fd.config.components import build
from ur10fd.config.schema import TrainConfig, to_plain, validate
from ur10fd.io import checkpoint, plots
from ur10fd.io.jsonio import write_json
from ur10fd.io.tensorboard import TensorBoardRun
from ur10fd.jobs.entry import Interrupted, job_signals
from ur10fd.learn.data import (
    DataSet,
    FixedBatches,
    OnTheFlyBatches,
    fit_draw,
    plant_dataset,
    stratified_split,
)
from ur10fd.learn.metrics import posteriors, roc_curves
from ur10fd.learn.normalisation import Scaler, scaler_from_state, scaler_kind
from ur10fd.learn.trainer import Progress, Trainer

log = logging.getLogger("ur10fd.train")

#: Keys a resumed run may change; everything else comes from the checkpoint. (``overwrite`` is
#: about the run folder, not the run: it is the command's, never the checkpoint's.)
RESUME_MUTABLE = ("trainer.", "resume", "overwrite")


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


def train(cfg: DictConfig, out_dir: Path, overrides: Sequence[str] = ()) -> dict:
    """Run one training job; returns the content of ``metrics.json``."""
    stop = job_signals()
    with contextlib.ExitStack() as held:
        job = prepare(cfg, out_dir, overrides, stop=stop, held=held)
        try:
            _fit(job.trainer, job.saver, job.tb)
            if job.trainer.interrupted:
                raise Interrupted(stop.signum)
            return finish(job)
        except Interrupted as exc:
            raise interrupted(job, exc)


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
    ds, (tr, va, te) = _split_data(cfg, sc)
    feats = sc.features
    names = feats.feature_names(sc.robot.dof)
    scaler = scaler_from_state(ckpt["scaler"]) if ckpt else _fit_scaler(cfg, sc, ds, tr, names)
    U = scaler(ds.X).to(dtype)
    learner = build_learner(cfg, sc)  # the model first: its initialisation follows torch.manual_seed(cfg.seed)
    if dtype != torch.float32:
        learner.model.to(dtype)  # in place: the optimiser keeps its parameters
    Y = learner.task.targets(ds.mask)
    source = _batch_source(cfg, sc, scaler, U[tr], Y[tr], learner)
    if stop is not None and held is not None:
        held.enter_context(stop.deferred())
    tb = TensorBoardRun(out_dir / "tensorboard", enabled=cfg.trainer.tensorboard)
    saver = _Checkpoints(cfg, sc, learner, scaler, source, out_dir / "checkpoints")

    def on_epoch(record: dict) -> None:
        tb.epoch(record)
        if record["epoch"] % cfg.trainer.checkpoint_every == 0:
            saver.save("last")

    progress = Progress(cfg.trainer.max_epochs, cfg.trainer.progress, cfg.trainer.log_every)
    trainer = Trainer(learner.model, learner.optimizer, source, U[va], Y[va], cfg.trainer.max_epochs,
                      cfg.trainer.patience, on_epoch=on_epoch, progress=progress, scheduler=learner.scheduler,
                      loss_scale=1.0 / learner.n_outputs if cfg.optim.perf == "element" else 1.0,
                      task=learner.task, should_stop=None if stop is None else stop.requested,
                      select=cfg.trainer.select)
    saver.trainer = trainer
    if ckpt is not None:
        _restore(ckpt, cfg, learner, trainer, source)
    return TrainingJob(cfg, out_dir, ckpt, t0, sc, (tr, va, te), U, Y, learner, source, tb, saver, trainer)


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
    U, Y, (tr, va, te) = job.U, job.Y, job.parts
    learner.model.eval()
    with torch.no_grad():
        logits_va, logits_te = learner.model(U[va]), learner.model(U[te])
    names = learner.task.output_names(sc.robot.dof)
    m_val, m_test = learner.task.scores(logits_va, Y[va]), learner.task.scores(logits_te, Y[te])
    result = {
        "status": "completed", "val": m_val, "test": m_test,
        "per_class_recall": dict(zip(names, m_test["per_class_recall"])),
        "epochs_run": trainer.epoch, "best_epoch": trainer.best_epoch, "stopped_early": trainer.stopped_early,
        "wall_time_s": time.perf_counter() - job.t0,
        "n_train": int(len(tr)), "n_val": int(len(va)), "n_test": int(len(te)),
        "class_names": names, "feature_names": list(saver.static["feature_names"]), "config": saver.plain_cfg,
        "output_dir": str(job.out_dir), "ur10fd_version": __version__,
    }
    _figures_and_tensorboard(cfg, job.tb, trainer, logits_te, Y[te], m_val, m_test, names, job.out_dir)
    result["wall_time_s"] = time.perf_counter() - job.t0
    write_json(job.out_dir / "metrics.json", result)
    return result


def closing_line(result: dict, out_dir: Path) -> str:
    """The one line a finished training job prints."""
    t = result["test"]
    return (f"test accuracy {100 * t['accuracy']:.2f} %, macro AUC {100 * t['auroc']:.2f} %, "
            f"cross-entropy {t['cross_entropy']:.4f} ({result['epochs_run']} epochs, best {result['best_epoch']}, "
            f"{result['wall_time_s']:.1f} s) -> {out_dir}")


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
                "config_unresolved": self.source_cfg, "scaler": self.scaler.state_dict(), **self.static}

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
            saver.save("last")
        else:
            log.warning("interrupted inside epoch %d: %s keeps the last checkpoint written", trainer.epoch + 1,
                        saver.dir / "last.pt")
        tb.close()
        raise
    saver.save("last")
    trainer.restore_best()
    saver.save("best")


def _figures_and_tensorboard(cfg, tb, trainer, logits_te, Y_te, m_val, m_test, names, out_dir: Path) -> None:
    if cfg.trainer.figures or cfg.trainer.tensorboard:
        fpr, tpr = roc_curves(logits_te, Y_te)
        figs = {"confusion_matrix": plots.confusion_figure(m_test["confusion_matrix"], names, "Test confusion matrix"),
                "roc": plots.roc_figure(fpr, tpr, names, _per_class_auc(fpr, tpr), "Test one-vs-rest ROC"),
                "curves": plots.curves_figure(trainer.history)}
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


def _per_class_auc(fpr, tpr) -> list[float]:
    return [float(torch.trapezoid(t, f)) for f, t in zip(fpr, tpr)]


