"""Any serial chain of any URDF: the vendored ROS-Industrial UR10 and UR5 against their published
DH tables, chains between named links of a branched tree, the shipped UR5, UR3 and iiwa14, and
one-line errors for what cannot be loaded."""

import dataclasses
import math
from pathlib import Path

import pytest
import torch

from ur10fd.resources import urdf_dir
from ur10fd.sim.kinematics import (
    DH_TABLES,
    IIWA14_DH,
    UR5_DH,
    UR10_DH,
    UR_JOINT_NAMES,
    dh_fk,
    load_robot,
    shipped_robots,
)

DATA = Path(__file__).resolve().parent / "data"
UR10_FILE, UR5_FILE = DATA / "ur10_robot.urdf", DATA / "ur5_robot.urdf"
# ROS-Industrial's d4 is shoulder_offset + elbow_offset + wrist_1 y offset of the file:
# UR10 0.220941 - 0.1719 + 0.1149 = 0.163941 m, where the rounded table has 0.1639.
# UR5 0.13585 - 0.1197 + 0.093 = 0.10915 m, the table's own value: no UR5 value differs.
UR10_ROS_DH = dataclasses.replace(UR10_DH, d_m=UR10_DH.d_m[:3] + (0.163941,) + UR10_DH.d_m[4:])
#: ROS-Industrial's base_link is the UR controller's base frame turned by pi about z.
RZ_PI = torch.diag(torch.tensor([-1.0, -1.0, 1.0, 1.0], dtype=torch.float64))


def random_q(n, dof, seed=0, span=2 * math.pi):
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(n, dof, generator=g, dtype=torch.float64) * 2 - 1) * span


def pose_errors(T, ref):
    return float((T[:, :3, 3] - ref[:, :3, 3]).abs().max()), float((T[:, :3, :3] - ref[:, :3, :3]).abs().max())


# --------------------------------------------------------------------------------------------
# The vendored ROS-Industrial files
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path, dh", [(UR10_FILE, UR10_ROS_DH), (UR5_FILE, UR5_DH)], ids=["ur10", "ur5"])
def test_vendored_ur_equals_published_dh(path, dh):
    robot = load_robot(path, root_link="base_link", tip_link="tool0")
    q = random_q(1000, 6, seed=11)
    ref = RZ_PI @ dh_fk(q, dh)
    for T in (robot.fk(q), robot.fk_reference(q)):
        assert T.dtype == torch.float64
        pos, rot = pose_errors(T, ref)
        assert pos <= 1e-9 and rot <= 1e-9, (pos, rot)


def test_vendored_ur10_differs_from_the_rounded_table_and_needs_float64_offsets():
    """The 1e-9 check above can fail: the study's rounded d4 is 4.1e-5 m off the file, and
    pytorch-kinematics' own chain (offsets through float32) is off by more than 1e-9 m."""
    import pytorch_kinematics as pk

    q = random_q(1000, 6, seed=12)
    robot = load_robot(UR10_FILE, root_link="base_link", tip_link="tool0")
    assert pose_errors(robot.fk(q), RZ_PI @ dh_fk(q, UR10_DH))[0] > 1e-5
    raw = pk.build_serial_chain_from_urdf(UR10_FILE.read_bytes(), "tool0", "base_link").to(dtype=torch.float64)
    assert pose_errors(raw.forward_kinematics(q).get_matrix(), RZ_PI @ dh_fk(q, UR10_ROS_DH))[0] > 1e-9


@pytest.mark.parametrize("path", [UR10_FILE, UR5_FILE], ids=["ur10", "ur5"])
def test_vendored_files_load_silently(path, capfd):
    robot = load_robot(path, root_link="base_link", tip_link="tool0")
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert robot.dof == 6 and robot.joint_names == list(UR_JOINT_NAMES)
    assert (robot.root_link, robot.tip_link, robot.name) == ("base_link", "tool0", path.stem.split("_")[0])
    assert robot.velocity_rad_s.shape == (6,) and bool((robot.velocity_rad_s > 0).all())


def test_sub_chain_from_a_non_root_link():
    """upper_arm_link -> tool0 of the UR10 file is the full chain seen from upper_arm_link."""
    q = random_q(500, 6, seed=13)
    full = load_robot(UR10_FILE, tip_link="tool0")  # root: the file's root link, world
    head = load_robot(UR10_FILE, "base_link", "upper_arm_link")
    tail = load_robot(UR10_FILE, "upper_arm_link", "tool0")
    assert full.root_link == "world" and (head.dof, tail.dof) == (2, 4)
    assert tail.joint_names == list(UR_JOINT_NAMES[2:])
    ref = torch.linalg.inv(head.fk(q[:, :2])) @ full.fk(q)
    for T in (tail.fk(q[:, 2:]), tail.fk_reference(q[:, 2:])):
        assert (T - ref).abs().max() <= 1e-12


