"""The monitor's configuration (``python -m ur10fd.monitor``): a structured schema, so Hydra
rejects a typo'd key or a wrong type before any work, and :func:`validate`, the range checks that
stop a job with one line naming the key and what is allowed."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, List, Optional

from omegaconf import DictConfig, OmegaConf

from ur10fd import _checks
from ur10fd.config.schema import AlarmDecision, ScenarioConfig
from ur10fd.io.checkpoint import resolve_checkpoint
from ur10fd.online import (
    DecisionParams,  # the decision node's schema is the decision logic's own parameters
)
from ur10fd.online.decision import JointParams


#: The rules of the ``decision`` group (conf/decision/): the study's k-of-n rule with hysteresis
#: (its smoothing ``kofn``, ``ema`` or ``none``), or Page's CUSUM on the posteriors' evidence.
DECISION_RULES = ("kofn", "cusum")
#: The keys of ``decision=cusum`` (the rest are ``decision=kofn``'s and the per-joint hysteresis').
CUSUM_KEYS = ("false_alarms_per_hour", "threshold", "reset_after_alarm", "healthy_hours")


@dataclass
class DecisionConfig(JointParams, DecisionParams, AlarmDecision):
    """The ``decision`` node, ``name`` its rule (``decision=kofn``, the default, or ``decision=cusum``):
    ``kofn``: the class decision's smoothing and hysteresis (:class:`DecisionParams`: ``smoothing``,
    ``alpha``, ``n``, ``enter``, ``exit``, on the posteriors); ``cusum``: Page's CUSUM per joint on
    the per-sample log-likelihood ratios against no fault (:class:`~ur10fd.online.decision.CusumDecision`),
    its keys :class:`~ur10fd.config.schema.AlarmDecision`'s; and the per-joint hysteresis
    (:class:`~ur10fd.online.decision.JointParams`: ``joint_on``, ``joint_off``, ``joint_on_samples``,
    ``joint_off_samples``, ``offset_on_deg``, ``offset_off_deg``, for a model that answers per joint)."""

    def __post_init__(self):
        DecisionParams.__post_init__(self)
        JointParams.__post_init__(self)
        check_alarm_decision(self)


def check_alarm_decision(d) -> None:
    """The rule and the CUSUM keys of a ``decision`` node (the monitor's or evaluate's), one line each."""
    if d.name not in DECISION_RULES:
        raise ValueError(f"decision={d.name!r} is not allowed: must be one of {', '.join(DECISION_RULES)}")
    from ur10fd.online.change import ChangeParams

    ChangeParams("cusum", d.false_alarms_per_hour, d.threshold, d.reset_after_alarm)
    h = d.healthy_hours
    if isinstance(h, bool) or not isinstance(h, (int, float)) or not 0.01 <= h <= 1000:
        raise ValueError(f"decision.healthy_hours={h!r} is not allowed: must be a number of hours in [0.01, 1000]")


@dataclass
class BagConfig:
    """Where the joints and the pose are in a ROS 2 bag (``log=BAG_DIR`` or ``log=FILE.mcap``): see
    :mod:`ur10fd.io.rosbag`."""

    joint_topic: str = "/joint_states"  # sensor_msgs/msg/JointState, rad; joints matched by name
    joint_prefix: str = ""  # text before each robot joint name (ur_robot_driver's tf_prefix); '': exact, or the one name ending in it
    pose_topic: str = "/tf"  # geometry_msgs/msg/PoseStamped | TransformStamped | tf2_msgs/msg/TFMessage, m + quaternion
    parent_frame: str = "base"  # the pose's frame (tf: the transform's parent); '' for any (not on /tf)
    child_frame: str = "tool0_controller"  # the tf child frame (TransformStamped, TFMessage); '' for any (not on /tf)
    tolerance_s: float = 0.002  # a pose sample takes the nearest joint state within this time (header stamps), else it is dropped


@dataclass
class RecordingConfig:
    """How to read a robot log (``log=FILE``): see :mod:`ur10fd.io.robot_log`."""

    delimiter: str = "auto"  # auto | comma (ur_rtde) | space (UR's RTDE client)
    time_column: str = "timestamp"  # seconds
    q_columns: str = "target_q"  # commanded joints: <prefix>_0 .. <prefix>_5, rad
    # the measured pose's columns (in pose_log's file if set, else in log's): a prefix (<prefix>_0 ..) or a list of
    # 6 (rotvec) or 7 (quaternion) column names, e.g. [x,y,z,qw,qx,qy,qz]
    pose_columns: Any = "actual_TCP_pose"
    pose_format: str = "rotvec"  # rotvec (x y z rx ry rz) | quat_wxyz | quat_xyzw (x y z + 4)
    position_unit: str = "m"  # m | mm
    # TCP offset set on the robot, pose vector [x, y, z m, rx, ry, rz rad] of the TCP in tool0;
    # its inverse is applied so that the features are those of tool0, as in training
    tcp_offset: List[float] = field(default_factory=lambda: [0.0] * 6)
    # pose vector of the log's base frame in ur10fd's base frame (a tracker's frame, a mounting)
    base_offset: List[float] = field(default_factory=lambda: [0.0] * 6)
    labelled: bool = False  # the scenario keys joint / onset_s state the log's ground truth
    time_unit: str = "s"  # s | ms | us | ns: the time column's unit
    gap_factor: float = 5.0  # a time step longer than this many median periods is a gap (flagged, not refused)
    max_line_bytes: int = 65536  # a longer line is refused (a UR log line with 100 columns is ~2 KB)
    bag: BagConfig = field(default_factory=BagConfig)  # a ROS 2 bag's topics, frames and time tolerance
    # Two streams (docs/monitor.md "Two streams: a tracker's own file"): the pose from a tracker's own file, its own
    # rate and clock; the joints (log=) interpolated at its times, never extrapolated nor across a gap
    pose_log: Optional[str] = None  # the tracker's file (CSV) or a ROS 2 bag (recording.bag.pose_topic); null: the pose is in log=
    pose_time_column: str = "time"  # the tracker file's time column
    pose_time_unit: Optional[str] = None  # s | ms | us | ns; null: recording.time_unit
    joints: Optional[str] = None  # actual_q (the encoders) | target_q (commanded); null: actual_q with pose_log, else q_columns
    time_offset_s: float = 0.0  # how far the tracker's clock is ahead of the robot's: a pose stamped t was taken at robot time t - time_offset_s


@dataclass
class MonitorConfig(ScenarioConfig):
    """The scenario (ignored with ``log=``, except as ground truth when ``recording.labelled``),
    the faulty ``joint``, a log instead of the scenario, the decision logic and the loop's options."""

    checkpoint: Optional[str] = None  # required: a shipped model's name (study, workspace), a baseline (bayes, ls), a ur10fd checkpoint (.pt) or an exported .json
    window: int = 1  # a baseline's causal window, samples (checkpoint=bayes|ls)
    joint: Any = 3  # 1..dof, 0 for no fault, or a list of joints
    log: Optional[str] = None
    recording: RecordingConfig = field(default_factory=RecordingConfig)
    decision: DecisionConfig = field(default_factory=DecisionConfig)
    realtime: bool = False  # pace the loop to the wall clock
    live: bool = False  # a live matplotlib view (needs a display)
    live_every: int = 20  # samples between redraws of the live view
    scopes: bool = True  # write scopes.png
    fast: bool = True  # per-sample NumPy stages (checked against the batched ones); false: batched stages on one sample
    threads: int = 1  # torch intra-op threads; 0 leaves torch's default
    overwrite: bool = False  # run into a folder that holds an earlier run (it is moved aside whole, never mixed)


