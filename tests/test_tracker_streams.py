"""Two streams (issue 24, item 2): the joints from the robot, the pose from a tracker's own file.

The joints interpolated at the tracker's times (to the linear-interpolation bound on a smooth
motion), never extrapolated nor across a joint gap (dropped, counted), the clock offset's sign,
``actual_q`` the default with a tracker, one-line refusals, ROS 2 bags on either side, and the
monitor on a simulated healthy and faulty arm deciding as on the scenario itself."""

from pathlib import Path

import numpy as np
import pytest
import torch

from ur10fd.config.compose import compose_config
from ur10fd.config.monitor import validate
from ur10fd.io.robot_log import read_log
from ur10fd.io.tracker import (
    BEFORE,
    IN_GAP,
    KEPT,
    TrackedLog,
    TrackerSpec,
    align,
    interpolate_joints,
    read_joints,
    read_streams,
    simulate_streams,
)
from ur10fd.jobs.monitoring import run_monitor
from ur10fd.online import read_trace_csv
from ur10fd.sim.faults import FaultSpec
from ur10fd.sim.plant import Plant
from ur10fd.sim.rotations import invert_pose, pose_vector_to_matrix
from ur10fd.sim.trajectory import make_trajectory

T0 = 1000.0  # the robot's clock at the motion's start (a controller's time since boot)
TRACKER_IN_BASE = (1.6, -0.9, 0.25, 0.1, -0.2, 2.6)
MARKER = (0.02, -0.03, 0.06, 0.3, 0.0, 0.5)


# ---- a smooth motion of known second derivative, written by hand -------------------------------------------------
AMP = np.array([0.4, 0.3, 0.35, 0.5, 0.6, 0.7])  # rad
OMEGA = np.array([1.1, 1.7, 2.3, 2.9, 3.1, 3.7])  # rad/s
PHASE = np.array([0.1, 0.7, 1.3, 1.9, 2.5, 3.1])
CENTRE = np.array([0.0, -1.6, 1.6, -1.5, 1.5, 0.0])


def smooth_q(t):
    """q_j(t) = c_j + a_j sin(w_j t + p_j): |q_j''| <= a_j w_j^2."""
    t = np.asarray(t, dtype=np.float64)[:, None]
    return CENTRE + AMP * np.sin(OMEGA * t + PHASE)


def write_csv(path: Path, cols, rows) -> Path:
    path.write_text(",".join(cols) + "\n" + "".join(",".join(format(float(v), ".17g") for v in r) + "\n"
                                                  for r in rows))
    return path


def write_joints(path: Path, t, q) -> Path:
    cols = ["timestamp"] + [f"actual_q_{j}" for j in range(6)] + [f"target_q_{j}" for j in range(6)]
    return write_csv(path, cols, np.concatenate((t[:, None], q, q), 1))


def write_tracker(path: Path, stamps, T_tracker_marker, unit_per_m=1000.0) -> Path:
    """A tracker file: time, x y z (mm) and a w-first quaternion of the marker in the tracker's frame."""
    from pytorch_kinematics.transforms import matrix_to_quaternion

    quat = matrix_to_quaternion(T_tracker_marker[:, :3, :3]).numpy()
    pos = T_tracker_marker[:, :3, 3].numpy() * unit_per_m
    return write_csv(path, ["time", "x", "y", "z", "qw", "qx", "qy", "qz"],
                     np.concatenate((np.asarray(stamps)[:, None], pos, quat), 1))


def to_tracker(T_base_tool0):
    """The marker's pose in the tracker's frame: inverse(tracker_in_base) @ T @ marker_in_tool0."""
    B = pose_vector_to_matrix(torch.tensor(TRACKER_IN_BASE, dtype=torch.float64))
    M = pose_vector_to_matrix(torch.tensor(MARKER, dtype=torch.float64))
    return invert_pose(B) @ T_base_tool0 @ M


