"""The training configuration: a structured schema (so Hydra rejects a typo'd key or a wrong type
before any work) and :func:`validate`, the range checks that stop a job with one line naming the
key and what is allowed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, List, Optional

from omegaconf import DictConfig, OmegaConf

from ur10fd.sim.trajectory import SEED_DURATION_S, SEED_END_DEG, SEED_START_DEG


@dataclass
class DisturbanceConfig:
    amplitude_deg: float = 0.0  # A of A sin(2 pi f t) on the faulty joint
    freq_hz: float = 1.0  # f


@dataclass
class TrajectoryConfig:
    kind: str = "linear"
    start_deg: List[float] = field(default_factory=lambda: list(SEED_START_DEG))
    end_deg: List[float] = field(default_factory=lambda: list(SEED_END_DEG))
    duration_s: float = SEED_DURATION_S


@dataclass
class DataConfig:
    source: str = "fixed"  # fixed: the study's data set; on_the_fly: fresh samples every batch
    train_fraction: float = 0.70
    val_fraction: float = 0.15
    batch_size: Optional[int] = 256  # null: full batch
    n_batches: Optional[int] = None  # fixed source: cut each epoch into this many batches (overrides batch_size)
    batches_per_epoch: int = 20  # on_the_fly only


@dataclass
class ModelConfig:
    name: str = "bpnn"
    hidden: List[int] = field(default_factory=lambda: [13, 13])
    activation: str = "tanh"
    input_map: bool = True  # MATLAB's internal [0, 1] -> [-1, 1] input mapping
    dropout: float = 0.0
    init: str = "torch"  # torch | nguyen_widrow (MATLAB's initnw)


@dataclass
class OptimConfig:
    name: str = "adam"
    lr: float = 0.01
    weight_decay: float = 0.0
    momentum: float = 0.9  # traingdx: mc
    lr_inc: float = 1.05  # traingdx
    lr_dec: float = 0.7  # traingdx
    max_perf_inc: float = 1.04  # traingdx: a step that raises the loss by more is undone
    full_batch: bool = False  # MATLAB trainers use the whole train split every epoch
    schedule: str = "none"  # none | cosine (anneal lr to lr * min_lr_ratio over trainer.max_epochs)
    min_lr_ratio: float = 0.01
    perf: str = "sample"  # loss normalisation: sample (mean over samples) | element (MATLAB: / classes too)


@dataclass
class TrainerConfig:
    max_epochs: int = 500
    patience: int = 50  # epochs without a validation-loss improvement before stopping
    progress: str = "auto"  # auto | bar | log | none
    log_every: int = 50  # epochs between log lines when output is not a terminal
    threads: int = 1  # torch intra-op threads; 0 leaves torch's default
    checkpoint_every: int = 100  # epochs between writes of checkpoints/last.pt (and at the end)
    figures: bool = True
    tensorboard: bool = True


@dataclass
class TrainConfig:
    freq: float = 200.0  # sampling rate, Hz
    fault_deg: float = 0.5  # constant offset on the faulty joint, deg
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    seed: int = 0
    features: str = "pose_rpy"
    task: str = "fault_class"  # what the model is asked (registry ur10fd.learn.tasks.TASKS)
    urdf: Optional[str] = None  # null: the repository's UR10
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    data: DataConfig = field(default_factory=DataConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    resume: Optional[str] = None  # path to a last.pt to continue
    tag: str = ""  # a free label (the protocol's name in experiments/), carried into metrics.json


@dataclass
class EvalDisturbanceConfig:
    amplitude_deg: Optional[float] = None
    freq_hz: Optional[float] = None


@dataclass
class EvalTrajectoryConfig:
    kind: Optional[str] = None
    start_deg: Optional[List[float]] = None
    end_deg: Optional[List[float]] = None
    duration_s: Optional[float] = None


@dataclass
class EvalConfig:
    """``python -m ur10fd.evaluate``: every scenario key left null takes the checkpoint's own
    training value (the study's 200 Hz / 0.5 deg path for its exported network)."""

    checkpoint: str = "???"  # a ur10fd checkpoint (.pt) or the study's exported network (.json)
    which: str = "best"  # best | last weights of a ur10fd checkpoint
    freq: Optional[float] = None
    fault_deg: Optional[float] = None
    disturbance: EvalDisturbanceConfig = field(default_factory=EvalDisturbanceConfig)
    trajectory: EvalTrajectoryConfig = field(default_factory=EvalTrajectoryConfig)
    features: Optional[str] = None
    urdf: Optional[str] = None
    split: str = "all"  # all: the whole scenario data set (the study's Table VI); test: the training split's test part
    seed: Optional[int] = None  # split seed for split=test (null: the checkpoint's)
    figures: bool = True


def epochs_for_rate(base_epochs, base_hz, hz) -> int:
    """``base_epochs * sqrt(base_hz / hz)``, rounded: fewer epochs where an epoch holds more samples
    (a YAML resolver: ``${ur10fd_epochs_for_rate:1500,50,${freq}}``)."""
    return max(1, int(round(float(base_epochs) * math.sqrt(float(base_hz) / float(hz)))))


def register_schema() -> None:
    from hydra.core.config_store import ConfigStore

    if not OmegaConf.has_resolver("ur10fd_epochs_for_rate"):
        OmegaConf.register_new_resolver("ur10fd_epochs_for_rate", epochs_for_rate)

    cs = ConfigStore.instance()
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(name="eval_schema", node=EvalConfig)


# --------------------------------------------------------------------------------------------
# Range checks, key by key (also used to check every value of a sweep before its first job)
# --------------------------------------------------------------------------------------------
def _gt0(v): return v is not None and math.isfinite(v) and v > 0
def _ge0(v): return v is not None and math.isfinite(v) and v >= 0
def _frac(v): return v is not None and 0 < v < 1


def _registry_check(module: str, attr: str) -> Callable[[Any], bool]:
    def check(v):
        import importlib

        return v in getattr(importlib.import_module(module), attr)

    return check


def _allowed(module: str, attr: str) -> str:
    import importlib

    return "one of " + ", ".join(getattr(importlib.import_module(module), attr).names())


CHECKS: dict[str, tuple[Callable[[Any], bool], Any]] = {
    "freq": (_gt0, "a sampling rate > 0 Hz"),
    "fault_deg": (_ge0, "an offset >= 0 deg"),
    "disturbance.amplitude_deg": (_ge0, "an amplitude >= 0 deg"),
    "disturbance.freq_hz": (_ge0, "a frequency >= 0 Hz"),
    "trajectory.duration_s": (_gt0, "a duration > 0 s"),
    "trajectory.kind": (_registry_check("ur10fd.sim.trajectory", "TRAJECTORIES"), lambda: _allowed("ur10fd.sim.trajectory", "TRAJECTORIES")),
    "features": (_registry_check("ur10fd.learn.features", "FEATURES"), lambda: _allowed("ur10fd.learn.features", "FEATURES")),
    "task": (_registry_check("ur10fd.learn.tasks", "TASKS"), lambda: _allowed("ur10fd.learn.tasks", "TASKS")),
    "model.name": (_registry_check("ur10fd.learn.models", "MODELS"), lambda: _allowed("ur10fd.learn.models", "MODELS")),
    "model.activation": (lambda v: v in ("tanh", "sigmoid", "relu", "gelu", "silu"), "one of tanh, sigmoid, relu, gelu, silu"),
    "model.dropout": (lambda v: 0 <= v < 1, "a probability in [0, 1)"),
    "optim.name": (_registry_check("ur10fd.learn.optim", "OPTIMIZERS"), lambda: _allowed("ur10fd.learn.optim", "OPTIMIZERS")),
    "model.init": (lambda v: v in ("torch", "nguyen_widrow"), "one of torch, nguyen_widrow"),
    "optim.perf": (lambda v: v in ("sample", "element"), "one of sample, element"),
    "optim.schedule": (lambda v: v in ("none", "cosine"), "one of none, cosine"),
    "optim.min_lr_ratio": (lambda v: 0 < v <= 1, "a ratio in (0, 1]"),
    "optim.lr": (_gt0, "a learning rate > 0"),
    "optim.weight_decay": (_ge0, "a weight decay >= 0"),
    "optim.momentum": (lambda v: 0 <= v < 1, "a momentum in [0, 1)"),
    "data.source": (lambda v: v in ("fixed", "on_the_fly"), "one of fixed, on_the_fly"),
    "data.train_fraction": (_frac, "a fraction in (0, 1)"),
    "data.val_fraction": (_frac, "a fraction in (0, 1)"),
    "data.batch_size": (lambda v: v >= 1, "null (full batch) or an integer >= 1"),
    "data.batches_per_epoch": (lambda v: v >= 1, "an integer >= 1"),
    "data.n_batches": (lambda v: v >= 1, "null or an integer >= 1"),
    "trainer.max_epochs": (lambda v: v >= 1, "an integer >= 1"),
    "trainer.patience": (lambda v: v >= 1, "an integer >= 1"),
    "trainer.progress": (lambda v: v in ("auto", "bar", "log", "none"), "one of auto, bar, log, none"),
    "trainer.log_every": (lambda v: v >= 1, "an integer >= 1"),
    "trainer.threads": (lambda v: v >= 0, "an integer >= 0 (0: torch's default)"),
    "trainer.checkpoint_every": (lambda v: v >= 1, "an integer >= 1"),
}


CHECKS.update({
    "split": (lambda v: v in ("all", "test"), "one of all, test"),
    "which": (lambda v: v in ("best", "last"), "one of best, last"),
})


def check_value(key: str, value: Any) -> None:
    """Raise ``ValueError("key=value: must be ...")`` if ``value`` is out of range for ``key``.
    ``None`` passes (an evaluation key left to the checkpoint's value)."""
    if key not in CHECKS or value is None:
        return
    ok, allowed = CHECKS[key]
    try:
        good = bool(ok(value))
    except TypeError:
        good = False
    if not good:
        allowed = allowed() if callable(allowed) else allowed
        raise ValueError(f"{key}={value!r} is not allowed: must be {allowed}")


def validate(cfg: DictConfig | dict) -> None:
    """Every range check on a composed config; the first failure raises a one-line ValueError."""
    c = OmegaConf.create(cfg) if isinstance(cfg, dict) else cfg
    for key in CHECKS:
        check_value(key, OmegaConf.select(c, key))
    if c.data.train_fraction + c.data.val_fraction >= 1:
        raise ValueError(
            f"data.train_fraction + data.val_fraction = {c.data.train_fraction + c.data.val_fraction} "
            "is not allowed: must leave a test split (< 1)"
        )
    if len(c.trajectory.start_deg) != len(c.trajectory.end_deg):
        raise ValueError("trajectory.start_deg and trajectory.end_deg must have the same length")
    if c.resume is not None:
        from pathlib import Path

        if not Path(c.resume).is_file():
            raise ValueError(f"resume={c.resume!r} is not allowed: must be an existing checkpoint file (…/checkpoints/last.pt)")


def to_plain(cfg: DictConfig) -> dict:
    """The resolved config as plain Python containers (for checkpoints and metrics.json)."""
    return OmegaConf.to_container(cfg, resolve=True)
