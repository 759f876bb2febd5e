"""Commissioning files: ``commission()`` from a robot's log and a tracker's file, ``commissioning.yaml``
written and read back (``load_commissioning``), ``commissioning.md`` with its figure.

``commissioning.yaml`` (every frame and clock named in the file itself):

- ``kinematics:`` the commissioned arm in Universal Robots' format (per joint ``x y z roll pitch
  yaw``, ``hash: calib_...`` of its content), so ``robot.calibration=commissioning.yaml`` loads it
  as any factory calibration; ``prior_kinematics_hash``: the kinematics it started from (the
  model's ``nominal_...`` or the given calibration's hash), ``prior_calibration`` its file;
- ``registration``: ``T_base_tracker``, the tracker's frame in the robot's base frame (what
  ``recording.base_offset`` says): ``pose`` ``[x, y, z m, rx, ry, rz rad]`` and ``matrix``;
- ``marker``: ``T_tool0_marker``, the marker on the flange (``recording.tcp_offset``);
- ``time_offset_s`` (top level): how far the tracker's clock is ahead of the robot's; a pose
  stamped ``t`` by the tracker was taken at robot time ``t - time_offset_s``;
- ``stderr``: one-sigma errors (Cramer-Rao, at the residuals' noise) of each;
- ``residuals``: RMS of the position distance (mm) and rotation angle (deg) between measured and
  predicted marker poses, ``before`` (the prior arm, its registration, marker and clock fitted)
  and ``after``, ``in_sample`` and ``held_out`` (the run's last part, not fitted); ``noise``;
- ``observability``: the identification Jacobian's singular values and condition number, what
  is identifiable, and the directions held at the prior;
- ``run``: the two files, the samples, the robot-time span, the joints' ranges, the tool's turning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
import torch

from ur10fd.learn.commissioning import (
    Commissioning,
    CommissioningError,
    CommissioningOptions,
    ORIGIN_PARAMS,
    commission_streams,
)
from ur10fd.sim.calibration import (
    CALIBRATION_JOINTS,
    UR_ARMS,
    Calibration,
    CalibrationError,
    check_calibration,
    content_hash,
    matrix_to_rpy,
    nominal_origins,
    origin_transforms,
    parse_calibration,
)
from ur10fd.sim.rotations import matrix_to_rotvec

FORMAT = "ur10fd-commissioning-1"
YAML_NAME, REPORT_NAME, FIGURE_NAME = "commissioning.yaml", "commissioning.md", "commissioning.png"
#: A tracker's positions farther than this from its own origin are no tracker's (a unit mix-up).
MAX_TRACKER_RANGE_M = 100.0

FRAMES = {
    "base": "the controller's base frame (ROS' base, not base_link): where the kinematics block's chain starts",
    "tool0": "the flange, where the kinematics block's chain ends",
    "tracker": "the tracker's own frame, in which its file reports the marker",
    "marker": "the frame the tracker measures, rigid on the flange",
    "model": "T_tracker_marker(t) = inverse(registration) @ FK(q(t - time_offset_s)) @ marker, "
             "FK(q) = prod_i Origin_i Rz(q_i) of the kinematics block, q the encoders (actual_q)",
}
CLOCKS = {
    "robot": "the joints' log (log=): the controller's timestamp; every robot time in this file",
    "tracker": "the tracker's file (recording.pose_log): its own clock, time_offset_s ahead of the robot's",
}


class CommissioningFileError(ValueError):
    """A commissioning file that cannot be read or is not this arm's: ``str()`` is one line naming it."""

    def __init__(self, source, reason: str):
        self.source, self.reason = str(source), " ".join(str(reason).split())
        super().__init__(f"{self.source}: {self.reason}")


# --------------------------------------------------------------------------------------------
# A commissioning run: the estimate and what it was made from
# --------------------------------------------------------------------------------------------
def _pose(T: np.ndarray) -> list[float]:
    T = np.asarray(T, dtype=np.float64)
    rv = matrix_to_rotvec(torch.from_numpy(T[:3, :3].copy())).numpy()
    return [float(x) for x in (*T[:3, 3], *rv)]