FMT = {"pose_columns": ["x", "y", "z", "qw", "qx", "qy", "qz"], "pose_format": "quat_wxyz", "position_unit": "mm",
       "base_offset": list(TRACKER_IN_BASE), "tcp_offset": list(MARKER)}


def fmt(pose_log, **kw):
    return {**FMT, "pose_log": str(pose_log), **kw}


def smooth_streams(tmp_path, robot, joints_hz=125.0, tracker_hz=120.0, offset_s=0.0, span=(0.0, 4.0),
                   tracker_span=None, gap=None):
    """A joints log of the smooth motion at joints_hz (rows inside ``gap`` left out) and a tracker
    file of its exact poses at tracker_hz on a clock ``offset_s`` ahead, over ``tracker_span``."""
    h = 1.0 / joints_hz
    t_j = span[0] + h * np.arange(int(round((span[1] - span[0]) / h)) + 1)
    if gap is not None:
        t_j = t_j[(t_j <= gap[0]) | (t_j >= gap[1])]
    lo, hi = tracker_span or span
    t_r = lo + 0.0031 + np.arange(int((hi - lo - 0.0031) * tracker_hz) + 1) / tracker_hz  # robot times, off the joints' grid
    T = robot.fk(torch.from_numpy(smooth_q(t_r)))
    jp = write_joints(tmp_path / "joints.csv", T0 + t_j, smooth_q(t_j))
    tp = write_tracker(tmp_path / "tracker.csv", T0 + t_r + offset_s, to_tracker(T))
    return jp, tp, t_j, t_r


# ---- interpolation ---------------------------------------------------------------------------------------------
def test_interpolation_is_exact_to_the_cubic_bound_on_a_smooth_motion(tmp_path, robot):
    """Joints at 125 Hz interpolated at a 120 Hz tracker's times: each joint within the cubic
    Hermite's bound (ur10fd.sim.interpolation: ``(8/81) h^3 max|q^(3)| + h^4/384 max|q^(4)|``,
    ``|q^(n)| <= a w^n``) of the motion itself, far below the linear rule's ``h^2/8 max|q''|``
    (which a linear interpolation does reach); on a joint sample's own time, that sample exactly.
    The tracker's poses map back onto the FK of the interpolated joints to the bound's size."""
    hz = 125.0
    h = 1 / hz
    jp, tp, t_j, t_r = smooth_streams(tmp_path, robot, joints_hz=hz)
    rec = read_log(jp, fmt(tp), robot=robot)
    assert isinstance(rec, TrackedLog) and len(rec) == len(t_r)  # every tracker sample inside the joints' span
    t = rec.t_s.numpy() - T0
    err = np.abs(rec.q_cmd_rad.numpy() - smooth_q(t)).max(0)
    bound = 8 / 81 * h ** 3 * AMP * OMEGA ** 3 + h ** 4 / 384 * AMP * OMEGA ** 4
    linear = h ** 2 / 8 * AMP * OMEGA ** 2
    assert np.all(err <= bound + 1e-12), (err, bound)
    assert np.all(bound < 0.1 * linear)  # the cubic bound is a tenth of the linear one here ...
    lin = np.interp(t, t_j, smooth_q(t_j)[:, 5])  # ... and the linear rule does reach its own
    assert np.abs(lin - smooth_q(t)[:, 5]).max() > 0.3 * linear[5] > err[5]
    # a time on a joint sample takes that sample exactly
    q, qd, status = interpolate_joints(t_j, smooth_q(t_j), t_j[[0, 7, -1]])
    assert np.array_equal(q, smooth_q(t_j)[[0, 7, -1]]) and np.all(status == KEPT)
    # the velocity: the Hermite's derivative, within its tangents' error h^2/3 max|q^(3)| and its own O(h^2)
    assert np.allclose(rec.qd_rad_s.numpy(), AMP * OMEGA * np.cos(OMEGA * t[:, None] + PHASE),
                       atol=(h ** 2 * AMP * OMEGA ** 3).max())
    # the poses: the tracker's, mapped to base -> tool0, against the FK of the interpolated joints
    d = torch.linalg.vector_norm(robot.fk(rec.q_cmd_rad)[:, :3, 3] - rec.pose[:, :3, 3], dim=-1)
    assert float(d.max()) < 1.5 * 1.3 * bound.sum() + 1e-9  # reach x the joints' errors, summed