def test_noisy_urdf_loads_silently(tmp_path, capfd):
    """Unknown tags and attributes make pytorch-kinematics' parser print; the loader does not."""
    from pytorch_kinematics.urdf_parser_py.urdf import URDF

    p = tmp_path / "noisy.urdf"
    p.write_text(branched_urdf(extra='<ros2_control name="x"/><gazebo><plugin/></gazebo>',
                               joint_extra='<hardware_note k="1"/>'))
    URDF.from_xml_string(p.read_bytes())
    assert "Unknown" in capfd.readouterr().err  # the noise exists
    robot = load_robot(p, tip_link="tool0")
    assert capfd.readouterr() == ("", "") and robot.dof == 3


# --------------------------------------------------------------------------------------------
# A tree: an arm with a two-finger gripper on its last link
# --------------------------------------------------------------------------------------------
def branched_urdf(fingers=True, extra="", joint_extra=""):
    """Three revolute joints (tilted axes), a fixed tool0 and, off link3, two prismatic fingers."""
    joints = [("j1", "revolute", "base", "link1", "0 0 0.2", "0 0 0", "0 0 1"),
              ("j2", "revolute", "link1", "link2", "0 0.1 0", "1.2 0 0.3", "0 1 1"),
              ("j3", "continuous", "link2", "link3", "0.4 0 0", "0 -0.5 0", "1 0 0"),
              ("tool", "fixed", "link3", "tool0", "0 0 0.1", "0 0 1.5707963267948966", None)]
    if fingers:
        joints += [("finger_l", "prismatic", "link3", "left_finger", "0 0.02 0.05", "0 0 0", "0 1 0"),
                   ("finger_r", "prismatic", "link3", "right_finger", "0 -0.02 0.05", "0 0 0", "0 -1 0")]
    body = "".join(f'<link name="{c}"><visual><geometry><mesh filename="package://x/{c}.stl"/></geometry></visual></link>'
                   for _, _, _, c, *_ in joints)
    for name, kind, parent, child, xyz, rpy, axis in joints:
        body += (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                 f'<origin xyz="{xyz}" rpy="{rpy}"/>{joint_extra}')
        body += "" if axis is None else f'<axis xyz="{axis}"/>'
        body += '<limit lower="-2" upper="2" effort="5" velocity="1.5"/>' if kind != "fixed" else ""
        body += "</joint>"
    return f'<?xml version="1.0"?><robot name="gripper_arm"><link name="base"/>{body}{extra}</robot>'


@pytest.fixture()
def tree_files(tmp_path):
    paths = {}
    for fingers in (True, False):
        paths[fingers] = tmp_path / f"arm_{'gripper' if fingers else 'bare'}.urdf"
        paths[fingers].write_text(branched_urdf(fingers))
    return paths


def test_side_branch_is_ignored(tree_files):
    arm = load_robot(tree_files[True], tip_link="tool0")
    bare = load_robot(tree_files[False])  # serial: the unique leaf is tool0
    assert arm.joint_names == bare.joint_names == ["j1", "j2", "j3"]
    assert (arm.root_link, arm.tip_link, bare.tip_link) == ("base", "tool0", "tool0")
    q = random_q(300, 3, seed=14)
    assert (arm.fk(q) - bare.fk(q)).abs().max() <= 1e-15
    assert (arm.fk(q) - arm.fk_reference(q)).abs().max() <= 1e-12
    assert arm.lower_rad.tolist() == [-2.0, -2.0, -math.inf] and arm.upper_rad.tolist() == [2.0, 2.0, math.inf]
    assert arm.velocity_rad_s.tolist() == [1.5] * 3


def test_joints_off_the_chain_never_reach_the_parser(tmp_path, tree_files):
    """A floating joint above the arm (which pytorch-kinematics cannot build) is outside the chain
    from base; from the file's root it is inside and refused in one line."""
    p = tmp_path / "floating.urdf"
    p.write_text(branched_urdf().replace(
        '<link name="base"/>', '<link name="world"/><link name="base"/><joint name="float" type="floating">'
                               '<parent link="world"/><child link="base"/></joint>'))
    q = random_q(50, 3, seed=16)
    arm = load_robot(p, root_link="base", tip_link="tool0")
    assert (arm.fk(q) - load_robot(tree_files[False]).fk(q)).abs().max() <= 1e-15
    with pytest.raises(ValueError, match="joint 'float' between 'world' and 'tool0' is floating") as e:
        load_robot(p, tip_link="tool0")
    assert "\n" not in str(e.value)


def test_branched_tree_without_tip_refuses_listing_leaves(tree_files):
    with pytest.raises(ValueError) as e:
        load_robot(tree_files[True])
    msg = str(e.value)
    assert "\n" not in msg and "tip_link=" in msg and str(tree_files[True]) in msg
    assert all(leaf in msg for leaf in ("tool0", "left_finger", "right_finger"))


def test_velocity_is_inf_without_limit(tmp_path):
    p = tmp_path / "free.urdf"
    p.write_text('<robot name="free"><link name="a"/><link name="b"/><joint name="j" type="continuous">'
                 '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>')
    r = load_robot(p)
    assert r.velocity_rad_s.tolist() == [math.inf] and r.upper_rad.tolist() == [math.inf]


