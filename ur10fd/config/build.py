"""From a composed config to the objects it names. Every job builds its scenario and its learner
here, so train, evaluate, monitor and export read the same keys the same way."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import torch
from omegaconf import DictConfig, OmegaConf

from ur10fd import _checks
from ur10fd.config.components import build, node_fields
from ur10fd.io.checkpoint import feature_name
from ur10fd.learn.features import FeatureKind
from ur10fd.learn.tasks import Task
from ur10fd.sim.faults import Fault
from ur10fd.sim.kinematics import Robot, load_robot
from ur10fd.sim.measurement import Measurement
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import Trajectory


@dataclass
class Scenario:
    """What a config's scenario describes: the arm and its motion, the fault, the measurement, the
    sampling rate (``sample_hz``), the features a diagnoser computes, and the plant that runs them."""

    robot: Robot
    trajectory: Trajectory
    fault: Fault
    measurement: Measurement
    features: FeatureKind
    sample_hz: float
    #: the config's ``commissioning`` file read (:class:`ur10fd.io.commissioning.CommissioningFile`);
    #: ``robot`` is then its commissioned arm
    commissioning: Any = None

    def plant(self, pose_dtype: torch.dtype = torch.float64) -> Plant:
        return Plant(self.robot, self.fault, self.measurement, pose_dtype)


@functools.lru_cache(maxsize=16)
def _robot(urdf: Optional[str], root_link: Optional[str], tip_link: Optional[str],
           calibration: Optional[str] = None, stamp: Optional[tuple] = None) -> Robot:
    return load_robot(urdf, root_link=root_link, tip_link=tip_link, calibration=calibration)


def build_robot(node: DictConfig | dict) -> Robot:
    """The ``robot`` node's arm (parsed once per process and node; a calibration file again when it changed)."""
    from ur10fd.sim.calibration import CalibrationError, file_stamp

    calibration = node.get("calibration")
    try:
        return _robot(node["urdf"], node.get("root_link"), node.get("tip_link"), calibration, file_stamp(calibration))
    except CalibrationError as exc:
        raise ValueError(f"robot.calibration={calibration!r}: {exc.reason}") from None
    except ValueError as exc:
        raise ValueError(f"robot.urdf={node['urdf']!r}: {exc}") from None


def build_commissioning(cfg: DictConfig):
    """The config's ``commissioning`` file read and checked against its ``robot`` (None without one):
    the same UR model, and with ``robot.calibration`` a calibration the commissioning started from
    (or made); one line otherwise."""
    path = cfg.get("commissioning")
    if not path:
        return None
    from ur10fd.io.commissioning import CommissioningFileError, check_commissioning_robot, load_commissioning

    try:
        cf = load_commissioning(path)
        robot = build_robot(cfg.robot)
        check_commissioning_robot(cf, robot if cfg.robot.get("calibration") else robot.name)
    except CommissioningFileError as exc:
        raise ValueError(f"commissioning={path!r}: {exc.reason}") from None
    return cf


def build_arm(cfg: DictConfig, cf=None) -> Robot:
    """The arm a config describes: ``robot`` (with its ``robot.calibration``), or the commissioned
    arm of its ``commissioning`` file (``cf``, read by :func:`build_commissioning`)."""
    if cf is None:
        return build_robot(cfg.robot)
    return _commissioned(str(Path(cf.source).resolve()), cf.kinematics_hash, cf)


def _commissioned(path: str, kinematics_hash: str, cf) -> Robot:
    key = (path, kinematics_hash)
    if key not in _COMMISSIONED:
        _COMMISSIONED.clear()  # one commissioned arm at a time: a process rarely serves two
        _COMMISSIONED[key] = cf.commissioned_robot()
    return _COMMISSIONED[key]


_COMMISSIONED: dict = {}