def test_no_extrapolation_and_no_interpolation_across_a_joint_gap(tmp_path, robot):
    """A tracker that starts before the joints, ends after them, and runs through a 0.3 s gap of
    the joint stream: exactly those samples are dropped (counted by an independent rule: robot time
    before the first joint sample, after the last, strictly inside the gap), said in one note; the
    samples kept lie within the joints' span and outside the gap, which stays a gap of the log."""
    gap = (2.0, 2.3)
    jp, tp, t_j, t_r = smooth_streams(tmp_path, robot, span=(0.0, 4.0), tracker_span=(-0.25, 4.2), gap=gap)
    rec = read_log(jp, fmt(tp), robot=robot)
    g_lo, g_hi = t_j[t_j <= gap[0]].max(), t_j[t_j >= gap[1]].min()
    before, after = int((t_r < t_j[0]).sum()), int((t_r > t_j[-1]).sum())
    inside = int(((t_r > g_lo) & (t_r < g_hi)).sum())
    assert before > 0 and after > 0 and inside > 0
    assert (rec.dropped_before, rec.dropped_after, rec.dropped_in_gaps) == (before, after, inside)
    assert len(rec) == len(t_r) - before - after - inside
    t = rec.t_s.numpy() - T0
    assert t.min() >= t_j[0] and t.max() <= t_j[-1] and not np.any((t > g_lo) & (t < g_hi))
    (note,) = rec.notes
    assert "\n" not in note and f"{before + after + inside} of {len(t_r)} tracker samples" in note
    assert f"{before} before" in note and f"{after} after" in note and f"{inside} inside 1 gap(s)" in note
    assert any(g.t_before_s - T0 <= g_lo + 1e-9 and g.t_after_s - T0 >= g_hi - 1e-9 for g in rec.gaps)
    assert rec.streams["dropped_in_gaps"] == inside and rec.streams["joints"]["gaps"] == 1
    # the rule itself: the statuses of interpolate_joints
    gap_after = np.diff(t_j) > 5 * np.median(np.diff(t_j))
    _, _, status = interpolate_joints(t_j, smooth_q(t_j), t_r, gap_after)
    assert int((status == BEFORE).sum()) == before and int((status == IN_GAP).sum()) == inside


# ---- the clock offset ------------------------------------------------------------------------------------------
def test_the_clock_offset_has_the_documented_sign(tmp_path, robot):
    """A tracker whose clock is 40 ms ahead of the robot's (its stamp t = robot time + 0.04):
    read with recording.time_offset_s=0.04 the log's times are the robot's (stamp - 0.04) and
    the poses sit on the FK of the joints to the interpolation bound; with 0 or -0.04 they are
    a speed x 40 ms (or 80 ms) off."""
    offset = 0.04
    jp, tp, t_j, t_r = smooth_streams(tmp_path, robot, offset_s=offset, tracker_span=(0.1, 3.9))

    def residual(off):
        rec = read_log(jp, fmt(tp, time_offset_s=off), robot=robot)
        d = torch.linalg.vector_norm(robot.fk(rec.q_cmd_rad)[:, :3, 3] - rec.pose[:, :3, 3], dim=-1)
        return rec, float(d.median())

    rec, right = residual(offset)
    assert np.allclose(rec.t_s.numpy(), rec.tracker_t_s.numpy() - offset, rtol=0, atol=1e-12)
    assert np.allclose(rec.t_s.numpy() - T0, t_r, rtol=0, atol=1e-9) and rec.time_offset_s == offset
    _, none = residual(0.0)
    _, wrong = residual(-offset)
    bound = (1 / 125) ** 2 / 8 * (AMP * OMEGA ** 2).sum() * 1.3
    assert right < bound and none > 10 * bound and wrong > 1.5 * none, (right, none, wrong, bound)
    assert rec.streams["time_offset_s"] == offset and rec.streams["clock"].startswith("robot")