def _fail(key: str, value: Any, allowed: str) -> None:
    raise ValueError(f"{key}={value!r} is not allowed: must be {allowed}")


def check_recording_formats(r) -> None:
    """The ``recording.*`` keys that say how a log is written (delimiter, pose format, units, gap
    factor, line length): one line naming the first wrong one (the monitor's and commissioning's)."""
    from ur10fd.io.robot_log import DELIMITERS, POSE_FORMATS, POSITION_UNITS, TIME_UNITS  # their one home

    for key, allowed in (("delimiter", ("auto", *DELIMITERS)), ("pose_format", POSE_FORMATS),
                         ("position_unit", tuple(POSITION_UNITS)), ("time_unit", tuple(TIME_UNITS))):
        if r[key] not in allowed:
            _fail(f"recording.{key}", r[key], "one of " + ", ".join(allowed))
    if not _checks.is_number(r.gap_factor) or r.gap_factor <= 1:
        _fail("recording.gap_factor", r.gap_factor, "a factor > 1 (median periods)")
    if not 1 <= r.max_line_bytes <= 2 ** 30:
        _fail("recording.max_line_bytes", r.max_line_bytes, "an integer in 1..2^30")


def _validate_streams(c, r) -> None:
    """The pose keys and the two streams' keys (``recording.pose_log`` and its company)."""
    from ur10fd.io.robot_log import joint_prefix, pose_column_names
    from ur10fd.io.rosbag import is_bag
    from ur10fd.io.tracker import time_offset

    cols = OmegaConf.to_container(r.pose_columns) if OmegaConf.is_config(r.pose_columns) else r.pose_columns
    pose_column_names(cols, r.pose_format)
    if r.joints is not None and r.joints not in ("actual_q", "target_q"):
        _fail("recording.joints", r.joints, "one of actual_q (the encoders), target_q (the commanded joints), or null "
                                            "(actual_q with recording.pose_log, else recording.q_columns)")
    joint_prefix(r)
    from ur10fd.io.robot_log import TIME_UNITS

    if r.pose_time_unit is not None and r.pose_time_unit not in TIME_UNITS:
        _fail("recording.pose_time_unit", r.pose_time_unit, f"one of {', '.join(TIME_UNITS)}, or null (recording.time_unit)")
    if not isinstance(r.pose_time_column, str) or not r.pose_time_column.strip():
        _fail("recording.pose_time_column", r.pose_time_column, "the tracker file's time column name")
    time_offset(r)
    if r.pose_log is None:
        return
    if not c.log:
        _fail("recording.pose_log", r.pose_log, "given with log= (the robot's joints: an RTDE CSV log or a ROS 2 bag); "
                                                "the tracker's file holds the pose only")
    if not (Path(r.pose_log).is_file() or is_bag(r.pose_log)):
        _fail("recording.pose_log", r.pose_log, "an existing tracker file (CSV) or ROS 2 bag (a directory with "
                                                "metadata.yaml, or a .mcap file)")
    if r.joints == "target_q" and is_bag(c.log):
        _fail("recording.joints", r.joints, f"actual_q with the ROS 2 bag log={c.log}: its JointState positions are the "
                                            f"encoders'; target_q is in an RTDE CSV log")


