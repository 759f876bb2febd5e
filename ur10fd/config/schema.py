"""The configuration schemas: one scenario node shared by every entry point, and what each adds.

``ScenarioConfig`` is the scenario (the study's knobs ``freq``, ``fault_deg``,
``disturbance.*``, ``onset_s``, ``seed``, and the component groups ``robot``, ``trajectory``,
``fault``, ``measurement``, ``features``); :class:`TrainConfig`, :class:`EvalConfig`,
:class:`ExportConfig` and ``ur10fd.config.monitor.MonitorConfig`` extend it. The group nodes are
typed by their option's schema (:mod:`ur10fd.config.components`), so a typo'd key or a wrong type
is refused at composition. :func:`validate` adds the range checks of the keys that are not a
component's (this module's :data:`CHECKS`, their one home) and builds every component once, so a
bad component value is refused by the component itself, all before any work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from omegaconf import MISSING, DictConfig, OmegaConf


@dataclass
class DisturbanceConfig:
    amplitude_deg: float = 0.0  # A of A sin(2 pi f t) on the faulty joint, deg
    freq_hz: float = 1.0  # f, Hz


@dataclass
class ScenarioConfig:
    """What is simulated: the arm, its motion, the fault, the measurement, the sampling clock, and
    the features a diagnoser computes from it. The top-level knobs feed the default fault
    (``fault/offset.yaml`` interpolates them)."""

    freq: float = 200.0  # sampling rate, Hz (the study: 50, 200, 800)
    fault_deg: float = 0.5  # constant offset on the faulty joint, deg (the study: 0.1, 0.5, 1)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    onset_s: float = 0.0  # the fault acts from this time on, s
    seed: int = 0  # initialisation, split, batch order, measurement noise
    memory_budget_gb: Optional[float] = None  # a job needing more memory is refused before it starts (null: half the machine's)
    # evaluate / monitor: a commissioning.yaml (python -m ur10fd.commission): the arm is the commissioned one (its
    # kinematics replace robot's), a tracker's file (recording.pose_log) is mapped by its registration, marker and clock
    commissioning: Optional[str] = None
    robot: Any = MISSING
    trajectory: Any = MISSING
    fault: Any = MISSING
    measurement: Any = MISSING
    features: Any = MISSING


@dataclass
class DataConfig:
    source: str = "fixed"  # fixed: the study's data set; on_the_fly: fresh samples every batch
    train_fraction: float = 0.70
    val_fraction: float = 0.15
    batch_size: Optional[int] = 256  # null: full batch
    n_batches: Optional[int] = None  # fixed source: cut each epoch into this many batches (overrides batch_size)
    batches_per_epoch: int = 20  # on_the_fly only
    fresh_motions: bool = False  # on_the_fly with trajectory=random: a new motion per chunk (validation / test: the configured one)
    # The sequence models only (model=gru, tcn, window_mlp; a per-sample model refuses them): causal windows of motions
    window: Optional[int] = None  # samples per training window (T); required by a sequence model
    stride: Optional[int] = None  # fixed: samples between window starts in a motion (null: window // 2, at least 1)
    warmup: int = 0  # the first warmup samples of every training window are left out of the loss
    n_motions: Optional[int] = None  # trajectory=random: random motions, each run once per class (null: 20; 10 for fault=multi); one-motion kinds: time blocks (null: 20)
    windows_per_call: int = 1  # on_the_fly: windows sharing one plant call (must divide batch_size; 1: each window its own)
    onset_prob: float = 0.0  # the chance a faulty motion's (window's) fault starts at a random sample instead of its start


@dataclass
class TrainerConfig:
    max_epochs: int = 2000
    patience: int = 200  # epochs without a validation-loss improvement before stopping
    select: str = "best"  # best: restore the best-validation weights at the end; last: keep the final ones (best.pt holds them)
    progress: str = "auto"  # auto | bar | log | none
    log_every: int = 50  # epochs between log lines when output is not a terminal
    threads: int = 1  # torch intra-op threads; 0 leaves torch's default
    checkpoint_every: int = 100  # epochs between writes of checkpoints/last.pt (and at the end)
    figures: bool = True
    tensorboard: bool = True
    dtype: str = "float32"  # float32 | float64: the model's and the inputs' dtype (float64 for equivalence checks)


@dataclass
class TrainConfig(ScenarioConfig):
    task: Any = MISSING
    model: Any = MISSING
    optim: Any = MISSING
    scaler: Any = MISSING  # scaler/: minmax (the study's, default) | zscore; fitted on the train split
    data: DataConfig = field(default_factory=DataConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    resume: Optional[str] = None  # path to a last.pt to continue
    overwrite: bool = False  # run into a folder that holds an earlier run (it is moved aside whole, never mixed)
    tag: str = ""  # a free label (the protocol's name in experiments/), carried into metrics.json
    # the posteriors' calibration fitted on the validation split at the end (not robot.calibration, the arm's
    # kinematic one): null: temperature for task=fault_class, none otherwise | temperature | vector | none
    posterior_calibration: Optional[str] = None


@dataclass
class AlarmDecision:
    """The ``decision`` group's rule (``decision=kofn``, the default, or ``decision=cusum``) and the
    CUSUM's keys: its threshold fitted for ``false_alarms_per_hour`` on ``healthy_hours`` of
    simulated healthy motion of the model's own scenario, or ``threshold`` nats. The monitor's
    node (``ur10fd.config.monitor.DecisionConfig``) adds the k-of-n rule's and the per-joint keys;
    evaluate's is this one (``decision=cusum`` adds metrics.json's ``change``)."""

    name: str = "kofn"  # kofn | cusum
    false_alarms_per_hour: float = 0.125  # cusum: the operator's rate (0.125: one false alarm in 8 hours of motion)
    threshold: Optional[float] = None  # cusum: a fixed threshold (nats); null: fitted from the rate
    reset_after_alarm: bool = False  # cusum: false: the first alarm latches; true: restart after each (count every false alarm)
    healthy_hours: float = 1.0  # cusum: simulated healthy motion the threshold is fitted on (the model's scenario)


@dataclass
class EvalConfig(ScenarioConfig):
    """``python -m ur10fd.evaluate``: the scenario keys the user sets are applied to the
    checkpoint's own training scenario (the study's defaults for its exported network); the rest
    of the scenario stays the checkpoint's."""

    checkpoint: str = "???"  # a shipped model's name (study, workspace), a baseline (bayes, ls), a ur10fd checkpoint (.pt) or an exported .json
    which: str = "best"  # best | last weights of a ur10fd checkpoint
    split: str = "all"  # all: the whole scenario data set (the study's Table VI); test: the training split's test part
    test_set: Optional[str] = None  # null: the scenario's trajectory; heldout_random | study_path | shifted_study (ur10fd.sim.testsets)
    test_motions: int = 10  # motions in test_set (heldout_random, shifted_study)
    test_seed: int = 0  # which motions of the set (0..9999)
    window: int = 1  # samples a decision sees: the causal window k-window+1..k of one motion; scored where it is full
    baseline: BaselineOptions = field(default_factory=lambda: BaselineOptions())  # checkpoint=bayes / ls options
    decision: AlarmDecision = field(default_factory=AlarmDecision)  # decision=cusum: alarms at a chosen false-alarm rate (metrics.json change)
    figures: bool = True
    tensorboard: bool = False  # the figures (reliability diagram, confusion matrix, ROC) also as TensorBoard images in tensorboard/
    overwrite: bool = False  # run into a folder that holds an earlier run (it is moved aside whole, never mixed)