def test_the_streams_as_read_align_again_under_another_offset_or_mapping(tmp_path, robot):
    """What commissioning builds on: a TrackedLog keeps both streams as read; align() of them
    under another clock offset gives what reading with that offset gives, with (4, 4) transforms
    as with pose vectors; tracker.pose[tracker_index] are the kept samples' raw poses."""
    jp, tp, t_j, t_r = smooth_streams(tmp_path, robot, offset_s=0.02, tracker_span=(0.1, 3.9))
    rec = read_log(jp, fmt(tp), robot=robot)  # read with offset 0
    again = read_log(jp, fmt(tp, time_offset_s=0.02), robot=robot)
    B = pose_vector_to_matrix(torch.tensor(TRACKER_IN_BASE, dtype=torch.float64))
    M = pose_vector_to_matrix(torch.tensor(MARKER, dtype=torch.float64))
    re = align(rec.joints, rec.tracker, 0.02, B, M, robot=robot)
    assert torch.equal(re.t_s, again.t_s) and torch.allclose(re.q_cmd_rad, again.q_cmd_rad, atol=1e-15)
    assert torch.allclose(re.pose, again.pose, atol=1e-12)
    assert np.allclose(re.base_offset, TRACKER_IN_BASE, atol=1e-12) and np.allclose(re.tcp_offset, MARKER, atol=1e-12)
    raw = re.tracker.pose[re.tracker_index]
    assert torch.allclose(B @ raw @ invert_pose(M), re.pose, atol=1e-12)
    skew = B.clone()
    skew[:3, :3] *= 2
    with pytest.raises(ValueError, match=r"^base_offset is not a rigid transform: its rotation part is not orthonormal"):
        align(rec.joints, rec.tracker, 0.02, skew, M)


# ---- actual_q by default ---------------------------------------------------------------------------------------
def test_actual_q_is_the_default_with_a_tracker(tmp_path, robot):
    """simulate_streams with a 12 ms servo lag: with a tracker the joints are actual_q (the
    encoders, what the arm did: the poses fit them), recording.joints=target_q reads the commanded
    ones (a lag x speed off); without a tracker a log still reads target_q (recording.q_columns)."""
    plant = Plant(robot, FaultSpec(offset_deg=0.0))
    traj = make_trajectory("linear", duration_s=2.0)
    lag = 0.012
    sim = simulate_streams(tmp_path / "j.csv", tmp_path / "t.csv", plant, traj, 125, 0,
                           TrackerSpec(rate_hz=100.0, start_s=0.05, end_s=1.95), servo_lag_s=lag, t0_s=T0)
    rec = read_log(sim.joints_path, sim.recording(), robot=robot)
    same = read_streams(sim.joints_path, sim.tracker_path, sim.recording(), robot=robot)  # the Python API
    assert torch.equal(same.q_cmd_rad, rec.q_cmd_rad) and torch.equal(same.pose, rec.pose)
    t = rec.t_s - T0
    assert rec.joint_source == "actual_q" and rec.streams["joints"]["source"] == "actual_q"
    assert torch.allclose(rec.q_cmd_rad, traj.q_rad(t - lag), atol=1e-12)  # linear motion: linear interpolation is exact
    d = torch.linalg.vector_norm(robot.fk(rec.q_cmd_rad)[:, :3, 3] - rec.pose[:, :3, 3], dim=-1)
    tq = read_log(sim.joints_path, {**sim.recording(), "joints": "target_q"}, robot=robot)
    assert tq.joint_source == "target_q" and torch.allclose(tq.q_cmd_rad, traj.q_rad(t), atol=1e-12)
    d_target = torch.linalg.vector_norm(robot.fk(tq.q_cmd_rad)[:, :3, 3] - tq.pose[:, :3, 3], dim=-1)
    speed = float(torch.linalg.vector_norm(robot.fk(traj.q_rad(t + 1e-3))[:, :3, 3]
                                           - robot.fk(traj.q_rad(t))[:, :3, 3], dim=-1).median()) / 1e-3
    assert float(d.max()) < 1e-9 and float(d_target.median()) == pytest.approx(speed * lag, rel=0.05)
    single = read_log(sim.joints_path, robot=robot)  # the robot's own log alone: target_q and actual_TCP_pose
    assert torch.allclose(single.q_cmd_rad, traj.q_rad(single.t_s - T0), atol=1e-12)
    assert read_joints(sim.joints_path, {"joints": "actual_q"}).source == "actual_q"


