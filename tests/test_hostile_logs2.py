"""Hostile logs and bags, second round (issue 23: D7, D8, D10 on the log side, D16, D17): a bag's
rows are counted as read, not as its metadata.yaml claims; a gripper's own JointState on
/joint_states is skipped and said; joints in degrees or far out of range, and joints whose FK is
far from the measured pose, are refused by the CSV and bag readers and the monitor with the rules
of ur10fd._checks (one home, the ones diagnose() applies); a labelled log's onset is checked
against the log's own span; docs/monitor.md says what the code does after a gap."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
import torch

from ur10fd import _checks
from ur10fd.io import robot_log
from ur10fd.io.robot_log import read_log, simulate_log
from ur10fd.io.rosbag import JOINT_STATE, POSE_STAMPED, read_bag, simulate_bag, write_bag
from ur10fd.sim.dh import UR_JOINT_NAMES
from ur10fd.sim.faults import FaultSpec
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

REPO = Path(__file__).resolve().parent.parent
HZ = 50
POSE = {"bag": {"pose_topic": "/tcp_pose_broadcaster/pose"}}  # write_bag's PoseStamped topic
GRIPPER = ["finger_joint", "left_inner_knuckle_joint"]


def one_line_error(fn, *args, **kw) -> str:
    with pytest.raises(ValueError) as err:
        fn(*args, **kw)
    msg = str(err.value)
    assert type(err.value) is ValueError and msg and "\n" not in msg and "\r" not in msg, msg
    return msg


@pytest.fixture(scope="module")
def scene(robot):
    return Plant(robot, FaultSpec(offset_deg=0.5)), make_trajectory("linear", duration_s=0.5)


@pytest.fixture(scope="module")
def good(tmp_path_factory, scene):
    """A good CSV log (25 samples) and its RobotLog."""
    plant, traj = scene
    path = simulate_log(tmp_path_factory.mktemp("good") / "good.csv", plant, traj, HZ, 3)
    return path, read_log(path)


def _rewrite(path: Path, change, out: Path) -> Path:
    """The CSV log with ``change(k, row: dict column -> float)`` applied to every data row."""
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    rows = [lines[0]]
    for k, ln in enumerate(lines[1:]):
        row = dict(zip(head, (float(v) for v in ln.split(","))))
        change(k, row)
        rows.append(",".join(format(row[c], ".17g") for c in head))
    out.write_text("\n".join(rows) + "\n")
    return out


def _first_outside(q: torch.Tensor, bound: float) -> tuple[int, int]:
    k = int((q.abs() > bound).any(1).nonzero()[0])
    return k, int((q[k].abs() > bound).nonzero()[0])


# ---- D7: a bag's rows are counted as read -----------------------------------------------------
def _under_claim(bag: Path, claim: int) -> None:
    """Rewrite the bag's metadata.yaml so that each topic claims ``claim`` messages."""
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    text = re.sub(r"(topics_with_message_count:.*)", lambda m: re.sub(r"message_count: \d+", f"message_count: {claim}",
                                                                       m.group(1)), text, flags=re.S)
    meta.write_text(text)


def test_bag_rows_are_counted_as_read_not_as_metadata_claims(tmp_path, scene, monkeypatch):
    from rosbags.rosbag2 import Reader

    plant, traj = scene
    bag = simulate_bag(tmp_path / "b", plant, traj, HZ, 3)
    n = len(read_bag(bag, fmt=POSE))
    _under_claim(bag, 2)
    with Reader(bag) as r:  # the storage believes the claim: the test bag under-claims
        assert sorted(c.msgcount for c in r.connections) == [2, 2]
    monkeypatch.setattr(robot_log, "MAX_ROWS", n)  # at the bound: read
    assert len(read_bag(bag, fmt=POSE)) == n
    monkeypatch.setattr(robot_log, "MAX_ROWS", n - 5)  # over it: refused where the count passes it, in one line
    msg = one_line_error(read_bag, bag, fmt=POSE)
    assert msg.startswith(f"{bag}: topic /joint_states, message {n - 4}: more than {n - 5} messages "
                          f"(ur10fd.io.robot_log.MAX_ROWS; the bag's metadata counts 2 messages): split the bag"), msg
    # an honest claim over the bound is still refused before reading
    monkeypatch.setattr(robot_log, "MAX_ROWS", 1)
    assert "messages by the bag's metadata, more than 1" in one_line_error(read_bag, bag, fmt=POSE)