def build_scenario(cfg: DictConfig, own_motion: bool = True) -> Scenario:
    """The scenario of a config (``robot`` or its ``commissioning``'s arm, ``trajectory``,
    ``fault``, ``measurement``, ``features``, ``freq``)."""
    cf = build_commissioning(cfg)
    robot = build_arm(cfg, cf)
    traj = build("trajectory", cfg.trajectory, robot=robot)
    if traj.dof != robot.dof:
        raise ValueError(f"trajectory has {traj.dof} joints but robot {cfg.robot.urdf!r} has {robot.dof}: give "
                         f"trajectory.start_deg and end_deg {robot.dof} values each, or a motion made for the arm "
                         "with features that work across motions (trajectory=random features=residual)")
    measurement = build("measurement", cfg.measurement)
    if cf is not None and (getattr(measurement, "true_arm_seed", None) is not None
                           or getattr(measurement, "true_calibration", None)):
        raise ValueError(f"commissioning={cfg.commissioning} with measurement.true_arm_seed / true_calibration is not "
                         "allowed: a commissioned arm is its tracker's view of the arm (the registration and marker "
                         "absorb what a run cannot identify), not the arm in its base frame; simulate the tracker's "
                         "files (ur10fd.io.tracker.simulate_streams) and give them with log= recording.pose_log= "
                         "commissioning= (experiments/commissioning.py does)")
    sc = Scenario(robot, traj, build("fault", cfg.fault), measurement,
                  build("features", cfg.features), float(cfg.freq), cf)
    check_meaningful(sc, cfg, own_motion)
    return sc


def check_meaningful(sc: Scenario, cfg: Optional[DictConfig] = None, own_motion: bool = True) -> None:
    """Refuse a scenario whose numbers cannot mean what they say: a disturbance at or above the
    Nyquist rate of the sampling clock (the top of a fault's frequency range), a fault that starts
    after the motion has ended, a true arm the robot cannot have (``measurement.true_origin_mm``),
    and (with its config) a knob set to a value that cannot reach the fault. ``own_motion`` False:
    the scenario is run on other motions (an evaluation's ``test_set``, each checked against the
    onset itself), so its own trajectory's end does not bound the onset."""
    nyquist = sc.sample_hz / 2
    if sc.fault.highest_hz >= nyquist:
        if getattr(sc.fault, "kind", "offset") == "offset":
            what = f"disturbance.freq_hz={sc.fault.highest_hz:g} is not allowed at freq={sc.sample_hz:g}: must be"
        else:  # a range of frequencies: its top
            hz = getattr(sc.fault, "disturbance_hz", sc.fault.highest_hz)
            what = (f"fault.disturbance_hz={list(hz) if isinstance(hz, tuple) else hz} is not allowed at "
                    f"freq={sc.sample_hz:g}: its top {sc.fault.highest_hz:g} Hz must be")
        raise ValueError(f"{what} below the Nyquist rate freq / 2 = {nyquist:g} Hz (raise freq or lower the frequency)")
    if own_motion and not sc.fault.onset_s < sc.trajectory.duration_s:
        raise ValueError(f"onset_s={sc.fault.onset_s:g} is not allowed: must be inside the scenario, "
                         f"0 <= onset_s < trajectory.duration_s = {sc.trajectory.duration_s:g} s")
    try:
        sc.measurement.true_robot(sc.robot)
    except ValueError as exc:
        raise ValueError(f"measurement.{exc}") from None
    if cfg is not None:
        check_fault_knobs(cfg)


#: Bytes a sample costs while a data set is built (commanded and true joints, the pose, the
#: kinematics' working columns, raw and scaled features), a generous bound.
_BYTES_PER_ROW = 1024


def memory_budget_bytes(cfg) -> float:
    """The configured ``memory_budget_gb`` in bytes; null: half the machine's memory
    (:func:`ur10fd._checks.memory_budget_bytes`)."""
    gb = cfg.get("memory_budget_gb")
    if gb is not None:
        return float(gb) * 2 ** 30
    return _checks.memory_budget_bytes()