# ---- refusals --------------------------------------------------------------------------------------------------
@pytest.fixture
def files(tmp_path, robot):
    plant = Plant(robot, FaultSpec(offset_deg=0.0))
    return simulate_streams(tmp_path / "joints.csv", tmp_path / "tracker.csv", plant,
                            make_trajectory("linear", duration_s=1.0), 125, 0,
                            TrackerSpec(start_s=0.01, end_s=0.99), t0_s=T0)


def _edit(path: Path, fn) -> Path:
    lines = path.read_text().splitlines()
    path.write_text("\n".join(fn(lines)) + "\n")
    return path


def _swap_times(lines):
    a, b = lines[5].split(","), lines[6].split(",")
    a[0], b[0] = b[0], a[0]
    lines[5], lines[6] = ",".join(a), ",".join(b)
    return lines


READ_REFUSALS = [
    ({"pose_time_column": "stamp"}, None, "tracker.csv: line 1 (header, comma-separated): missing column(s) stamp; "
                                          "found 8 column(s): time, x, y, z, qw, qx, qy, qz; set "
                                          "recording.pose_time_column and recording.pose_columns"),
    ({"pose_columns": "trk"}, None, "missing column(s) trk_0, trk_1"),
    ({"pose_columns": ["x", "y", "z", "qw"]}, None, "recording.pose_columns=['x', 'y', 'z', 'qw'] is not allowed with "
                                                    "recording.pose_format=quat_wxyz: must be a column prefix"),
    ({"time_offset_s": 100.0}, None, "the streams do not overlap: the tracker's samples span robot time 900.01"),
    ({"time_offset_s": float("nan")}, None, "recording.time_offset_s=nan is not allowed"),
    ({"joints": "q_meas"}, None, "recording.joints='q_meas' is not allowed: must be one of actual_q, target_q"),
    ({"joints": "target_q", "q_columns": "actual_q"}, None, "recording.joints=target_q and recording.q_columns="
                                                            "actual_q disagree"),
    ({"time_column": "time"}, None, "joints.csv: line 1 (header, comma-separated): missing column(s) time"),
    ({}, _swap_times, "tracker.csv: line 7, column 'time': time 1000.04333333333"),
    ({"pose_time_unit": "ms"}, None, "but a tracker is sampled at 1 Hz .. 10 kHz (motion capture and laser trackers"),
    ({"position_unit": "m"}, None, "the marker maps to"),
    ({"base_offset": [0.0] * 6, "tcp_offset": [0.0] * 6}, None, "the measured positions are a median"),
]


@pytest.mark.parametrize("change, edit, message", READ_REFUSALS)
def test_bad_tracker_input_is_refused_in_one_line(files, robot, change, edit, message):
    """Each bad tracker input or key: one ValueError line naming the value (and the key or the
    file and line), before the monitor streams."""
    if edit is not None:
        _edit(files.tracker_path, edit)
    with pytest.raises(ValueError) as err:
        read_log(files.joints_path, {**files.recording(), **change}, robot=robot)
    msg = str(err.value)
    assert "\n" not in msg and message in msg, msg