def _matrix(T: np.ndarray) -> list[list[float]]:
    return [[float(x) for x in row] for row in np.asarray(T, dtype=np.float64)]


def ur_origins(origins: np.ndarray, near: np.ndarray, held: Optional[np.ndarray] = None) -> np.ndarray:
    """(6, 4, 4) origin transforms -> (6, 6) ``x y z roll pitch yaw`` (UR's), each rotation the
    ``roll pitch yaw`` nearest ``near``'s (the prior's: UR writes wrist_3 as ``pi/2 pi pi``); an
    origin ``held`` whole at the prior (a (6,) bool) is ``near``'s row itself, digit for digit."""
    O = np.asarray(origins, dtype=np.float64)
    near = np.asarray(near, dtype=np.float64)
    out = np.concatenate((O[:, :3, 3], matrix_to_rpy(O[:, :3, :3], near=near[:, 3:])), axis=1)
    if held is not None:
        out[np.asarray(held, dtype=bool)] = near[np.asarray(held, dtype=bool)]
    return out


@dataclass
class CommissioningRun:
    """:func:`commission`'s answer: the estimate (:class:`~ur10fd.learn.commissioning.Commissioning`)
    and the arm and files it came from. ``calibration``: the commissioned arm as a
    :class:`~ur10fd.sim.calibration.Calibration` (``load_robot(model, calibration=run.calibration)``);
    :meth:`write` writes ``commissioning.yaml``, ``commissioning.md`` and its figure."""

    result: Commissioning
    model: str
    calibration: Calibration
    prior_kinematics_hash: str
    prior_calibration: Optional[str]
    joints_path: str
    tracker_path: str
    joint_source: str
    notes: list = field(default_factory=list)

    @property
    def registration(self) -> np.ndarray:
        return self.result.registration

    @property
    def marker(self) -> np.ndarray:
        return self.result.marker

    @property
    def time_offset_s(self) -> float:
        return self.result.time_offset_s

    def as_dict(self) -> dict:
        r = self.result
        kin = self.calibration.as_dict()["kinematics"]
        se = r.stderr
        obs = r.observability
        share = {j: {k: float(v) for k, v in zip(ORIGIN_PARAMS, row)}
                 for j, row in zip(CALIBRATION_JOINTS, obs["identifiable_share"])}
        held = {j: [k for k, v in zip(ORIGIN_PARAMS, row) if v < 1e-6]
                for j, row in zip(CALIBRATION_JOINTS, obs["identifiable_share"])}
        return {
            "format": FORMAT,
            "robot": self.model,
            "prior_kinematics_hash": self.prior_kinematics_hash,
            "prior_calibration": self.prior_calibration,
            "kinematics": kin,
            "time_offset_s": float(r.time_offset_s),
            "registration": {"parent": "base", "child": "tracker", "meaning": "T_base_tracker: the tracker's frame in "
                             "the robot's base frame (recording.base_offset)", "pose": _pose(r.registration),
                             "matrix": _matrix(r.registration)},
            "marker": {"parent": "tool0", "child": "marker", "meaning": "T_tool0_marker: the marker on the flange "
                       "(recording.tcp_offset)", "pose": _pose(r.marker), "matrix": _matrix(r.marker)},
            "frames": dict(FRAMES),
            "clocks": {**CLOCKS, "time_offset_s": "how far the tracker's clock is ahead of the robot's: a pose stamped "
                                                  "t by the tracker was taken at robot time t - time_offset_s"},
            "stderr": {"meaning": "one sigma (Cramer-Rao at the noise below), registration and marker [x y z mm, rx ry rz "
                                  "deg] in their child frame, kinematics per origin [dx dy dz mm in its parent frame, "
                                  "rx ry rz deg in its own], 0 where held at the prior",
                       "registration": se["registration"], "marker": se["marker"],
                       "time_offset_ms": se["time_offset_ms"],
                       "kinematics": {j: row for j, row in zip(CALIBRATION_JOINTS, se["kinematics"])}},
            "residuals": {"meaning": "RMS over samples of the distance (mm) and of the rotation angle (deg) between "
                                     "the measured and the predicted marker pose; before: the prior arm with its "
                                     "registration, marker and clock fitted; after: the commissioned arm; held_out: "
                                     "the run's last part (robot time), not fitted",
                          "noise": {"position_mm": r.noise["position_mm"], "orientation_deg": r.noise["orientation_deg"],
                                    "per": "axis", "estimated": r.noise["estimated"]},
                          "before": r.residuals["before"], "after": r.residuals["after"]},
            "observability": {
                "meaning": "SVD of the identification Jacobian (whitened residuals; parameters in mm, mrad, ms): "
                           "registration, marker, clock offset and the identifiable kinematic directions; the "
                           "kinematic directions no run can see (a change of the registration or the marker "
                           "reproduces them) are held at their prior",
                "parameters": obs["parameters"], "identifiable": obs["identifiable"],
                "kinematic_identifiable": obs["kinematic_identifiable"], "unidentifiable": obs["unidentifiable"],
                "condition_number": obs["condition_number"], "max_condition": obs["max_condition"],
                "kinematic_condition_number": obs["kinematic_condition_number"],
                "noise_amplification_index": obs["noise_amplification_index"],
                "singular_values": obs["singular_values"],
                "kinematic_singular_values": obs["kinematic_singular_values"],
                "held_at_prior": held, "identifiable_share": share,
                "unidentifiable_directions": obs["unidentifiable_directions"]},
            "run": {"joints": self.joints_path, "joint_source": self.joint_source, "tracker": self.tracker_path,
                    **{k: v for k, v in r.run.items()}, "notes": list(self.notes)},
            "fit": {k: (float(v) if isinstance(v, np.floating) else v) for k, v in r.fit.items()},
        }

    def write(self, out_dir: str | Path) -> dict:
        """``commissioning.yaml``, ``commissioning.md`` and ``commissioning.png`` in ``out_dir``; their paths."""
        import yaml

        from ur10fd.io.jsonio import write_atomic

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        head = (f"# ur10fd commissioning of a {self.model} (python -m ur10fd.commission). robot.calibration=<this "
                f"file> loads its kinematics block;\n# registration = T_base_tracker, marker = T_tool0_marker, "
                f"time_offset_s: the tracker's clock ahead of the robot's.\n")
        text = head + yaml.dump(_plain(self.as_dict()), Dumper=_Dumper, sort_keys=False, width=100)
        write_atomic(out / YAML_NAME, text.encode())
        figure = residual_figure(self.result)
        figure.savefig(out / FIGURE_NAME, dpi=110)
        import matplotlib.pyplot as plt

        plt.close(figure)
        write_atomic(out / REPORT_NAME, report(self).encode())
        return {"yaml": out / YAML_NAME, "report": out / REPORT_NAME, "figure": out / FIGURE_NAME}

    def closing_line(self) -> str:
        r = self.result.residuals
        a, b = r["after"], r["before"]
        part = "held_out" if a["held_out"]["samples"] else "in_sample"
        return (f"{self.model} commissioned from {self.result.run['samples']} samples: residual {b[part]['position_mm']:.3g} "
                f"-> {a[part]['position_mm']:.3g} mm, {b[part]['orientation_deg']:.3g} -> {a[part]['orientation_deg']:.3g} "
                f"deg ({part.replace('_', '-')}; tracker noise {self.result.noise['position_mm']:.3g} mm, "
                f"{self.result.noise['orientation_deg']:.3g} deg per axis), time_offset_s "
                f"{self.result.time_offset_s:.6f} +- {self.result.stderr['time_offset_ms'] * 1e-3:.1g}, "
                f"{self.result.observability['kinematic_identifiable']} of {6 * self.result.dof} kinematic directions "
                f"identified (condition {self.result.observability['condition_number']:.3g})")