def test_missing_axis_is_the_urdf_default_x(tmp_path):
    """URDF: a joint without <axis> turns about x (pytorch-kinematics alone would take z)."""
    p = tmp_path / "no_axis.urdf"
    p.write_text('<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
                 '<child link="b"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint></robot>')
    r = load_robot(p)
    q = random_q(20, 1, seed=17)
    T, c, s = r.fk(q), torch.cos(q[:, 0]), torch.sin(q[:, 0])
    assert torch.allclose(T[:, 1, 1], c, atol=1e-15) and torch.allclose(T[:, 2, 1], s, atol=1e-15)
    assert (T - r.fk_reference(q)).abs().max() <= 1e-15


# --------------------------------------------------------------------------------------------
# The shipped robots
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(DH_TABLES))
def test_shipped_robot_equals_its_dh_table(name):
    dh = DH_TABLES[name]
    robot = load_robot(name)
    assert robot.urdf_path == urdf_dir() / f"{name}.urdf" and robot.name == name
    assert robot.dof == dh.dof and robot.joint_names == list(dh.joint_names)
    q = random_q(2000, dh.dof, seed=15)
    assert (robot.fk(q) - dh_fk(q, dh)).abs().max() <= 1e-12
    assert (robot.fk(q) - robot.fk_reference(q)).abs().max() <= 1e-12
    assert (robot.fk(q.float()) - robot.fk_reference(q.float())).abs().max() <= 2e-5
    assert torch.equal(robot.velocity_rad_s, torch.tensor(dh.velocity_rad_s, dtype=torch.float64))
    bounds = [lim or (-math.inf, math.inf) for lim in dh.limits_rad]
    assert robot.lower_rad.tolist() == [lo for lo, _ in bounds] and robot.upper_rad.tolist() == [hi for _, hi in bounds]


def test_iiwa14_is_a_seven_dof_arm():
    robot = load_robot("iiwa14")
    assert robot.dof == 7 and robot.joint_names == [f"joint{i}" for i in range(1, 8)]
    assert torch.allclose(robot.upper_rad, torch.tensor(IIWA14_DH.limits_rad, dtype=torch.float64)[:, 1])
    assert math.degrees(robot.upper_rad[6]) == pytest.approx(175.0)


def test_ur3_last_joint_is_endless():
    robot = load_robot("ur3")
    assert robot.lower_rad[-1] == -math.inf and robot.upper_rad[-1] == math.inf
    assert robot.upper_rad[:5].tolist() == [2 * math.pi] * 5


def test_ur10_speed_limits_are_the_data_sheet():
    """120 deg/s base and shoulder, 180 deg/s the others (the file carries 4-decimal roundings)."""
    v = load_robot("ur10").velocity_rad_s
    assert torch.allclose(v, torch.tensor([math.radians(d) for d in (120, 120, 180, 180, 180, 180)],
                                          dtype=torch.float64), atol=1e-4)


def test_shipped_names():
    assert shipped_robots() == tuple(DH_TABLES) == ("ur10", "ur5", "ur3", "iiwa14")
    for name in shipped_robots():
        assert (urdf_dir() / f"{name}.urdf").is_file()


# --------------------------------------------------------------------------------------------
# One-line errors
# --------------------------------------------------------------------------------------------
def _prismatic_arm():
    return branched_urdf(fingers=True)


BAD = {
    "missing file": (None, {"urdf": "nope/arm.urdf"}, r"urdf 'nope/arm.urdf' does not exist and is not a shipped "
                                                      r"robot \(shipped: ur10, ur5, ur3, iiwa14\)"),
    "unknown name": (None, {"urdf": "ur11"}, r"urdf 'ur11' does not exist .* \(shipped: ur10, ur5, ur3, iiwa14\)"),
    "bad root": (_prismatic_arm(), {"root_link": "bsae", "tip_link": "tool0"}, r"no link 'bsae' \(root_link="),
    "bad tip": (_prismatic_arm(), {"tip_link": "tool9"}, r"no link 'tool9' \(tip_link="),
    "tip above root": (_prismatic_arm(), {"root_link": "link2", "tip_link": "link1"},
                       "tip_link 'link1' is not below root_link 'link2'"),
    "prismatic": (_prismatic_arm(), {"tip_link": "left_finger"}, "joint 'finger_l' .* is prismatic"),
    "no movable joint": (_prismatic_arm(), {"root_link": "link3", "tip_link": "tool0"}, "no movable joint"),
    "unparsable": ("<robot><link name='a'></robot>", {}, "not a valid URDF .*unparsable XML"),
    "not a robot": ("<sdf/>", {}, "not a valid URDF .*<sdf>"),
    "parser refuses": ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
                       '<parent link="a"/><child link="b"/><limit lower="-1" upper="1"/></joint></robot>', {},
                       "not a valid URDF between 'a' and 'b' .*effort"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_one_line_errors(case, tmp_path):
    text, kwargs, match = BAD[case]
    if text is not None:
        kwargs = {"urdf": tmp_path / "arm.urdf", **kwargs}
        kwargs["urdf"].write_text(text)
    with pytest.raises(ValueError, match=match) as e:
        load_robot(**kwargs)
    assert "\n" not in str(e.value)
    assert str(kwargs["urdf"]) in str(e.value)