def test_the_overlap_refusal_says_which_offset_would_align_them(files, robot):
    with pytest.raises(ValueError) as err:
        read_log(files.joints_path, {**files.recording(), "time_offset_s": -7200.0}, robot=robot)
    msg = str(err.value)
    assert "recording.time_offset_s=-7200" in msg and "(if both started together: about 0.01)" in msg, msg


@pytest.mark.parametrize("extra, message", [
    (["recording.pose_log=nowhere.csv"], "recording.pose_log='nowhere.csv' is not allowed: must be an existing "
                                         "tracker file"),
    (["recording.joints=encoders"], "recording.joints='encoders' is not allowed: must be one of actual_q"),
    (["recording.pose_time_unit=min"], "recording.pose_time_unit='min' is not allowed"),
    (["recording.pose_columns=[x,y,z]"], "recording.pose_columns=['x', 'y', 'z'] is not allowed"),
    (["recording.time_offset_s=1e9"], "recording.time_offset_s=1000000000.0 is not allowed"),
])
def test_bad_monitor_keys_are_refused_before_any_work(files, extra, message):
    ov = ["checkpoint=study", f"log={files.joints_path}", *extra]
    with pytest.raises(ValueError) as err:
        validate(compose_config("monitor", ov))
    assert "\n" not in str(err.value) and message in str(err.value), str(err.value)


def test_a_tracker_without_a_log_is_refused(files):
    with pytest.raises(ValueError) as err:
        validate(compose_config("monitor", ["checkpoint=study", f"recording.pose_log={files.tracker_path}"]))
    assert "is not allowed: must be given with log=" in str(err.value) and "\n" not in str(err.value)


# ---- ROS 2 bags on either side ---------------------------------------------------------------------------------
def test_bags_give_the_joints_and_the_tracker_poses_as_csv_files_do(tmp_path, robot):
    """The joints from a bag's /joint_states and the poses from a tracker's PoseStamped topic (its
    own frame, its own bag) align as the CSV files of the same streams do; recording.joints=target_q
    with a bag's joints is refused (a JointState holds the encoders')."""
    pytest.importorskip("rosbags")
    from ur10fd.io.rosbag import write_bag

    jp, tp, t_j, t_r = smooth_streams(tmp_path, robot, span=(0.0, 2.0), tracker_span=(0.0, 2.0))
    csv = read_log(jp, fmt(tp), robot=robot)
    qj = torch.from_numpy(smooth_q(t_j))
    qr = torch.from_numpy(smooth_q(t_r))
    T_r = to_tracker(robot.fk(qr))
    jbag = write_bag(tmp_path / "robot_bag", T0 + torch.from_numpy(t_j), qj, robot.fk(qj), robot.joint_names)
    tbag = write_bag(tmp_path / "tracker_bag", T0 + torch.from_numpy(t_r), qr, T_r, robot.joint_names,
                     pose_topic="/tracker/pose", parent_frame="tracker")
    bag = {"pose_topic": "/tracker/pose", "parent_frame": "tracker"}
    for log, pose_log in ((jbag, tp), (jbag, tbag), (jp, tbag)):
        rec = read_log(log, {**fmt(pose_log), "bag": bag}, robot=robot)
        assert len(rec) == len(csv) and torch.allclose(rec.t_s, csv.t_s, atol=1e-8)
        assert torch.allclose(rec.q_cmd_rad, csv.q_cmd_rad, atol=1e-8) and torch.allclose(rec.pose, csv.pose, atol=1e-8)
    with pytest.raises(ValueError, match=r"^recording.joints=target_q is not allowed with the ROS 2 bag .*actual_q"):
        read_log(jbag, {**fmt(tp), "joints": "target_q"}, robot=robot)
    with pytest.raises(ValueError, match=r"frame 'tracker' is not recording.bag.parent_frame='base'"):
        read_log(jbag, fmt(tbag, bag={"pose_topic": "/tracker/pose"}), robot=robot)