@dataclass
class BaselineOptions:
    """``baseline.*`` of an evaluation of ``checkpoint=bayes`` / ``ls``: the options the scenario
    does not set (it sets the noise, the window and the fault size); null: the baseline's default
    (ur10fd.learn.baselines.Bayes / LeastSquares)."""

    task: Optional[str] = None  # the task a baseline's answers are scored as: fault_class (default) | fault_multilabel | fault_size | fault_heads
    joints: Optional[str] = None  # ls: one (one faulty joint at most) | all (every joint's offset fitted together)
    gauss_newton_iters: Optional[int] = None  # ls: Gauss-Newton refinements with the true kinematics (0..)
    threshold_deg: Optional[float] = None  # ls: |offset| from which a joint is called faulty (default: half the fault size)
    offset_prior_deg: Optional[float] = None  # ls joints=all: the per-joint Gaussian prior's sigma, deg
    max_faulty: Optional[int] = None  # bayes: the most faulty joints a hypothesis holds (1: the study's classes)
    no_fault_prior: Optional[float] = None  # bayes: the prior probability of no fault (default uniform)


@dataclass
class ExportConfig:
    checkpoint: Optional[str] = None  # required: a shipped model's name, a ur10fd checkpoint (.pt) or an exported .json
    out_dir: Optional[str] = None  # null: Hydra's run directory
    opset: int = 17
    check: bool = True  # compare the files' outputs with the checkpoint's (onnxruntime for ONNX)
    overwrite: bool = False  # run into a folder that holds an earlier run (it is moved aside whole, never mixed)


