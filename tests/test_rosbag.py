"""ROS 2 bags as robot logs (ur10fd.io.rosbag): a bag written from a simulated scenario reads back
to the RobotLog of the equivalent CSV log (both storages, all three pose message types, the
joints in another order or prefixed), the monitor diagnoses it as it does the CSV, and every bad
bag or option is refused in one line."""

import math
import shutil

import numpy as np
import pytest
import torch

from ur10fd.io.robot_log import read_log, simulate_log
from ur10fd.io.rosbag import (
    DEFAULT_POSE_TOPICS,
    BagLog,
    bag_options,
    is_bag,
    match_joints,
    read_bag,
    simulate_bag,
    write_bag,
)
from ur10fd.sim.dh import UR_JOINT_NAMES
from ur10fd.sim.faults import FaultSpec
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

HZ, DURATION, T0 = 50, 0.5, 12.5
#: an order ur_robot_driver's joint_state_broadcaster is known to publish (not the chain's)
DRIVER_ORDER = ["shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint",
                "shoulder_pan_joint"]


def _plant(robot, onset_s=0.0):
    return Plant(robot, FaultSpec(offset_deg=0.5, onset_s=onset_s))


@pytest.fixture(scope="module")
def scene(robot):
    return _plant(robot), make_trajectory("linear", duration_s=DURATION)


@pytest.fixture(scope="module")
def csv_log(tmp_path_factory, scene):
    plant, traj = scene
    path = simulate_log(tmp_path_factory.mktemp("csv") / "run.csv", plant, traj, HZ, 3, t0_s=T0)
    return read_log(path)


@pytest.fixture
def bag(tmp_path, scene):
    """write(name, **write_bag options) -> a bag of the module's scenario."""
    plant, traj = scene

    def write(name="bag", **kw):
        return simulate_bag(tmp_path / name, plant, traj, HZ, 3, t0_s=T0, **kw)
    return write


def _pose_opts(pose_type, **more):
    return {"bag": {"pose_topic": DEFAULT_POSE_TOPICS[pose_type], **more}}


def assert_same_log(a, b, rows=None):
    rows = slice(None) if rows is None else rows
    assert len(b) == len(a.t_s[rows])
    torch.testing.assert_close(b.t_s, a.t_s[rows], rtol=0, atol=1e-9)
    torch.testing.assert_close(b.q_cmd_rad, a.q_cmd_rad[rows], rtol=0, atol=1e-9)
    torch.testing.assert_close(b.pose, a.pose[rows], rtol=0, atol=1e-9)


def one_line_error(fn, *args, **kw) -> str:
    with pytest.raises(ValueError) as err:
        fn(*args, **kw)
    msg = str(err.value)
    assert msg and "\n" not in msg, msg
    return msg


# ---- a bag reads back to the CSV log's RobotLog -------------------------------------------------
@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
@pytest.mark.parametrize("pose_type", ["PoseStamped", "TransformStamped", "TFMessage"])
def test_bag_reads_as_the_csv_log(bag, csv_log, robot, storage, pose_type):
    path = bag(storage=storage, pose_type=pose_type)
    assert is_bag(path) and (path / "metadata.yaml").is_file()
    assert any(p.suffix == (".db3" if storage == "sqlite3" else ".mcap") for p in path.iterdir())
    rec = read_log(path, _pose_opts(pose_type), joint_names=robot.joint_names)  # the monitor's dispatch
    assert isinstance(rec, BagLog) and rec.delimiter == "bag" and rec.dropped == 0
    assert len(rec) == len(csv_log) == round(DURATION * HZ)
    assert_same_log(csv_log, rec)
    assert rec.period_s == pytest.approx(csv_log.period_s, abs=1e-9) and rec.gaps == csv_log.gaps == []
    assert rec.columns == list(UR_JOINT_NAMES) and rec.pose_type.endswith(pose_type)
    assert (rec.stamp_ns == rec.joint_stamp_ns).all()