# ---- the monitor, end to end -----------------------------------------------------------------------------------
#: The tolerance of "the same decisions": the decided joints exactly, the decision's accuracy within 2 points and the
#: detection delay within 3 tracker periods (25 ms at 120 Hz) of the scenario's at the same rate.
ACCURACY_TOL, DELAY_TOL_S = 0.02, 0.025


@pytest.mark.parametrize("joint", [0, 3])
def test_the_monitor_on_two_streams_decides_as_on_the_scenario(tmp_path, robot, joint):
    """``log=joints.csv recording.pose_log=tracker.csv``: a simulated arm (healthy, or 0.5 deg on
    joint 3 from 2 s) with a tracker 2 m away, a marker 7 cm off the flange, 0.05 mm / 0.01 deg
    noise, 120 Hz, a clock 37 ms ahead, a 0.2 s dropout, an 8 ms servo lag, starting before and
    ending after the joints: the study's model decides the same faulty joints as on the scenario
    itself at 120 Hz, its accuracy and delay within the tolerance; trace.csv holds the tracker's
    samples kept, summary.json the streams and the dropped samples' note."""
    onset = 2.0
    plant = Plant(robot, FaultSpec(offset_deg=0.5, onset_s=onset))
    tracker = TrackerSpec(time_offset_s=0.037, start_s=-0.1, end_s=5.1, position_noise_mm=0.05,
                          orientation_noise_deg=0.01, dropouts_s=[(1.0, 1.2)], seed=joint)
    sim = simulate_streams(tmp_path / "joints.csv", tmp_path / "tracker.csv", plant, make_trajectory("linear"), 125,
                           joint, tracker, servo_lag_s=0.008, t0_s=T0)
    ov = ["checkpoint=study", "scopes=false", "recording.labelled=true", f"joint={joint}", f"onset_s={onset}",
          *sim.overrides()]
    s = run_monitor(compose_config("monitor", ov), tmp_path / "log", ov)
    ref_ov = ["checkpoint=study", "scopes=false", f"joint={joint}", f"onset_s={onset}", "freq=120"]
    ref = run_monitor(compose_config("monitor", ref_ov), tmp_path / "scenario", ref_ov)
    assert s["finding"]["decided"] == ref["finding"]["decided"] == ("fault" if joint else "no_fault")
    assert s["finding"]["faulty_joints"] == ref["finding"]["faulty_joints"] == ([joint] if joint else [])
    assert abs(s["accuracy_decision"] - ref["accuracy_decision"]) <= ACCURACY_TOL
    assert s["false_alarms"]["decision_events"] == ref["false_alarms"]["decision_events"] == 0
    if joint:
        assert abs(s["detection_decision"]["delay_s"] - ref["detection_decision"]["delay_s"]) <= DELAY_TOL_S
    st = s["streams"]
    assert st["joints"]["source"] == "actual_q" and st["time_offset_s"] == 0.037
    assert st["kept"] == len(read_trace_csv(tmp_path / "log" / "trace.csv")["t_s"]) == s["n_samples"]
    assert st["dropped_before"] > 0 and st["dropped_after"] > 0 and s["sample_hz"] == pytest.approx(120.0)
    assert len(s["notes"]) == 1 and "tracker samples of tracker.csv dropped" in s["notes"][0]
    grid = -0.1 + np.arange(625) / 120  # the tracker's robot times; the dropout leaves a hole from one side to the other
    hole = grid[grid > 1.2].min() - grid[grid < 1.0].max()
    assert len(s["gaps"]) == 1 and s["gaps"][0]["length_s"] == pytest.approx(hole, abs=1e-9)