def epochs_for_rate(base_epochs, base_hz, hz) -> int:
    """``base_epochs * sqrt(base_hz / hz)``, rounded: fewer epochs where an epoch holds more samples
    (a YAML resolver: ``${ur10fd_epochs_for_rate:1500,50,${freq}}``)."""
    return max(1, int(round(float(base_epochs) * math.sqrt(float(base_hz) / float(hz)))))


def register_schema() -> None:
    """Store every schema (entry points and component options) in Hydra's ConfigStore."""
    from hydra.core.config_store import ConfigStore

    from ur10fd.config.commission import CommissionConfig
    from ur10fd.config.components import register_components
    from ur10fd.config.monitor import MonitorConfig

    if not OmegaConf.has_resolver("ur10fd_epochs_for_rate"):
        OmegaConf.register_new_resolver("ur10fd_epochs_for_rate", epochs_for_rate)
    cs = ConfigStore.instance()
    cs.store(name="train_schema", node=TrainConfig)
    cs.store(name="eval_schema", node=EvalConfig)
    cs.store(name="monitor_schema", node=MonitorConfig)
    cs.store(name="export_schema", node=ExportConfig)
    cs.store(name="commission_schema", node=CommissionConfig)
    register_components()


# --------------------------------------------------------------------------------------------
# Range checks of the keys that are no component's (a component checks its own fields)
# --------------------------------------------------------------------------------------------
def _gt0(v): return v is not None and math.isfinite(v) and v > 0
def _ge0(v): return v is not None and math.isfinite(v) and v >= 0
def _finite(v): return v is not None and math.isfinite(v)
def _frac(v): return v is not None and 0 < v < 1


def _readable_file(v) -> bool:
    import os
    from pathlib import Path

    return isinstance(v, str) and Path(v).is_file() and os.access(v, os.R_OK)


def _one_of(*allowed) -> tuple[Callable[[Any], bool], str]:
    return (lambda v: v in allowed), "one of " + ", ".join(allowed)


CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "freq": (_gt0, "a sampling rate > 0 Hz"),
    "fault_deg": (lambda v: _finite(v) and abs(v) <= 90, "an offset in deg, |fault_deg| <= 90 (either sign)"),
    "disturbance.amplitude_deg": (_ge0, "an amplitude >= 0 deg"),
    "disturbance.freq_hz": (_ge0, "a frequency >= 0 Hz"),
    "onset_s": (_ge0, "a time >= 0 s"),
    "seed": (lambda v: 0 <= v < 2 ** 63, "an integer in [0, 2^63)"),
    "memory_budget_gb": (_gt0, "null (half the machine's memory) or a size > 0 GB"),
    "robot.calibration": (_readable_file, "null (the nominal model) or a readable file: a UR arm's kinematics: YAML "
                                          "(ur_calibration's), for robot.urdf a shipped UR arm"),
    "commissioning": (_readable_file, "null (no commissioning) or a readable commissioning.yaml (python -m "
                                      "ur10fd.commission writes one)"),
    "optim.schedule": _one_of("none", "cosine"),
    "optim.perf": _one_of("sample", "element"),
    "optim.min_lr_ratio": (lambda v: 0 < v <= 1, "a ratio in (0, 1]"),
    "data.source": _one_of("fixed", "on_the_fly"),
    "data.train_fraction": (_frac, "a fraction in (0, 1)"),
    "data.val_fraction": (_frac, "a fraction in (0, 1)"),
    "data.batch_size": (lambda v: 1 <= v <= 2 ** 20, "null (full batch) or an integer in 1..2^20"),
    "data.batches_per_epoch": (lambda v: 1 <= v <= 10 ** 6, "an integer in 1..10^6"),
    "data.n_batches": (lambda v: 1 <= v <= 10 ** 6, "null or an integer in 1..10^6"),
    "data.window": (lambda v: 1 <= v <= 100_000, "null (a per-sample model) or an integer in 1..100000 (samples)"),
    "data.stride": (lambda v: 1 <= v <= 100_000, "null (window // 2) or an integer in 1..100000 (samples)"),
    "data.warmup": (lambda v: 0 <= v <= 100_000, "an integer in 0..100000 (samples), < data.window"),
    "data.n_motions": (lambda v: 1 <= v <= 10 ** 6, "null or an integer in 1..10^6"),
    "data.windows_per_call": (lambda v: 1 <= v <= 2 ** 20, "an integer in 1..2^20 dividing data.batch_size"),
    "data.onset_prob": (lambda v: 0 <= v <= 1, "a probability in [0, 1]"),
    "trainer.max_epochs": (lambda v: 1 <= v <= 10 ** 9, "an integer in 1..10^9"),
    "trainer.patience": (lambda v: 1 <= v <= 10 ** 9, "an integer in 1..10^9"),
    "trainer.progress": _one_of("auto", "bar", "log", "none"),
    "trainer.select": _one_of("best", "last"),
    "trainer.dtype": _one_of("float32", "float64"),
    "trainer.log_every": (lambda v: v >= 1, "an integer >= 1"),
    "trainer.threads": (lambda v: 0 <= v <= 1024, "an integer in 0..1024 (0: torch's default)"),
    "trainer.checkpoint_every": (lambda v: v >= 1, "an integer >= 1"),
    "posterior_calibration": _one_of("temperature", "vector", "none"),  # null: by task (ur10fd.learn.posterior_calibration)
    "split": _one_of("all", "test"),
    "which": _one_of("best", "last"),
    "opset": (lambda v: 9 <= v <= 21, "an ONNX opset in 9..21"),
}


