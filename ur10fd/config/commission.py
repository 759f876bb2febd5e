"""The commissioning's configuration (``python -m ur10fd.commission``): a structured schema (Hydra
refuses a typo'd key or a wrong type before any work) and :func:`validate`, the range checks
that stop a job with one line naming the key and what is allowed."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from omegaconf import MISSING, DictConfig, OmegaConf

from ur10fd.config.monitor import RecordingConfig, _fail, check_recording_formats
from ur10fd.learn.commissioning import CommissioningOptions


@dataclass
class CommissionNode:
    """``commission.*``: how the run is commissioned (:class:`ur10fd.learn.commissioning.CommissioningOptions`;
    the clock offset is searched from ``recording.time_offset_s``)."""

    time_search_s: float = 0.25  # the clock offset is searched within recording.time_offset_s +- this, s
    held_out_fraction: float = 0.2  # the run's last fraction (robot time) is held out of the fit: its residual is the honest one
    min_duration_s: float = 20.0  # the fitted part of the run must span at least this long, s
    min_joint_range_deg: float = 30.0  # every joint must move over at least this range, deg
    min_rotation_deg: float = 10.0  # the tool must turn at least this much about its least-turned direction, deg
    max_condition: float = 1000.0  # the identification Jacobian's condition number, at most (scaled: mm, mrad, ms)
    position_noise_mm: Optional[float] = None  # the tracker's noise per axis; null: estimated from the residuals
    orientation_noise_deg: Optional[float] = None  # likewise, deg per axis
    max_iterations: int = 50  # Levenberg-Marquardt iterations per stage
    seed: int = 0  # the random configurations that find the directions no run can identify

    def options(self, time_offset_s: float) -> CommissioningOptions:
        return CommissioningOptions(time_offset_s=float(time_offset_s),
                                    **{f.name: getattr(self, f.name) for f in dataclasses.fields(self)})


@dataclass
class CommissionConfig:
    """``python -m ur10fd.commission log=joints.csv recording.pose_log=tracker.csv robot=ur10
    [robot.calibration=...]``: the arm (a UR model, from its nominal kinematics or its factory
    calibration), the robot's log (the joints, ``actual_q``), the tracker's file and how to read
    them (``recording.*``, as the monitor's), and the commissioning's own options."""

    robot: Any = MISSING
    log: Optional[str] = None  # required: the robot's joints (an RTDE CSV log or a ROS 2 bag)
    recording: RecordingConfig = field(default_factory=RecordingConfig)  # recording.pose_log: the tracker's file (required)
    commission: CommissionNode = field(default_factory=CommissionNode)
    threads: int = 1  # torch intra-op threads; 0 leaves torch's default
    overwrite: bool = False  # run into a folder that holds an earlier run (it is moved aside whole, never mixed)




def validate(cfg: DictConfig | dict) -> None:
    """Every check of a composed commissioning config, before any file is read; the first failure
    raises a one-line ``ValueError`` naming the key."""
    from ur10fd.config.build import build_robot
    from ur10fd.config.monitor import _validate_streams
    from ur10fd.config.schema import check_keys
    from ur10fd.io.rosbag import bag_options, is_bag
    from ur10fd.sim.calibration import UR_ARMS

    c = OmegaConf.create(cfg) if isinstance(cfg, dict) else cfg
    check_keys(c)  # robot.calibration: a readable file
    if c.robot.urdf not in UR_ARMS:
        _fail("robot", c.robot.urdf, f"a UR arm ({', '.join(UR_ARMS)}): commissioning writes UR's kinematics: format")
    for key in ("root_link", "tip_link"):
        if c.robot[key] is not None:
            _fail(f"robot.{key}", c.robot[key], "null: commissioning covers the whole base-to-tool0 chain")
    build_robot(c.robot)  # a calibration of another model, a broken chain: one line
    if not c.log:
        raise ValueError("log is required: log=FILE (the robot's joints: an RTDE CSV log with actual_q, or a ROS 2 bag)")
    if not (Path(c.log).is_file() or is_bag(c.log)):
        _fail("log", c.log, "an existing robot log (an RTDE CSV log) or ROS 2 bag (a directory with metadata.yaml, or "
                            "a .mcap file)")
    r = c.recording
    if not r.pose_log:
        raise ValueError("recording.pose_log is required: recording.pose_log=FILE (the tracker's poses of the marker, "
                         "its own file and clock)")
    check_recording_formats(r)
    for key in ("tcp_offset", "base_offset"):
        if any(float(x) != 0.0 for x in r[key]):
            _fail(f"recording.{key}", list(r[key]), "identity (all 0): commissioning estimates the tracker's frame and "
                                                    "the marker itself")
    bag_options(r.bag)
    _validate_streams(c, r)
    node = OmegaConf.to_object(c.commission) if OmegaConf.is_config(c.commission) else c.commission
    if isinstance(node, dict):
        node = CommissionNode(**node)
    node.options(r.time_offset_s).check()
    if not 0 <= c.threads <= 1024:
        _fail("threads", c.threads, "an integer in 0..1024 (0: torch's default)")