# ---- D8: a gripper's JointState on /joint_states ----------------------------------------------
def _gripper_bag(path: Path, rec, with_gripper=True, arm_extra=(), partial=None) -> Path:
    """A bag of ``rec`` (a RobotLog: joints and PoseStamped per sample) with, if ``with_gripper``,
    the gripper's own JointState (its joints only) 1 ms after each arm message on the same topic;
    ``arm_extra``: samples whose arm message also names the gripper's joints; ``partial``: a sample
    whose arm message names only the first three arm joints."""
    from pytorch_kinematics.transforms import matrix_to_quaternion
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    ty = ts.types

    def hdr(ns, frame=""):
        return ty["std_msgs/msg/Header"](stamp=ty["builtin_interfaces/msg/Time"](sec=ns // 10 ** 9,
                                                                                  nanosec=ns % 10 ** 9), frame_id=frame)

    def joint_state(ns, names, pos):
        pos = np.asarray(pos, dtype=np.float64)
        return ts.serialize_cdr(ty[JOINT_STATE](header=hdr(ns), name=list(names), position=pos,
                                                velocity=np.zeros(len(pos)), effort=np.zeros(len(pos))), JOINT_STATE)

    stamps = [int(v) for v in np.rint(rec.t_s.numpy() * 1e9)]
    quat = matrix_to_quaternion(rec.pose[:, :3, :3]).numpy()  # w x y z
    recv = 10 ** 9
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        cj = w.add_connection("/joint_states", JOINT_STATE, typestore=ts)
        cp = w.add_connection("/tcp_pose_broadcaster/pose", POSE_STAMPED, typestore=ts)
        for k, ns in enumerate(stamps):
            q = rec.q_cmd_rad[k].tolist()
            names = list(UR_JOINT_NAMES)
            if k in arm_extra:
                names, q = names + GRIPPER, q + [0.3, 0.3]
            if k == partial:
                names, q = names[:3], q[:3]
            w.write(cj, recv, joint_state(ns, names, q))
            if with_gripper:
                w.write(cj, recv + 1, joint_state(ns + 1_000_000, GRIPPER, [0.4, 0.4]))
            x, y, z = (float(v) for v in rec.pose[k, :3, 3])
            qw, qx, qy, qz = (float(v) for v in quat[k])
            pose = ty["geometry_msgs/msg/Pose"](position=ty["geometry_msgs/msg/Point"](x=x, y=y, z=z),
                                                orientation=ty["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))
            w.write(cp, recv + 2, ts.serialize_cdr(ty[POSE_STAMPED](header=hdr(ns, "base"), pose=pose), POSE_STAMPED))
            recv += 10_000_000
    return path


def test_a_grippers_joint_states_are_skipped_counted_and_said(tmp_path, good, robot, caplog):
    _, rec = good
    plain = read_bag(_gripper_bag(tmp_path / "plain", rec, with_gripper=False), fmt=POSE, robot=robot)
    assert plain.skipped_joint_messages == 0 and plain.notes == []
    bag = _gripper_bag(tmp_path / "gripper", rec, arm_extra={3, 4})  # two arm messages name the gripper too
    got = read_bag(bag, fmt=POSE, robot=robot)
    for a in ("t_s", "q_cmd_rad", "pose"):
        torch.testing.assert_close(getattr(got, a), getattr(plain, a), rtol=0, atol=0)
    assert got.dropped == 0 and got.columns == list(UR_JOINT_NAMES)
    n = len(rec)
    assert got.skipped_joint_messages == n  # one gripper message per sample
    assert len(got.notes) == 1 and got.notes[0].startswith(f"{n} of {2 * n} JointState messages on /joint_states name "
                                                           f"none of the arm's joints (the first, message 2: "
                                                           f"{', '.join(GRIPPER)}): skipped"), got.notes
    assert got.notes[0] in caplog.text
    # a message naming some of the arm's joints but not all is still refused, naming it
    msg = one_line_error(read_bag, _gripper_bag(tmp_path / "partial", rec, partial=5), fmt=POSE)
    assert msg.startswith(f"{tmp_path / 'partial'}: topic /joint_states, message 11: no joint named wrist_1_joint, "
                          "wrist_2_joint, wrist_3_joint in the JointState"), msg
    # a stamp that does not increase is named by its message on the topic, skipped messages counted
    # (and a bag whose messages all lack the arm's joints is refused with the first one's reason)
    msg = one_line_error(read_bag, bag, fmt={"bag": {**POSE["bag"], "joint_prefix": "ur_"}})
    assert f"{bag}: topic /joint_states, message 1: no joint named ur_shoulder_pan_joint" in msg, msg


# ---- D10: joints in degrees, out of range, inconsistent with the pose --------------------------
def test_csv_joints_in_degrees_or_far_out_of_range_are_refused(good, tmp_path, robot):
    path, rec = good
    deg = _rewrite(path, lambda k, r: r.update({f"target_q_{j}": math.degrees(r[f"target_q_{j}"]) for j in range(6)}),
                   tmp_path / "deg.csv")
    k, j = _first_outside(torch.rad2deg(rec.q_cmd_rad), 2 * math.pi)
    v = math.degrees(float(rec.q_cmd_rad[k, j]))
    msg = one_line_error(read_log, deg)
    assert msg.startswith(f"{deg}: line {k + 2}, column target_q_{j}: {v:.6g} rad is outside joint {j + 1}'s limits "), msg
    assert msg.endswith("looks like degrees: joint angles must be in rad"), msg
    msg = one_line_error(read_log, deg, robot=robot)  # the arm's own limits and names
    lo, hi = float(robot.lower_rad[j]), float(robot.upper_rad[j])
    assert (f"line {k + 2}, column target_q_{j}: {v:.6g} rad is outside joint {j + 1} ({robot.joint_names[j]})'s "
            f"limits [{lo:.6g}, {hi:.6g}] rad of robot {robot.name!r}: looks like degrees") in msg, msg
    big = _rewrite(path, lambda k, r: r.update({"target_q_2": r["target_q_2"] + (1000.0 if k == 3 else 0.0)}),
                   tmp_path / "big.csv")
    msg = one_line_error(read_log, big, robot=robot)
    assert msg.startswith(f"{big}: line 5, column target_q_2: ") and "joint angles must be in rad within the arm's" \
        in msg, msg


def test_csv_joints_inconsistent_with_the_pose_are_refused_with_an_arm(good, tmp_path, robot):
    path, rec = good
    small = _rewrite(path, lambda k, r: r.update({f"target_q_{j}": math.radians(r[f"target_q_{j}"]) for j in range(6)}),
                     tmp_path / "twice.csv")  # converted to rad twice: within the limits, far from the pose's FK
    assert len(read_log(small)) == len(rec)  # without an arm there is no FK to compare with
    q = torch.deg2rad(rec.q_cmd_rad)
    med, limit, worst = _checks.inconsistency(q, rec.pose, robot)
    msg = one_line_error(read_log, small, robot=robot)
    assert msg.startswith(f"{small}: columns target_q_0..5 and actual_TCP_pose: the measured positions are a median "
                          f"{med:.3g} m from the FK of the commanded joints on robot {robot.name!r}"), msg
    assert f"(worst: line {worst + 2}; check recording.q_columns" in msg, msg
    assert read_log(path, robot=robot).q_cmd_rad.equal(rec.q_cmd_rad)  # a good log reads, with the arm


def test_bag_joints_in_degrees_and_inconsistent_joints_are_refused(good, tmp_path, robot):
    _, rec = good
    t, q, T = rec.t_s, rec.q_cmd_rad, rec.pose
    deg = write_bag(tmp_path / "deg", t, torch.rad2deg(q), T)
    k, j = _first_outside(torch.rad2deg(q), 2 * math.pi)
    msg = one_line_error(read_bag, deg, fmt=POSE, robot=robot)
    assert msg.startswith(f"{deg}: topic /joint_states, message {k + 1}, the position of {UR_JOINT_NAMES[j]}: "
                          f"{math.degrees(float(q[k, j])):.6g} rad is outside joint {j + 1}"), msg
    assert "looks like degrees" in msg
    assert "looks like degrees" in one_line_error(read_bag, deg, fmt=POSE)  # without the arm: one turn each way
    small = write_bag(tmp_path / "small", t, torch.deg2rad(q), T)
    assert len(read_bag(small, fmt=POSE)) == len(rec)
    msg = one_line_error(read_bag, small, fmt=POSE, robot=robot)
    assert msg.startswith(f"{small}: topics /joint_states and /tcp_pose_broadcaster/pose: the measured positions are "
                          "a median ") and "(worst: pose " in msg, msg


def test_the_readers_use_the_one_home_of_the_rules(good, tmp_path, robot, monkeypatch):
    """Changing a rule in ur10fd._checks changes what both readers refuse: no copies."""
    path, rec = good
    bag = write_bag(tmp_path / "b", rec.t_s, rec.q_cmd_rad, rec.pose)
    monkeypatch.setattr(_checks, "MAX_JOINT_RAD", 0.5)
    assert "rad is outside joint" in one_line_error(read_log, path)
    assert "rad is outside joint" in one_line_error(read_bag, bag, fmt=POSE)
    monkeypatch.undo()
    monkeypatch.setattr(_checks, "MAX_POSITION_M", 0.05)
    assert "beyond 0.05 m" in one_line_error(read_log, path)
    assert "beyond 0.05 m" in one_line_error(read_bag, bag, fmt=POSE)
    monkeypatch.undo()
    # with the arm, its reach bounds the positions (as in diagnose()): a log 3 m off is refused
    off = {"base_offset": [3.0, 0.0, 0.0, 0.0, 0.0, 0.0]}
    read_log(path, off)  # within 5 m without the arm
    _, _, _, what = _checks.far_positions(rec.pose, _checks.reach_bound_m(robot))
    assert f"beyond {what}" in one_line_error(read_log, path, off, robot=robot)
    assert f"beyond {what}" in one_line_error(read_bag, bag, fmt={**POSE, **off}, robot=robot)


def test_the_monitor_refuses_a_log_in_degrees(good, tmp_path, exported_path):
    from test_monitor import monitor_cfg

    from ur10fd.jobs.monitoring import run_monitor

    path, _ = good
    deg = _rewrite(path, lambda k, r: r.update({f"target_q_{j}": math.degrees(r[f"target_q_{j}"]) for j in range(6)}),
                   tmp_path / "deg.csv")
    msg = one_line_error(run_monitor, monitor_cfg([f"checkpoint={exported_path}", f"log={deg}", "scopes=false"]),
                         tmp_path / "out")
    assert msg.startswith(f"{deg}: line ") and "of robot 'ur10': looks like degrees" in msg, msg
    assert not (tmp_path / "out" / "summary.json").exists()


# ---- D16: a labelled log's onset against the log's own span ----------------------------------
@pytest.fixture(scope="module")
def long_log(tmp_path_factory, robot):
    """An 8 s labelled log (longer than the scenario's 5 s) with a fault on joint 3 from 6 s."""
    plant = Plant(robot, FaultSpec(offset_deg=0.5, onset_s=6.0))
    return simulate_log(tmp_path_factory.mktemp("long") / "long.csv", plant, make_trajectory("linear", duration_s=8.0),
                        HZ, 3, t0_s=100.0)


def test_onset_is_checked_against_the_log_not_the_scenario(long_log, tmp_path, exported_path):
    from test_monitor import monitor_cfg

    from ur10fd.config.monitor import validate
    from ur10fd.jobs.monitoring import run_monitor

    common = [f"checkpoint={exported_path}", f"log={long_log}", "joint=3", "scopes=false", "recording.labelled=true"]
    validate(monitor_cfg(common + ["onset_s=6"]))  # the scenario's 5 s does not bound a log's onset
    validate(monitor_cfg([f"checkpoint={exported_path}", f"log={long_log}", "onset_s=7"]))  # unlabelled: unused
    s = run_monitor(monitor_cfg(common + ["onset_s=6"]), tmp_path / "ok")
    span = float(read_log(long_log).t_s[-1] - read_log(long_log).t_s[0])
    assert s["onset_s"] == 6.0 and s["detection_decision"]["detected"]
    assert 0 < s["detection_decision"]["delay_s"] < span - 6.0
    # an onset after the log's end is refused in one line (it was scored as a healthy log)
    msg = one_line_error(run_monitor, monitor_cfg(common + [f"onset_s={span + 0.5:g}"]), tmp_path / "late")
    assert msg == (f"onset_s={span + 0.5:g} is not allowed with recording.labelled=true: the fault must start within "
                   f"the log {long_log}, 0 <= onset_s <= {span:.6g} s (its time span from its first sample)"), msg
    # a scenario (no log) is still bounded by its own duration
    msg = one_line_error(validate, monitor_cfg([f"checkpoint={exported_path}", "onset_s=6"]))
    assert msg.startswith("onset_s=6 is not allowed: must be inside the scenario"), msg


def test_onset_after_a_short_logs_end_is_refused(good, tmp_path, exported_path):
    """onset_s=3 lies inside the 5 s scenario but after the end of a 0.5 s log."""
    from test_monitor import monitor_cfg

    from ur10fd.jobs.monitoring import run_monitor

    path, rec = good
    span = float(rec.t_s[-1] - rec.t_s[0])
    cfg = monitor_cfg([f"checkpoint={exported_path}", f"log={path}", "joint=3", "onset_s=3", "scopes=false",
                       "recording.labelled=true"])
    msg = one_line_error(run_monitor, cfg, tmp_path / "out")
    assert f"the log {path}, 0 <= onset_s <= {span:.6g} s" in msg, msg
    run_monitor(monitor_cfg([f"checkpoint={exported_path}", f"log={path}", "joint=0", "onset_s=3", "scopes=false",
                             "recording.labelled=true"]), tmp_path / "healthy")  # no fault: no onset to place


# ---- D8 through the monitor: the note in summary.json ---------------------------------------
def test_the_monitor_reads_a_bag_with_a_gripper_and_notes_it(good, tmp_path, exported_path):
    from test_monitor import monitor_cfg

    from ur10fd.jobs.monitoring import run_monitor

    _, rec = good
    bag = _gripper_bag(tmp_path / "gripper", rec)
    s = run_monitor(monitor_cfg([f"checkpoint={exported_path}", f"log={bag}", "scopes=false",
                                 "recording.bag.pose_topic=/tcp_pose_broadcaster/pose"]), tmp_path / "out")
    assert s["n_samples"] == len(rec)
    assert any(n.startswith(f"{len(rec)} of {2 * len(rec)} JointState messages on /joint_states name none of the "
                            "arm's joints") for n in s["notes"]), s["notes"]


# ---- D17: docs/monitor.md says what the code does after a gap ---------------------------------
def test_monitor_doc_says_a_gap_restarts_a_sequence_models_state():
    doc = " ".join((REPO / "docs" / "monitor.md").read_text().split())
    code = (REPO / "ur10fd" / "online" / "stream.py").read_text()
    assert "diag.reset()" in code and "restarts = {g.index for g in" in code  # what the code does
    assert "state runs across a gap" not in doc and "runs across a gap" not in doc
    carried = doc[doc.index("**State carried.**"):doc.index("**Answers.**")]
    assert "restarts" in carried and "after each gap" in carried, carried