def check_memory(cfg, sc: Scenario, classes: int, what: str, extra_bytes: float = 0.0) -> None:
    """Refuse, before allocating, a job whose data would not fit the memory budget: ``classes``
    copies of the trajectory sampled at ``freq`` (plus ``extra_bytes``, e.g. a model's)."""
    rows = classes * float(sc.trajectory.duration_s) * float(sc.sample_hz)  # a float: no overflow for 1e308 Hz
    need = rows * _BYTES_PER_ROW + extra_bytes
    budget = memory_budget_bytes(cfg)
    if need > budget:
        raise ValueError(f"freq={sc.sample_hz:g} x trajectory.duration_s={sc.trajectory.duration_s:g} gives {rows:.3g} "
                         f"samples for {what} (about {need / 2 ** 30:.3g} GB) over the memory budget "
                         f"memory_budget_gb={budget / 2 ** 30:.3g}: lower freq or trajectory.duration_s, or raise "
                         "memory_budget_gb")



# --------------------------------------------------------------------------------------------
# What data a training job serves its model (per-sample rows or causal windows of motions)
# --------------------------------------------------------------------------------------------
#: ``data.*`` keys of the sequence models only, and their defaults (a per-sample model refuses them).
WINDOW_KEYS = {"window": None, "stride": None, "warmup": 0, "n_motions": None, "windows_per_call": 1,
               "onset_prob": 0.0}
#: A sequence model on a trajectory kind that makes new motions (``random``), ``data.n_motions``
#: null: this many random motions (each run once per class), and for ``fault=multi`` (each run
#: once per faulty-joint subset) :data:`MOTIONS_MULTI`.
MOTIONS, MOTIONS_MULTI = 20, 10
#: Fixed windows with a one-motion trajectory kind (``linear``, ``waypoints``, ``file``),
#: ``data.n_motions`` null: the motion is cut into this many time blocks.
TIME_BLOCKS = 20


def is_sequence_model(name: str) -> bool:
    """Whether ``model=name`` is a causal sequence model ((B, T, F) -> (B, T, C), its class has
    ``sequence = True``: gru, tcn, window_mlp) rather than a per-sample one (bpnn, mlp)."""
    from ur10fd.learn.models import MODELS

    return name in MODELS and bool(getattr(MODELS.get(name), "sequence", False))


@dataclass
class DataPlan:
    """How a training config's data is served. ``split``: ``samples`` (a per-sample model: the
    study's rows, stratified), ``motions`` (a sequence model on a trajectory kind that makes new
    motions: ``n_motions`` random motions, each run once per class / subset, the split by motion)
    or ``time_blocks`` (a sequence model on one motion: the motion run once per class / subset,
    cut into ``n_motions`` time blocks, the split by block). ``n_runs``: plant runs of a whole
    motion (the memory estimate). ``window`` / ``stride`` for the sequence models."""

    sequence: bool
    split: str
    n_runs: int
    n_motions: int
    window: Optional[int] = None
    stride: Optional[int] = None


def _split_sizes(n: int, train: float, val: float) -> tuple[int, int, int]:
    from ur10fd.sim.trajectory import matlab_round

    a, b = matlab_round(train * n), matlab_round(val * n)
    return a, b, n - a - b


def _multi_counts(fault) -> list[int]:
    return [k for k, p in enumerate(fault.n_faulty_probs) if p > 0]