@pytest.mark.parametrize("storage, suffix", [("mcap", ".mcap"), ("sqlite3", ".db3")])
def test_single_storage_file(bag, csv_log, tmp_path, storage, suffix):
    """A lone .mcap (or .db3) file, without metadata.yaml, is a bag too."""
    d = bag(storage=storage, pose_type="TFMessage")
    lone = tmp_path / "lone" / f"run{suffix}"
    lone.parent.mkdir()
    shutil.copy(next(d.glob(f"*{suffix}")), lone)
    assert is_bag(lone)
    assert_same_log(csv_log, read_log(lone))


def test_reordered_prefixed_and_extra_joints_give_the_same_log(bag, csv_log):
    plain = read_bag(bag("plain"), fmt=_pose_opts("PoseStamped"))
    for name, kw, opts in [
        ("driver", {"joint_order": DRIVER_ORDER, "extra_joints": ["finger_joint"]}, {}),
        ("reversed", {"joint_order": [5, 4, 3, 2, 1, 0], "storage": "mcap"}, {}),
        ("prefixed", {"joint_order": DRIVER_ORDER, "joint_prefix": "ur_"}, {"joint_prefix": "ur_"}),
        ("suffix", {"joint_prefix": "ur_", "extra_joints": ["gripper_joint"]}, {}),  # matched by suffix
    ]:
        rec = read_bag(bag(name, **kw), fmt=_pose_opts("PoseStamped", **opts))
        assert_same_log(csv_log, rec)
        torch.testing.assert_close(rec.q_cmd_rad, plain.q_cmd_rad, rtol=0, atol=0)
        assert rec.columns == [opts.get("joint_prefix", "ur_" if name == "suffix" else "") + n for n in UR_JOINT_NAMES]


def test_time_offset_and_jitter_within_the_tolerance(bag, csv_log):
    rec = read_bag(bag(time_offset_s=1e-3, jitter_s=5e-4, seed=3), fmt=_pose_opts("PoseStamped"))
    assert rec.dropped == 0 and len(rec) == len(csv_log)
    torch.testing.assert_close(rec.q_cmd_rad, csv_log.q_cmd_rad, rtol=0, atol=0)
    torch.testing.assert_close(rec.pose, csv_log.pose, rtol=0, atol=1e-9)
    shift = rec.t_s - csv_log.t_s
    assert 0.5e-3 - 1e-9 <= float(shift.min()) and float(shift.max()) <= 1.5e-3 + 1e-9
    assert float(shift.std()) > 1e-4  # jittered
    assert rec.max_offset_s == pytest.approx(float((rec.stamp_ns - rec.joint_stamp_ns).abs().max()) / 1e9)


def test_samples_outside_the_tolerance_are_dropped_and_counted(bag, csv_log):
    n = len(csv_log)
    off = np.zeros(n)
    off[[3, 7]] = 0.005  # 5 ms from the nearest joint state (period 20.8 ms)
    off[12:17] = 0.009
    rec = read_bag(bag(time_offset_s=off), fmt=_pose_opts("PoseStamped"))
    kept = np.flatnonzero(off == 0)
    assert rec.dropped == 7 and len(rec) == n - 7
    assert_same_log(csv_log, rec, torch.from_numpy(kept))
    # 5 samples dropped in a row: a step of 6 periods, a gap (> 5 median periods)
    assert [g.index for g in rec.gaps] == [10] and rec.gaps[0].length_s == pytest.approx(6 * csv_log.period_s, abs=1e-9)
    assert rec.gaps[0].t_before_s == pytest.approx(float(csv_log.t_s[11]), abs=1e-9)
    # a wider tolerance keeps them all, each with the nearer joint state
    wide = read_bag(bag("wide", time_offset_s=off), fmt=_pose_opts("PoseStamped", tolerance_s=0.0095))
    assert wide.dropped == 0 and len(wide) == n
    torch.testing.assert_close(wide.q_cmd_rad, csv_log.q_cmd_rad, rtol=0, atol=0)