def check_value(key: str, value: Any) -> None:
    """Raise ``ValueError("key=value is not allowed: must be ...")`` if ``value`` is out of range
    for ``key``. ``None`` passes (an optional key left unset)."""
    if key not in CHECKS or value is None:
        return
    ok, allowed = CHECKS[key]
    try:
        good = bool(ok(value))
    except TypeError:
        good = False
    if not good:
        raise ValueError(f"{key}={value!r} is not allowed: must be {allowed}")


def check_keys(cfg: DictConfig) -> None:
    """Every :data:`CHECKS` key the config has."""
    for key in CHECKS:
        check_value(key, OmegaConf.select(cfg, key, default=None))


def validate(cfg: DictConfig | dict) -> None:
    """Every check of a composed training config, and one build of every component (robot,
    trajectory, fault, measurement, features, task, model, optimiser, schedule, scaler); the first
    problem raises a one-line ``ValueError`` naming the key."""
    from ur10fd.config.build import build_learner, build_scenario, check_memory, data_plan
    from ur10fd.config.components import build
    from ur10fd.learn.posterior_calibration import resolve_kind

    c = OmegaConf.create(cfg) if isinstance(cfg, dict) else cfg
    check_keys(c)
    task = c.get("task")
    resolve_kind(c.get("posterior_calibration"), task.get("name", "fault_class") if isinstance(task, DictConfig) else
                 str(task or "fault_class"))  # a calibration the task cannot have: one line, before any work
    if c.data.train_fraction + c.data.val_fraction >= 1:
        raise ValueError(f"data.train_fraction + data.val_fraction = {c.data.train_fraction + c.data.val_fraction} "
                         "is not allowed: must leave a test split (< 1)")
    if c.resume is not None:
        from pathlib import Path

        if not Path(c.resume).is_file():
            raise ValueError(f"resume={c.resume!r} is not allowed: must be an existing checkpoint file (…/checkpoints/last.pt)")
        return  # the run continues with its checkpoint's config, checked when it is loaded
    if c.get("commissioning"):
        raise ValueError(f"commissioning={c.commissioning!r} is not allowed for training: a model trained on the nominal "
                         "arm serves a commissioned one (give commissioning= to evaluate or monitor); to train on an "
                         "arm's own kinematics give robot.calibration=")
    sc = build_scenario(c)
    if c.data.fresh_motions and (c.data.source != "on_the_fly" or not hasattr(sc.trajectory, "resample")):
        raise ValueError("data.fresh_motions=true is not allowed here: it needs data.source=on_the_fly and a trajectory "
                         "kind that makes new motions (trajectory=random)")
    if sc.fault.is_null:
        what = f"fault_deg={c.fault_deg}" if c.fault.name == "offset" else f"fault={c.fault.name} ({sc.fault.describe()})"
        raise ValueError(f"{what} is not allowed for training: the fault never moves a joint, so every fault class "
                         "is the healthy motion; give the fault a nonzero size")
    plan = data_plan(c, sc)
    check_memory(c, sc, plan.n_runs, "the data set")
    build_learner(c, sc)
    build("scaler", c.scaler)


def to_plain(cfg: DictConfig) -> dict:
    """The resolved config as plain Python containers (for checkpoints and metrics.json)."""
    return OmegaConf.to_container(cfg, resolve=True)