class _Dumper(__import__("yaml").SafeDumper):
    """Block mappings (as UR's files), lists of numbers in one flow line each (a pose, a matrix row)."""


def _represent_list(dumper, data):
    flow = all(isinstance(v, (int, float, str)) and not isinstance(v, bool) or v is None for v in data) and bool(data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(list, _represent_list)


def _plain(x):
    """Plain Python for YAML (numpy scalars and arrays to floats and lists)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


# --------------------------------------------------------------------------------------------
# The figure and the report
# --------------------------------------------------------------------------------------------
def residual_figure(result: Commissioning):
    """Position (mm) and orientation (deg) errors along the run (robot time), before and after, the
    held-out part shaded."""
    from ur10fd.io.plots import _plt

    tr = result.trace
    t = np.asarray(tr["t_s"]) - float(tr["t_s"][0])
    fig, axes = _plt().subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, key, unit in ((axes[0], "position", "mm"), (axes[1], "orientation", "deg")):
        ax.plot(t, tr[f"{key}_before_{unit}"], lw=0.6, color="tab:red", label="before (prior arm)")
        ax.plot(t, tr[f"{key}_after_{unit}"], lw=0.6, color="tab:blue", label="after (commissioned)")
        ax.set_yscale("log")
        ax.set_ylabel(f"{key} error, {unit}")
        held = np.asarray(tr["held_out"], dtype=bool)
        if held.any():
            ax.axvspan(float(t[held][0]), float(t[-1]), color="0.9", zorder=0, label="held out")
        ax.grid(True, which="both", lw=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[1].set_xlabel("robot time from the first sample, s")
    fig.suptitle("Commissioning: marker pose residuals along the run")
    fig.tight_layout()
    return fig


def _f(x, digits=3):
    return "-" if x is None else f"{x:.{digits}g}"


def report(run: CommissioningRun) -> str:
    r = run.result
    res, obs, se = r.residuals, r.observability, r.stderr
    reg, mk = _pose(r.registration), _pose(r.marker)
    lines = [
        f"# Commissioning of a {run.model}", "",
        f"From `{run.joints_path}` (joints: {run.joint_source}, robot clock) and `{run.tracker_path}` (the tracker's "
        f"poses, its clock): {r.run['samples']} samples over robot time {r.run['robot_time_s'][0]:.3f} .. "
        f"{r.run['robot_time_s'][1]:.3f} s, the last {r.run['held_out']} held out of the fit. Started from "
        f"`{run.prior_kinematics_hash}`" + (f" (`{run.prior_calibration}`)" if run.prior_calibration else " (the nominal model)")
        + f"; the commissioned arm is `{run.calibration.hash}` (`{YAML_NAME}`'s `kinematics:` block: "
        f"`robot.calibration={YAML_NAME}` loads it).", "",
        "| residual RMS | position, mm | orientation, deg | samples |", "| --- | --- | --- | --- |"]
    for when in ("before", "after"):
        for part in ("in_sample", "held_out"):
            x = res[when][part]
            lines.append(f"| {when}, {part.replace('_', '-')} | {_f(x['position_mm'])} | {_f(x['orientation_deg'])} | "
                         f"{x['samples']} |")
    lines += ["", f"Tracker noise ({'estimated from the residuals' if r.noise['estimated'] else 'given'}), per axis: "
              f"{r.noise['position_mm']:.3g} mm, {r.noise['orientation_deg']:.3g} deg (a pose's distance RMS is "
              f"sqrt(3) times the per-axis noise: {math.sqrt(3) * r.noise['position_mm']:.3g} mm).", "",
              f"![residuals before and after]({FIGURE_NAME})", "",
              "| estimate | value | one sigma |", "| --- | --- | --- |",
              f"| `time_offset_s` (the tracker's clock ahead of the robot's) | {r.time_offset_s:.6f} s | "
              f"{se['time_offset_ms'] * 1e3:.3g} us |",
              f"| registration `T_base_tracker` position | {', '.join(f'{v:.6f}' for v in reg[:3])} m | "
              f"{', '.join(f'{v:.2g}' for v in se['registration'][:3])} mm |",
              f"| registration rotation vector | {', '.join(f'{v:.6f}' for v in reg[3:])} rad | "
              f"{', '.join(f'{v:.2g}' for v in se['registration'][3:])} deg |",
              f"| marker `T_tool0_marker` position | {', '.join(f'{v:.6f}' for v in mk[:3])} m | "
              f"{', '.join(f'{v:.2g}' for v in se['marker'][:3])} mm |",
              f"| marker rotation vector | {', '.join(f'{v:.6f}' for v in mk[3:])} rad | "
              f"{', '.join(f'{v:.2g}' for v in se['marker'][3:])} deg |", "",
              f"Observability: {obs['identifiable']} of {obs['parameters']} parameters identifiable (registration 6, "
              f"marker 6, clock 1, kinematic directions {obs['kinematic_identifiable']} of {6 * r.dof}); condition number "
              f"{obs['condition_number']:.3g} (at most {obs['max_condition']:g}), of the kinematic part "
              f"{_f(obs['kinematic_condition_number'])}; smallest singular value {obs['singular_values'][-1]:.4g}. "
              f"{obs['unidentifiable']} kinematic directions no run can identify (a change of the registration or the "
              "marker reproduces them) are held at the prior:", ""]
    for j, row in zip(CALIBRATION_JOINTS, obs["identifiable_share"]):
        held = [k for k, v in zip(ORIGIN_PARAMS, row) if v < 1e-6]
        partly = [f"{k} {100 * v:.0f} %" for k, v in zip(ORIGIN_PARAMS, row) if 1e-6 <= v < 1 - 1e-6]
        lines.append(f"- {j}: " + "; ".join(s for s in (f"held: {' '.join(held)}" if held else "",
                                                        f"partly identifiable: {', '.join(partly)}" if partly else "",
                                                        "all identifiable" if not held and not partly else "") if s))
    dm, dr = _origin_changes(run)
    lines += ["", "| joint origin | moved from the prior, mm | turned, deg |", "| --- | --- | --- |"]
    lines += [f"| {j} | {m * 1e3:.3f} | {math.degrees(a):.4f} |" for j, m, a in zip(CALIBRATION_JOINTS, dm, dr)]
    if run.notes:
        lines += ["", "Notes:", ""] + [f"- {n}" for n in run.notes]
    return "\n".join(lines) + "\n"


def _origin_changes(run: CommissioningRun):
    from ur10fd.sim.calibration import origin_deviations

    prior = ur_origins(run.result.prior_origins, run.calibration.origins)
    return origin_deviations(run.calibration.origins, prior)


# --------------------------------------------------------------------------------------------
# commission(): the Python entry
# --------------------------------------------------------------------------------------------
def prior_origins(robot, model: str) -> np.ndarray:
    """(6, 6) UR origins the commissioning starts from: the robot's calibration, else the model's nominal."""
    return robot.calibration.origins.copy() if robot.calibration is not None else nominal_origins(model)


def commission(log, pose_log, robot="ur10", calibration=None, recording=None, options=None, out_dir=None,
               **option_kw) -> CommissioningRun:
    """Commission a UR arm from a healthy run: ``log`` (the robot's joints: an RTDE CSV log or a ROS 2
    bag; ``actual_q`` by default) and ``pose_log`` (the tracker's file), read by ``recording`` (a
    dict or :class:`ur10fd.config.monitor.RecordingConfig`: ``pose_columns``, ``pose_format``,
    ``position_unit``, ``pose_time_column``, ``pose_time_unit``, ``time_unit``, ``joints``,
    ``time_offset_s`` (where the clock offset is searched from), ...). ``robot``: a UR model's name
    (``ur10``, ``ur10e``, ...) or a :class:`~ur10fd.sim.robot.Robot` of one; ``calibration``: its
    factory calibration to start from (a path or a Calibration; default the nominal model).
    ``options`` / keywords: :class:`~ur10fd.learn.commissioning.CommissioningOptions`. With
    ``out_dir``, writes ``commissioning.yaml``, ``commissioning.md`` and ``commissioning.png`` there.
    A run that cannot identify what it must is refused in one line (a ``ValueError``)."""
    from ur10fd.io.tracker import align, read_joints, read_poses
    from ur10fd.sim.robot import Robot, load_robot

    if isinstance(robot, Robot):
        if calibration is not None:
            raise ValueError("calibration= is not allowed with a Robot: load it with load_robot(model, calibration=...)")
        arm, model = robot, _ur_model(robot)
    else:
        model = str(robot)
        if model not in UR_ARMS:
            raise ValueError(f"robot={model!r} is not allowed: commissioning writes a UR arm's kinematics: block, "
                             f"robot must be one of {', '.join(UR_ARMS)}")
        try:
            arm = load_robot(model, calibration=calibration)
        except CalibrationError as exc:
            raise ValueError(f"robot.calibration={str(calibration)!r}: {exc.reason}") from None
    if options is not None and option_kw:
        raise ValueError("give the options as options= or as keywords, not both")
    fmt = dict(recording) if isinstance(recording, dict) else ({} if recording is None else _as_dict(recording))
    if fmt.get("joints") is None:
        fmt["joints"] = "actual_q"  # the encoders: what the arm did (target_q leads them by the servo lag)
    if options is None:  # the clock offset searched from recording.time_offset_s unless given
        option_kw.setdefault("time_offset_s", float(fmt.get("time_offset_s") or 0.0))
        options = CommissioningOptions(**option_kw)
    opts = options
    opts.check()
    O_prior = prior_origins(arm, model)
    T_prior = origin_transforms(O_prior)
    _check_prior(arm, T_prior)
    joints = read_joints(log, fmt, arm.dof, arm.joint_names, arm)
    poses = read_poses(pose_log, fmt)
    r = torch.linalg.vector_norm(poses.pose[:, :3, 3], dim=-1)
    far = torch.nonzero(~(r <= MAX_TRACKER_RANGE_M)).flatten()
    if far.numel():
        k = int(far[0])
        raise ValueError(f"{poses.path}: {poses.where(k)}: the marker is {float(r[k]):.4g} m from the tracker (median "
                         f"{float(r.median()):.4g} m), beyond any tracker's range of {MAX_TRACKER_RANGE_M:g} m: check "
                         f"recording.position_unit (mm or m)")
    # the streams' overlap under the given offset, in the tracker module's one line (and its note of dropped samples)
    aligned = align(joints, poses, opts.time_offset_s, gap_factor=float(fmt.get("gap_factor") or 5.0),
                    reach_m=1e9)
    gap_after = np.zeros(len(joints) - 1, dtype=bool)
    gap_after[[g.index - 1 for g in joints.gaps]] = True
    what = f"{joints.path} and {poses.path}"
    result = commission_streams(joints.t_s.numpy(), joints.q_rad.numpy(), gap_after, poses.t_s.numpy(),
                                poses.pose.numpy(), T_prior, np.eye(4), opts, arm.joint_names, CALIBRATION_JOINTS,
                                arm.lower_rad.numpy(), arm.upper_rad.numpy(), what)
    held = (np.asarray(result.observability["identifiable_share"]) < 1e-9).all(1)
    origins = ur_origins(result.origins, O_prior, held)
    cal = Calibration(origins, content_hash(origins), None)
    try:
        check_calibration(cal, model)
    except CalibrationError as exc:
        raise CommissioningError(f"{what}: the commissioned arm is not a plausible {model}: {exc.reason} (check robot= "
                                 f"and recording.joints)") from None
    notes = list(aligned.notes)
    if result.run["outside_window"]:
        notes.append(f"{result.run['outside_window']} tracker samples within commission.time_search_s of the joints' "
                     "ends or gaps are not used (their joints could move out of reach as the clock offset is fitted)")
    run = CommissioningRun(result, model, cal, arm.kinematics_hash if arm.calibration is None else arm.calibration.hash,
                           None if arm.calibration is None or arm.calibration.source is None else str(arm.calibration.source),
                           str(joints.path), str(poses.path), joints.source, notes)
    if out_dir is not None:
        run.write(out_dir)
    return run


def _as_dict(cfg) -> dict:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else dict(vars(cfg))


def _ur_model(robot) -> str:
    name = robot.name
    if name not in UR_ARMS:
        raise ValueError(f"robot {name!r} is not a UR arm: commissioning writes a UR arm's kinematics: block "
                         f"(UR arms: {', '.join(UR_ARMS)})")
    return name


def _check_prior(robot, T_prior: np.ndarray) -> None:
    """The prior's chain is the robot's own (``prod_i Origin_i Rz(q_i)`` against ``robot.fk``)."""
    from ur10fd.learn.commissioning import ArmModel

    q = torch.linspace(-3.0, 3.0, 8 * robot.dof, dtype=torch.float64).reshape(8, robot.dof)
    m = ArmModel(T_prior, np.eye(4), np.eye(4), np.eye(4), 0.0)
    R, p = m.fk(torch.zeros(m.n_params, dtype=torch.float64), q)
    T = robot.fk(q)
    err = max(float((R - T[:, :3, :3]).abs().max()), float((p - T[:, :3, 3]).abs().max()))
    if err > 1e-9:
        raise RuntimeError(f"the UR origins of {robot.name} differ from its FK by {err:.3g}; fix ur10fd.io.commissioning")


# --------------------------------------------------------------------------------------------
# Reading a commissioning file back
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CommissioningFile:
    """A ``commissioning.yaml`` read back: ``robot`` (the UR model), ``calibration`` (the commissioned
    arm: ``load_robot(robot, calibration=f.calibration)``), ``registration`` (4, 4) ``T_base_tracker``,
    ``marker`` (4, 4) ``T_tool0_marker``, ``time_offset_s`` (the tracker's clock ahead of the
    robot's), ``prior_kinematics_hash``; ``data``: the whole document."""

    robot: str
    calibration: Calibration
    registration: np.ndarray
    marker: np.ndarray
    time_offset_s: float
    prior_kinematics_hash: str
    source: Optional[Path]
    data: dict

    @property
    def kinematics_hash(self) -> str:
        return self.calibration.hash

    def recording(self) -> dict:
        """The ``recording.*`` keys that map this tracker's poses onto the robot's base -> tool0 and
        clock: ``base_offset``, ``tcp_offset``, ``time_offset_s``."""
        return {"base_offset": _pose(self.registration), "tcp_offset": _pose(self.marker),
                "time_offset_s": self.time_offset_s}

    def commissioned_robot(self):
        """The commissioned arm: ``load_robot(self.robot, calibration=self.calibration)``."""
        from ur10fd.sim.robot import load_robot

        return load_robot(self.robot, calibration=self.calibration)

    def robot_time(self, t_tracker_s):
        """The robot times of tracker stamps: ``t - time_offset_s``."""
        return t_tracker_s - self.time_offset_s

    def base_tool0(self, T_tracker_marker: torch.Tensor) -> torch.Tensor:
        """(N, 4, 4) the tracker's poses of the marker -> ``T_base_tool0 = registration @ T @ inverse(marker)``."""
        from ur10fd.sim.rotations import invert_pose

        B = torch.from_numpy(self.registration).to(T_tracker_marker.dtype)
        M = torch.from_numpy(self.marker).to(T_tracker_marker.dtype)
        return B @ T_tracker_marker @ invert_pose(M)


def _rigid(source, key: str, value) -> np.ndarray:
    M = np.asarray(value, dtype=np.float64) if isinstance(value, list) else None
    if M is None or M.shape != (4, 4) or not np.isfinite(M).all():
        raise CommissioningFileError(source, f"{key}.matrix must be a 4 x 4 matrix of finite numbers")
    R = M[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0 or np.abs(M[3] - [0, 0, 0, 1]).max() > 0:
        raise CommissioningFileError(source, f"{key}.matrix is not a rigid transform (its rotation is not orthonormal "
                                             "with det +1, or its last row is not 0 0 0 1)")
    return M


def load_commissioning(path, robot=None) -> CommissioningFile:
    """``commissioning.yaml`` at ``path``, checked; with ``robot`` (a UR model's name or a
    :class:`~ur10fd.sim.robot.Robot`): refused unless it is that model's, and (a Robot) unless the
    robot's kinematics are the ones it started from or the commissioned ones. One-line
    :class:`CommissioningFileError` otherwise."""
    import yaml

    p = Path(path)
    if not p.is_file():
        raise CommissioningFileError(p, "the commissioning file does not exist")
    try:
        data = yaml.safe_load(p.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise CommissioningFileError(p, f"cannot be read ({type(exc).__name__}: {exc})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise CommissioningFileError(p, f"not valid YAML ({getattr(exc, 'problem', None) or type(exc).__name__}{where})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CommissioningFileError(p, f"not a ur10fd commissioning file (format: {got!r}, expected {FORMAT}; "
                                        "python -m ur10fd.commission writes one)")
    missing = [k for k in ("robot", "kinematics", "registration", "marker", "time_offset_s", "prior_kinematics_hash")
               if k not in data]
    if missing:
        raise CommissioningFileError(p, f"missing {', '.join(missing)}")
    model = data["robot"]
    if model not in UR_ARMS:
        raise CommissioningFileError(p, f"robot: {model!r} is not a UR arm ({', '.join(UR_ARMS)})")
    try:
        cal = parse_calibration({"kinematics": data["kinematics"]}, p)
        cal = Calibration(cal.origins, cal.hash, p)
        check_calibration(cal, model)
    except CalibrationError as exc:
        raise CommissioningFileError(p, exc.reason) from None
    if cal.hash != content_hash(cal.origins):
        raise CommissioningFileError(p, f"kinematics.hash {cal.hash} is not its origins' (edited by hand?): "
                                        "commission again")
    tau = data["time_offset_s"]
    if isinstance(tau, bool) or not isinstance(tau, (int, float)) or not math.isfinite(tau):
        raise CommissioningFileError(p, f"time_offset_s must be a number of seconds, got {tau!r}")
    parts = {}
    for key in ("registration", "marker"):
        node = data[key]
        if not isinstance(node, dict) or "matrix" not in node:
            raise CommissioningFileError(p, f"{key} must have a matrix (4 x 4)")
        parts[key] = _rigid(p, key, node["matrix"])
    out = CommissioningFile(model, cal, parts["registration"], parts["marker"], float(tau),
                            str(data["prior_kinematics_hash"]), p, data)
    if robot is not None:
        check_commissioning_robot(out, robot)
    return out


def check_commissioning_robot(cf: CommissioningFile, robot) -> None:
    """Refuse (one line) a commissioning of another model, or (a Robot) of another arm: the robot's
    kinematics must be the ones the commissioning started from or the commissioned ones."""
    from ur10fd.sim.robot import Robot

    model = robot.name if isinstance(robot, Robot) else str(robot)
    where = cf.source or "commissioning"
    if model != cf.robot:
        raise CommissioningFileError(where, f"this is a {cf.robot}'s commissioning, not a {model}'s (robot={cf.robot})")
    if isinstance(robot, Robot) and robot.kinematics_hash not in (cf.prior_kinematics_hash, cf.kinematics_hash):
        raise CommissioningFileError(
            where, f"this commissioning started from kinematics {cf.prior_kinematics_hash} (and made "
                   f"{cf.kinematics_hash}), but the robot's are {robot.kinematics_hash}: it is another arm's (or another "
                   "calibration's); commission this arm, or load the calibration it started from")


__all__ = ["commission", "load_commissioning", "CommissioningRun", "CommissioningFile", "CommissioningFileError",
           "CommissioningError", "CommissioningOptions"]