def data_plan(cfg: DictConfig, sc: Scenario) -> DataPlan:
    """The data a training config asks for, checked: a per-sample model with a ``data.window``
    key, a sequence model without ``data.window``, ``task=fault_class`` on a fault that makes
    several joints faulty at once, windows longer than what they are cut from, a time-block split
    that leaves a part empty: each a one-line ``ValueError`` naming the key, before any work."""
    from ur10fd.learn.data import fault_subsets
    from ur10fd.learn.sequences import MAX_BATCH_SAMPLES

    data, name = cfg.data, cfg.model.name
    multi = bool(getattr(sc.fault, "multi_joint", False))
    if multi and cfg.task.name == "fault_class" and any(k > 1 for k in _multi_counts(sc.fault)):
        raise ValueError(f"task=fault_class is not allowed with fault=multi (up to {sc.fault.max_joints} faulty joints "
                         "at once): its classes are one joint or none; use task=fault_multilabel or fault_heads")
    seq = is_sequence_model(name)
    dof = sc.robot.dof
    if not seq:
        for key, default in WINDOW_KEYS.items():
            if data.get(key) != default:
                raise ValueError(f"data.{key}={data.get(key)} is not allowed with model={name}: a per-sample model takes "
                                 f"no windows (data.{key} is for the sequence models: model=gru, tcn or window_mlp)")
        n_runs = len(fault_subsets(sc.fault, dof)) if multi else dof + 1
        return DataPlan(False, "samples", n_runs, n_runs)
    T = data.window
    if T is None:
        raise ValueError(f"model={name} is a sequence model: it trains on causal windows (batch, time, features) of "
                         "motions; give data.window=T (samples per window, e.g. data.window=50)")
    if data.warmup >= T:
        raise ValueError(f"data.warmup={data.warmup} is not allowed: must be < data.window={T} (the first warmup samples "
                         "of each window are left out of the loss)")
    stride = data.stride if data.stride is not None else max(1, T // 2)
    hz = sc.sample_hz
    fresh = hasattr(sc.trajectory, "resample")
    if data.source == "on_the_fly":
        B = data.batch_size
        if B is None or cfg.optim.full_batch:
            raise ValueError(f"{'optim.full_batch=true' if B is not None else 'data.batch_size=null'} is not allowed with "
                             f"data.source=on_the_fly for model={name}: give data.batch_size (windows per batch)")
        if B % data.windows_per_call:
            raise ValueError(f"data.windows_per_call={data.windows_per_call} is not allowed: must divide "
                             f"data.batch_size={B}")
        if B * T > MAX_BATCH_SAMPLES:
            raise ValueError(f"data.batch_size x data.window = {B} x {T} samples is not allowed: at most "
                             f"{MAX_BATCH_SAMPLES} samples a batch")
        if not fresh and (T - 1) / hz > sc.trajectory.duration_s:
            raise ValueError(f"data.window={T} is not allowed: at freq={hz:g} it spans {(T - 1) / hz:g} s, longer than "
                             f"the trajectory ({sc.trajectory.duration_s:g} s)")
    runs = len(fault_subsets(sc.fault, dof)) if multi else dof + 1
    if fresh:
        n = data.n_motions if data.n_motions is not None else (MOTIONS_MULTI if multi else MOTIONS)
        what = "random motions"
    else:
        n = data.n_motions if data.n_motions is not None else TIME_BLOCKS
        what = "time blocks"
        N = int(round(float(sc.trajectory.duration_s) * hz))
        if N // n < T:
            raise ValueError(f"data.window={T} is not allowed with data.n_motions={n} time blocks: the "
                             f"{type(sc.trajectory).__name__.lower()} motion's {N} samples at freq={hz:g} give blocks "
                             f"of {N // n}; lower data.window or data.n_motions, raise freq, or use trajectory=random "
                             "features=residual (many motions, features that work across them)")
    sizes = _split_sizes(n, data.train_fraction, data.val_fraction)
    if min(sizes) < 1:
        part = ("train", "validation", "test")[sizes.index(min(sizes))]
        raise ValueError(f"data.n_motions={n} {what} leave the {part} split none (the split is by "
                         f"{'motion' if fresh else 'block'}); raise data.n_motions")
    return DataPlan(True, "motions" if fresh else "time_blocks", (n if fresh else 1) * runs, n, T, stride)


@dataclass
class Learner:
    """What a training config's learner keys describe, built for a scenario: the task, the model
    (with the keyword arguments a checkpoint rebuilds it from), the optimiser and the schedule."""

    task: Task
    model: torch.nn.Module
    model_name: str
    model_kwargs: dict
    n_outputs: int
    optimizer: torch.optim.Optimizer
    scheduler: Any


def build_learner(cfg: DictConfig, sc: Scenario) -> Learner:
    """The task, the model (its size checked first, the bounds a checkpoint is loaded with), the
    optimiser and the schedule."""
    from ur10fd.learn.models import check_widths
    from ur10fd.learn.optim import build_scheduler

    task: Task = build("task", cfg.task)
    n_outputs = task.n_outputs(sc.robot.dof)
    n_features = sc.features.dim_for(sc.robot.dof)
    if cfg.model.get("hidden") is not None:  # a fully connected net: its size is known before it is built
        hidden = [int(h) for h in cfg.model.hidden]
        check_widths([n_features, *hidden, n_outputs], f"model.hidden={hidden}")
    model = build("model", cfg.model, n_features, n_outputs)
    optimizer = build("optim", cfg.optim, model.parameters())
    scheduler = build_scheduler(cfg.optim.schedule, optimizer, cfg.trainer.max_epochs, cfg.optim.min_lr_ratio)
    return Learner(task, model, cfg.model.name, node_fields("model", cfg.model), n_outputs, optimizer, scheduler)



def as_config(plain: dict, schema: type) -> DictConfig:
    """A plain config dict (a checkpoint's) typed by ``schema`` where it has keys."""
    return OmegaConf.merge(OmegaConf.structured(schema), plain)


def upgrade_config(config: dict) -> dict:
    """A plain training config in today's layout. Checkpoints written before the component groups
    kept ``urdf``, ``trajectory.kind``, ``features`` and ``task`` as plain keys and had no
    ``robot``, ``fault`` or ``measurement`` node; their values move to today's nodes (a copy)."""
    import copy

    c = copy.deepcopy(dict(config))
    if "robot" in c:
        return c
    c["robot"] = {"urdf": c.pop("urdf", None) or "ur10", "root_link": None, "tip_link": None}
    traj = dict(c.get("trajectory") or {})
    traj["name"] = traj.pop("kind", "linear")
    c["trajectory"] = traj
    c["fault"] = {"name": "offset", "offset_deg": "${fault_deg}", "amplitude_deg": "${disturbance.amplitude_deg}",
                  "disturbance_hz": "${disturbance.freq_hz}", "onset_s": "${onset_s}"}
    c.setdefault("onset_s", 0.0)
    c["measurement"] = {"name": "exact"}
    c["features"] = {"name": str(feature_name(config))}
    c["task"] = {"name": c.get("task") if isinstance(c.get("task"), str) else "fault_class"}
    return c


#: The study's knobs and the field of the ``offset`` fault each one feeds.
FAULT_KNOBS = {"fault_deg": "offset_deg", "disturbance.amplitude_deg": "amplitude_deg",
               "disturbance.freq_hz": "disturbance_hz", "onset_s": "onset_s"}

#: The knobs' schema defaults (a knob that cannot reach the fault must keep its default).
_KNOB_DEFAULTS = {"fault_deg": 0.5, "disturbance.amplitude_deg": 0.0, "disturbance.freq_hz": 1.0, "onset_s": 0.0}

#: Per fault kind, the field to give instead of a knob that does not reach it.
_INSTEAD = {"range": {"fault_deg": "fault.size_deg=[lo,hi]", "disturbance.amplitude_deg": "fault.amplitude_deg=[lo,hi]",
                      "disturbance.freq_hz": "fault.disturbance_hz=[lo,hi]"},
            "drift": {"fault_deg": "fault.offset_deg (and fault.rate_deg_s)"}}


def _kind_knobs(cfg: DictConfig) -> dict:
    """The knobs the config's fault kind has a field for: all of them for ``offset``, ``onset_s``
    for the other kinds (when they have an ``onset_s`` field)."""
    if cfg.fault.get("name") == "offset":
        return FAULT_KNOBS
    return {"onset_s": "onset_s"} if "onset_s" in cfg.fault else {}


def _knob_plan(cfg: DictConfig, given: Optional[tuple[str, ...]]) -> dict:
    """The knob values that make the knobs say what the fault does, or a one-line refusal of a
    knob the user typed that does not reach the fault. ``given``: the knobs the user typed; None:
    not known, then for a fault kind other than ``offset`` a knob differing from its default (and
    from its fault field) counts as typed."""
    name = cfg.fault.get("name")
    knobs, plan = _kind_knobs(cfg), {}
    for knob in FAULT_KNOBS:
        value = float(OmegaConf.select(cfg, knob))
        default = _KNOB_DEFAULTS[knob]
        field = knobs.get(knob)
        if field is not None:
            actual = cfg.fault[field]
            if value == float(actual):
                continue
            typed = knob in given if given is not None else (name != "offset" and value != default)
            if typed:
                raise ValueError(f"{knob}={OmegaConf.select(cfg, knob)} does not reach the fault: its fault sets "
                                 f"fault.{field}={actual} directly; give fault.{field}= instead")
            plan[knob] = actual
            continue
        if value == default:
            continue
        typed = knob in given if given is not None else True
        if typed:
            instead = _INSTEAD.get(name, {}).get(knob, "the fault's own fields (fault.<field>=)")
            raise ValueError(f"{knob}={OmegaConf.select(cfg, knob)} does not reach fault={name}: it feeds fault=offset "
                             f"only; give {instead} instead")
        plan[knob] = default  # another scenario's value (a checkpoint's, with another fault): not this fault's
    return plan


def sync_fault_knobs(cfg: DictConfig, given: Optional[tuple[str, ...]] = None) -> None:
    """Make the top-level knobs say what the fault does. The fault node is the truth (a user may
    set ``fault.offset_deg`` directly, or a checkpoint's config may have): each knob is set to its
    fault field, so metrics, tables and closing lines report the fault that ran. A knob in
    ``given`` (the user typed it) that does not reach the fault is refused in one line.

    The knobs ``fault_deg`` and ``disturbance.*`` feed ``fault=offset`` only; another kind has
    its own fields, and those knobs keep their defaults (a value from another scenario is reset).
    ``given=None`` (not known, e.g. training): for a kind other than ``offset`` a knob that
    differs from its default is taken as typed, and refused if it does not reach the fault."""
    for knob, value in _knob_plan(cfg, given).items():
        OmegaConf.update(cfg, knob, value, merge=False)


def check_fault_knobs(cfg: DictConfig) -> None:
    """The refusals of :func:`sync_fault_knobs` without its changes (``given`` not known): a
    knob set to a value that cannot reach the config's fault (``fault=range fault_deg=0.3``)."""
    if cfg.fault.get("name") != "offset":  # the study's fault: every knob reaches it, nothing to refuse
        _knob_plan(cfg, None)


def absolute_paths(cfg: DictConfig) -> None:
    """File paths of a config (``robot.urdf`` when it names a file, ``robot.calibration``, ``trajectory.path``) made
    absolute, so a checkpoint still finds them from another working folder."""
    from ur10fd.sim.robot import shipped_robots

    urdf = cfg.robot.get("urdf")
    if urdf and urdf not in shipped_robots() and Path(urdf).is_file():
        cfg.robot.urdf = str(Path(urdf).resolve())
    calibration = cfg.robot.get("calibration")
    if calibration and Path(calibration).is_file():
        cfg.robot.calibration = str(Path(calibration).resolve())
    commissioning = cfg.get("commissioning")
    if commissioning and Path(commissioning).is_file():
        cfg.commissioning = str(Path(commissioning).resolve())
    path = cfg.trajectory.get("path")
    if path and Path(path).is_file():
        cfg.trajectory.path = str(Path(path).resolve())