def validate(cfg: DictConfig | dict) -> None:
    """Every range check on a composed monitor config; the first failure raises a one-line
    ``ValueError`` naming the key."""
    from ur10fd.config.build import build_scenario, check_memory
    from ur10fd.config.schema import check_keys

    c = OmegaConf.create(cfg) if isinstance(cfg, dict) else cfg
    if not c.checkpoint:
        raise ValueError("checkpoint is required: checkpoint=NAME or PATH (a shipped model, bayes, ls, a ur10fd .pt "
                         "checkpoint or an exported .json)")
    from ur10fd.learn.baselines import BASELINES
    from ur10fd.learn.windows import check_window

    if c.checkpoint not in BASELINES:
        resolve_checkpoint(c.checkpoint)
        if c.window != 1:
            _fail("window", c.window, "1 for a trained model (a window is a baseline's: checkpoint=bayes or ls)")
    check_window(c.window)
    check_keys(c)
    sc = build_scenario(c, own_motion=not c.log)  # a log's onset: against the log's own span, once it is read
    if not c.log:
        check_memory(c, sc, 1, "the monitored motion")
    dof = sc.robot.dof
    joint = OmegaConf.to_container(c.joint) if OmegaConf.is_config(c.joint) else c.joint
    items = joint if isinstance(joint, list) else [joint]
    if not items or any(isinstance(j, bool) or not isinstance(j, int) or not 0 <= j <= dof for j in items) or (
            0 in items and len(items) > 1):
        _fail("joint", joint, f"a joint 1..{dof}, 0 for no fault, or a list of joints such as [2,5]")
    from ur10fd.io.rosbag import bag_options, is_bag

    if c.log is not None and not (Path(c.log).is_file() or is_bag(c.log)):
        _fail("log", c.log, "an existing log file (ur_rtde or RTDE client recording) or ROS 2 bag (a directory with "
                            "metadata.yaml, or a .mcap file)")
    r = c.recording
    check_recording_formats(r)
    for key in ("tcp_offset", "base_offset"):
        v = list(r[key])
        if len(v) != 6 or not all(_checks.is_number(x) for x in v):
            _fail(f"recording.{key}", v, "a pose vector of 6 numbers [x, y, z m, rx, ry, rz rad]")
    bag_options(r.bag)
    _validate_streams(c, r)
    if c.get("commissioning") and r.pose_log is not None:
        given = [f"recording.{k}" for k in ("base_offset", "tcp_offset") if any(float(x) != 0 for x in r[k])]
        given += ["recording.time_offset_s"] if float(r.time_offset_s) != 0 else []
        if given:
            raise ValueError(f"{given[0]}= is not allowed with commissioning={c.commissioning}: the commissioning sets "
                             "the tracker's frame (base_offset), the marker (tcp_offset) and the clock (time_offset_s); "
                             "drop it, or drop commissioning=")
    DecisionParams.from_config(c.decision)
    JointParams.from_config(c.decision)
    DecisionConfig(**OmegaConf.to_container(c.decision, resolve=True))  # the rule and its keys
    if c.live_every < 1:
        _fail("live_every", c.live_every, "an integer >= 1")
    if not 0 <= c.threads <= 1024:
        _fail("threads", c.threads, "an integer in 0..1024 (0: torch's default)")