def test_epoch_stamps_stay_exact(tmp_path):
    """Stamps of today's clock (1.7e18 ns, beyond float64's integers) keep their ns: period and gaps
    come from the integer stamps."""
    joints, poses = _good(n=8, period_ns=2_000_000, t0=1_700_000_000 * 10 ** 9 + 123)
    rec = read_bag(_raw_bag(tmp_path / "b", joints, poses), fmt=_pose_opts("PoseStamped"))
    assert (torch.diff(rec.stamp_ns) == 2_000_000).all() and int(rec.stamp_ns[0]) == 1_700_000_000 * 10 ** 9 + 123
    assert rec.period_s == 0.002 and rec.gaps == [] and float(rec.t_s[0]) == pytest.approx(1.7e9, abs=1e-6)


# ---- the monitor on a bag ----------------------------------------------------------------------
def test_monitor_on_a_bag_matches_the_csv(tmp_path, robot, exported_path):
    from test_monitor import monitor_cfg

    from ur10fd.jobs.monitoring import run_monitor
    from ur10fd.online.views import read_trace_csv

    plant, traj = _plant(robot, onset_s=0.5), make_trajectory("linear", duration_s=1.5)
    csv = simulate_log(tmp_path / "rec.csv", plant, traj, 100, 2, t0_s=T0)
    bagdir = simulate_bag(tmp_path / "rec_bag", plant, traj, 100, 2, t0_s=T0, storage="mcap", pose_type="TFMessage",
                          joint_order=DRIVER_ORDER)
    common = [f"checkpoint={exported_path}", "joint=2", "onset_s=0.5", "scopes=false", "recording.labelled=true"]
    s_csv = run_monitor(monitor_cfg(common + [f"log={csv}"]), tmp_path / "csv")
    s_bag = run_monitor(monitor_cfg(common + [f"log={bagdir}"]), tmp_path / "bag")  # recording.bag defaults: /tf
    a, b = read_trace_csv(tmp_path / "csv" / "trace.csv"), read_trace_csv(tmp_path / "bag" / "trace.csv")
    assert a["posteriors"].shape == b["posteriors"].shape == (150, 7)
    np.testing.assert_allclose(b["t_s"], a["t_s"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(b["posteriors"], a["posteriors"], rtol=0, atol=1e-9)
    assert (a["predicted"] == b["predicted"]).all() and (a["decision"] == b["decision"]).all()
    assert s_bag["log"] == str(bagdir) and s_bag["detection_decision"]["detected"]

    def same(x, y, where):
        if isinstance(x, dict):
            assert set(x) == set(y), where
            for k in x:
                if k not in ("latency", "log", "notes"):  # notes: what each source's pose is
                    same(x[k], y[k], f"{where}.{k}")
        elif isinstance(x, list):
            assert len(x) == len(y), where
            for i, (u, v) in enumerate(zip(x, y)):
                same(u, v, f"{where}[{i}]")
        elif isinstance(x, float):  # the bag's stamps are whole ns: the median period (1 / sample_hz, and the
            assert y == pytest.approx(x, rel=1e-6, abs=1e-9), where  # times from it) differs by < 1 ns
        else:
            assert x == y, where
    same(s_csv, s_bag, "summary")
    assert len(s_csv["notes"]) == len(s_bag["notes"]) == 1 and "/tf -> tool0_controller" in s_bag["notes"][0]


def test_monitor_config_accepts_bags_and_checks_the_bag_keys(tmp_path, bag, exported_path):
    from test_monitor import monitor_cfg

    from ur10fd.config.monitor import validate

    path = bag()
    validate(monitor_cfg([f"checkpoint={exported_path}", f"log={path}", "recording.bag.tolerance_s=0.004",
                          "recording.bag.joint_prefix=ur_", "recording.bag.pose_topic=/tracker/pose"]))
    (tmp_path / "empty").mkdir()
    msg = one_line_error(validate, monitor_cfg([f"checkpoint={exported_path}", f"log={tmp_path / 'empty'}"]))
    assert "log=" in msg and "ROS 2 bag (a directory with metadata.yaml" in msg
    msg = one_line_error(validate, monitor_cfg([f"checkpoint={exported_path}", "recording.bag.tolerance_s=2.5"]))
    assert msg.startswith("recording.bag.tolerance_s=2.5 is not allowed: must be a time in 0 .. 1 s")


# ---- refusals ------------------------------------------------------------------------------------
def _raw_bag(path, joints=(), poses=(), joint_names=UR_JOINT_NAMES, pose_type="geometry_msgs/msg/PoseStamped",
             joint_topic="/joint_states", pose_topic="/tcp_pose_broadcaster/pose", storage="sqlite3"):
    """A bag written with rosbags directly: ``joints`` [(stamp ns, positions)], ``poses``
    [(stamp ns, (x, y, z), (qx, qy, qz, qw))]; a topic with no items still gets its connection."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    ty = ts.types
    Time, Header = ty["builtin_interfaces/msg/Time"], ty["std_msgs/msg/Header"]

    def hdr(ns, frame=""):
        return Header(stamp=Time(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9), frame_id=frame)
    plugin = StoragePlugin.SQLITE3 if storage == "sqlite3" else StoragePlugin.MCAP
    received = 10 ** 9  # the bag's time: the items' order, whatever their header stamps
    with Writer(path, version=9, storage_plugin=plugin) as w:
        cj = w.add_connection(joint_topic, "sensor_msgs/msg/JointState", typestore=ts)
        cp = w.add_connection(pose_topic, pose_type, typestore=ts)
        for i, (ns, pos) in enumerate(joints):
            m = ty["sensor_msgs/msg/JointState"](header=hdr(ns), name=list(joint_names),
                                                 position=np.asarray(pos, dtype=np.float64),
                                                 velocity=np.zeros(0), effort=np.zeros(0))
            w.write(cj, received + i, ts.serialize_cdr(m, "sensor_msgs/msg/JointState"))
        for i, (ns, p, o) in enumerate(poses):
            pose = ty["geometry_msgs/msg/Pose"](position=ty["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
                                                orientation=ty["geometry_msgs/msg/Quaternion"](
                                                    x=o[0], y=o[1], z=o[2], w=o[3]))
            m = ty["geometry_msgs/msg/PoseStamped"](header=hdr(ns, "base"), pose=pose)
            w.write(cp, received + i, ts.serialize_cdr(m, "geometry_msgs/msg/PoseStamped"))
    return path


def _good(n=5, period_ns=10_000_000, t0=10 ** 9):
    joints = [(t0 + k * period_ns, [0.1 * k] * 6) for k in range(n)]
    poses = [(t0 + k * period_ns, (0.5, 0.2, 0.3), (0.0, 0.0, 0.0, 1.0)) for k in range(n)]
    return joints, poses


def test_raw_bag_reads(tmp_path):
    """The reader on a bag not written by write_bag: 5 samples at 100 Hz."""
    joints, poses = _good()
    rec = read_bag(_raw_bag(tmp_path / "b", joints, poses), fmt=_pose_opts("PoseStamped"))
    assert len(rec) == 5 and rec.period_s == pytest.approx(0.01) and float(rec.q_cmd_rad[4, 0]) == pytest.approx(0.4)
    assert torch.allclose(rec.pose[0], torch.tensor([[1.0, 0, 0, 0.5], [0, 1, 0, 0.2], [0, 0, 1, 0.3], [0, 0, 0, 1]],
                                                    dtype=torch.float64))


@pytest.mark.parametrize("opts, message", [
    ({"joint_topic": "/js"}, r"no topic /js in the bag \(recording.bag.joint_topic\); it has /joint_states "
                             r"\(sensor_msgs/msg/JointState\), /tcp_pose_broadcaster/pose \(geometry_msgs/msg/PoseStamped\)"),
    ({"pose_topic": "tcp"}, r"no topic /tcp in the bag \(recording.bag.pose_topic\); it has /joint_states"),
    ({"joint_topic": "/tcp_pose_broadcaster/pose"}, r"topic /tcp_pose_broadcaster/pose is geometry_msgs/msg/PoseStamped, "
                                                    r"but recording.bag.joint_topic must be a topic of "
                                                    r"sensor_msgs/msg/JointState$"),
    ({"pose_topic": "/joint_states"}, r"topic /joint_states is sensor_msgs/msg/JointState, but recording.bag.pose_topic "
                                      r"must be a topic of geometry_msgs/msg/PoseStamped or "
                                      r"geometry_msgs/msg/TransformStamped or tf2_msgs/msg/TFMessage"),
    ({"parent_frame": "world"}, r"message 1: frame 'base' is not recording.bag.parent_frame='world': set "
                                r"recording.bag.parent_frame=base"),
    ({"joint_prefix": "ur_"}, r"topic /joint_states, message 1: no joint named ur_shoulder_pan_joint, .*ur_wrist_3_joint "
                              r"in the JointState, which has shoulder_pan_joint, .* the names have no prefix, set "
                              r"recording.bag.joint_prefix=''"),
])
def test_wrong_topics_types_frames_and_names_are_refused(tmp_path, opts, message):
    path = _raw_bag(tmp_path / "b", *_good())
    msg = one_line_error(read_bag, path, fmt={"bag": {"pose_topic": "/tcp_pose_broadcaster/pose", **opts}})
    assert msg.startswith(str(path) + ": ")
    assert __import__("re").search(message, msg), msg


def test_missing_and_ambiguous_joints_are_refused(tmp_path, bag, iiwa):
    msg = one_line_error(read_bag, bag(), iiwa, _pose_opts("PoseStamped"))
    assert "no joint named joint1, joint2, joint3, joint4, joint5, joint6, joint7 in the JointState, which has " \
           "shoulder_pan_joint, shoulder_lift_joint" in msg
    msg = one_line_error(read_bag, bag("amb", joint_prefix="left_", extra_joints=["right_elbow_joint"]),
                         fmt=_pose_opts("PoseStamped"))
    assert "joint 'elbow_joint' matches several names (left_elbow_joint, right_elbow_joint): set " \
           "recording.bag.joint_prefix" in msg
    read_bag(bag("amb2", joint_prefix="left_", extra_joints=["right_elbow_joint"]), fmt=_pose_opts(
        "PoseStamped", joint_prefix="left_"))  # the prefix resolves it
    assert match_joints(["a_x", "x"], ["x"]) == [1]  # an exact name wins over a suffix
    with pytest.raises(ValueError, match="joint 'x' is named 2 times"):
        match_joints(["x", "x"], ["x"])


def test_empty_topics_are_refused(tmp_path):
    joints, poses = _good()
    msg = one_line_error(read_bag, _raw_bag(tmp_path / "a", [], poses), fmt=_pose_opts("PoseStamped"))
    assert msg.endswith("topic /joint_states (recording.bag.joint_topic) has no messages")
    msg = one_line_error(read_bag, _raw_bag(tmp_path / "b", joints, [], storage="mcap"), fmt=_pose_opts("PoseStamped"))
    assert msg.endswith("topic /tcp_pose_broadcaster/pose (recording.bag.pose_topic) has no messages")


def test_stamps_that_do_not_increase_are_refused(tmp_path, bag, csv_log):
    joints, poses = _good()
    joints[3] = (joints[1][0], joints[3][1])
    msg = one_line_error(read_bag, _raw_bag(tmp_path / "a", joints, poses), fmt=_pose_opts("PoseStamped"))
    assert msg.endswith("topic /joint_states, message 4 of 5: header stamp 1.010000000 s does not increase (the "
                        "previous one: 1.020000000 s); the stamps must increase strictly")
    off = np.zeros(len(csv_log))
    off[6] = -0.03  # pose 7 stamped before pose 6
    msg = one_line_error(read_bag, bag(time_offset_s=off), fmt=_pose_opts("PoseStamped"))
    assert msg.endswith("topic /tcp_pose_broadcaster/pose, pose 7 of 25: header stamp 12.595000000 s does not increase "
                        "(the previous one: 12.604166667 s); the stamps must increase strictly")


def test_nan_and_bad_numbers_are_refused(tmp_path, scene, csv_log, robot):
    plant, traj = scene
    t, q, T = csv_log.t_s, csv_log.q_cmd_rad.clone(), csv_log.pose.clone()
    q[4, 2] = math.nan
    msg = one_line_error(read_bag, write_bag(tmp_path / "q", t, q, csv_log.pose), fmt=_pose_opts("PoseStamped"))
    assert msg.endswith("topic /joint_states, message 5 of 25: the position of elbow_joint is nan, not a finite number")
    T[9, 1, 3] = math.inf
    msg = one_line_error(read_bag, write_bag(tmp_path / "p", t, csv_log.q_cmd_rad, T), fmt=_pose_opts("PoseStamped"))
    assert msg.endswith("topic /tcp_pose_broadcaster/pose, pose 10 of 25: position.y is inf, not a finite number")
    T = csv_log.pose.clone()
    T[:, :3, 3] *= 1000  # mm written as m
    msg = one_line_error(read_bag, write_bag(tmp_path / "mm", t, csv_log.q_cmd_rad, T), fmt=_pose_opts("PoseStamped"))
    assert "pose 1: position" in msg and "m from the robot base is beyond 5 m" in msg and "in metres (REP 103)" in msg
    joints, poses = _good()
    poses[2] = (poses[2][0], (0.5, 0.2, 0.3), (0.0, 0.0, 0.0, 2.0))
    msg = one_line_error(read_bag, _raw_bag(tmp_path / "quat", joints, poses), fmt=_pose_opts("PoseStamped"))
    assert msg.endswith("pose 3 of 5: quaternion norm 2 is not 1 (a ROS orientation is a unit quaternion x, y, z, w)")
    joints[1] = (joints[1][0], [0.0] * 5)
    msg = one_line_error(read_bag, _raw_bag(tmp_path / "short", joints, poses), fmt=_pose_opts("PoseStamped"))
    assert msg.endswith("message 2: 5 position(s) for 6 joint name(s); a JointState has one position per name")


def test_no_sample_within_the_tolerance_is_refused(bag, csv_log):
    msg = one_line_error(read_bag, bag(time_offset_s=0.007), fmt=_pose_opts("PoseStamped"))
    assert ("no pose of /tcp_pose_broadcaster/pose has a joint state of /joint_states within "
            "recording.bag.tolerance_s=0.002 s (the nearest is 7 ms away, the median 7 ms)") in msg
    off = np.full(len(csv_log), 0.007)
    off[5] = 0.0
    msg = one_line_error(read_bag, bag("one", time_offset_s=off), fmt=_pose_opts("PoseStamped"))
    assert msg.endswith("1 pose sample(s) with a joint state within recording.bag.tolerance_s=0.002 s (24 dropped); "
                        "a log needs at least 2")


def test_tf_without_the_frames_is_refused(bag):
    path = bag(pose_type="TFMessage")
    msg = one_line_error(read_bag, path, fmt={"bag": {"child_frame": "tool0"}})
    assert msg.endswith("topic /tf has no transform base -> tool0 (recording.bag.parent_frame, "
                        "recording.bag.child_frame); it has base -> tool0_controller, base_link -> base")
    msg = one_line_error(read_bag, path, fmt={"bag": {"parent_frame": ""}})
    assert "recording.bag.parent_frame and recording.bag.child_frame must name the transform" in msg
    msg = one_line_error(read_bag, bag("ts", pose_type="TransformStamped"),
                         fmt=_pose_opts("TransformStamped", child_frame="tracker_tcp"))
    assert "frame 'tool0_controller' is not recording.bag.child_frame='tracker_tcp'" in msg
    read_bag(bag("ts2", pose_type="TransformStamped"), fmt=_pose_opts("TransformStamped", child_frame="",
                                                                       parent_frame=""))  # '' for any


def test_what_is_not_a_bag_is_refused(tmp_path, bag):
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir" / "x.csv").write_text("a\n")
    msg = one_line_error(read_log, tmp_path / "dir")
    assert msg.endswith("dir: a directory without metadata.yaml is not a ROS 2 bag (a bag directory holds metadata.yaml "
                        "and .db3 or .mcap files; found: x.csv)")
    (tmp_path / "fake.mcap").write_bytes(b"timestamp,target_q_0\n")
    msg = one_line_error(read_log, tmp_path / "fake.mcap")
    assert msg.endswith("fake.mcap: not a mcap file (it starts with b'timestam', not b'\\x89MCAP0\\r\\n')")
    path = bag()
    (path / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    msg = one_line_error(read_log, path)
    assert "cannot read the bag: A metadata key is missing" in msg
    assert one_line_error(read_bag, tmp_path / "nope.mcap").endswith("log 'nope.mcap' does not exist".replace(
        "nope", str(tmp_path / "nope")))


@pytest.mark.parametrize("opts, message", [
    ({"tolerance_s": -0.001}, "recording.bag.tolerance_s=-0.001 is not allowed: must be a time in 0 .. 1 s"),
    ({"tolerance_s": math.nan}, "recording.bag.tolerance_s=nan is not allowed"),
    ({"tolerance_s": True}, "recording.bag.tolerance_s=True is not allowed"),
    ({"joint_topic": ""}, "recording.bag.joint_topic='' is not allowed: must be a ROS 2 topic name"),
    ({"pose_topic": "/a b"}, "recording.bag.pose_topic='/a b' is not allowed"),
    ({"joint_prefix": "ur "}, "recording.bag.joint_prefix='ur ' is not allowed"),
    ({"child_frame": 3}, "recording.bag.child_frame=3 is not allowed: must be a tf frame name"),
])
def test_bad_options_are_refused(opts, message):
    assert one_line_error(bag_options, opts).startswith(message)


def test_options_defaults_and_normalisation():
    assert bag_options() == bag_options({}) == ("/joint_states", "", "/tf", "base", "tool0_controller", 0.002)
    assert bag_options({"joint_topic": "js", "parent_frame": "/world", "tolerance_s": 0}).joint_topic == "/js"
    assert bag_options({"parent_frame": "/world"}).parent_frame == "world"


def test_writer_refuses_bad_inputs(tmp_path, csv_log):
    t, q, T = csv_log.t_s, csv_log.q_cmd_rad, csv_log.pose
    for kw, message in [({"storage": "rosbag1"}, "storage='rosbag1' is not allowed: must be one of sqlite3, mcap"),
                        ({"pose_type": "Odometry"}, "pose_type='Odometry' is not allowed"),
                        ({"joint_order": [0, 1, 2]}, "joint_order=[0, 1, 2] is not allowed: must order all 6 joints")]:
        assert one_line_error(write_bag, tmp_path / "w", t, q, T, **kw).startswith(message)
    assert "must be (25, 6) and (25, 4, 4)" in one_line_error(write_bag, tmp_path / "w", t, q[:, :5], T)
    assert "strictly increasing" in one_line_error(write_bag, tmp_path / "w", t.flip(0), q, T)
    write_bag(tmp_path / "w", t, q, T)
    assert "exists" in one_line_error(write_bag, tmp_path / "w", t, q, T)
    assert one_line_error(read_bag, tmp_path / "w", ["a", "b"], dof=6) == "joint_names has 2 names but the robot has 6 joints"
    assert "give the robot's 7 joint names" in one_line_error(read_log, tmp_path / "w", dof=7)
