"""Kinematics: the committed URDFs are generated from their DH tables, and their FK equals the closed-form DH product."""

import math

import pytest
import torch
from entry_points import script_in_process

from ur10fd.sim.kinematics import (
    DEFAULT_URDF,
    DH_TABLES,
    UR10_DH,
    Robot,
    dh_fk,
    dh_to_urdf,
    load_robot,
)


def random_q(n, dtype=torch.float64, seed=0):
    g = torch.Generator().manual_seed(seed)
    return ((torch.rand(n, 6, generator=g, dtype=torch.float64) * 2 - 1) * 2 * math.pi).to(dtype)


def test_fk_equals_closed_form_dh_float64(robot):
    q = random_q(10_000)
    ref = dh_fk(q)
    for T in (robot.fk(q), robot.fk_reference(q)):
        assert T.shape == (10_000, 4, 4) and T.dtype == torch.float64
        assert (T[:, :3, 3] - ref[:, :3, 3]).abs().max() <= 1e-7
        assert (T[:, :3, :3] - ref[:, :3, :3]).abs().max() <= 1e-9
        assert torch.equal(T[:, 3], ref[:, 3])


def test_fk_float32_close_to_float64(robot):
    q = random_q(2000)
    T32 = robot.fk(q.float())
    assert T32.dtype == torch.float32
    assert (T32.double() - dh_fk(q)).abs().max() < 5e-6
    assert (robot.fk_reference(q.float()).double() - dh_fk(q)).abs().max() < 5e-6


def test_joint_names_and_limits(robot):
    assert robot.dof == 6
    assert robot.joint_names[0] == "shoulder_pan_joint" and robot.joint_names[-1] == "wrist_3_joint"
    assert torch.allclose(robot.upper_rad, torch.full((6,), 2 * math.pi, dtype=torch.float64))
    assert torch.allclose(robot.lower_rad, -robot.upper_rad)


def test_committed_urdf_is_generated_from_dh_table():
    assert DEFAULT_URDF.read_text() == dh_to_urdf(UR10_DH, "ur10")
    for name, dh in DH_TABLES.items():
        assert (DEFAULT_URDF.parent / f"{name}.urdf").read_text() == dh_to_urdf(dh, name), name
    code, out, err = script_in_process(DEFAULT_URDF.parent.parent / "scripts" / "make_ur10_urdf.py", ["--check"])
    assert code == 0, out + err
    assert out.count("up to date") == len(DH_TABLES)


def test_check_reports_a_stale_urdf(tmp_path):
    for name, dh in DH_TABLES.items():
        (tmp_path / f"{name}.urdf").write_text(dh_to_urdf(dh, name))
    (tmp_path / "ur5.urdf").write_text(dh_to_urdf(DH_TABLES["ur5"], "ur5").replace("0.39225", "0.3922"))
    code, out, _ = script_in_process(DEFAULT_URDF.parent.parent / "scripts" / "make_ur10_urdf.py",
                                     ["--check", "--dir", str(tmp_path)])
    assert code == 1 and "ur5.urdf: STALE" in out and out.count("up to date") == len(DH_TABLES) - 1


def test_tilted_axis_and_fixed_joints_match_pytorch_kinematics(tmp_path):
    """The fast path must hold for any serial revolute chain, not only z axes and DH origins."""
    urdf = """<?xml version="1.0" encoding="utf-8"?>
<robot name="odd"><link name="b"/><link name="l1"/><link name="m"/><link name="l2"/><link name="t"/>
<joint name="j1" type="revolute"><parent link="b"/><child link="l1"/>
 <origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 0.1"/><axis xyz="0 1 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
<joint name="fx" type="fixed"><parent link="l1"/><child link="m"/><origin xyz="0 0 0.25" rpy="0 1.0 0"/></joint>
<joint name="j2" type="revolute"><parent link="m"/><child link="l2"/>
 <origin xyz="0.4 0 0" rpy="0 0 0.5"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
<joint name="tip" type="fixed"><parent link="l2"/><child link="t"/><origin xyz="0 0.1 0" rpy="0 0 0"/></joint>
</robot>"""
    p = tmp_path / "odd.urdf"
    p.write_text(urdf)
    r = Robot(p)
    assert r.dof == 2 and r.joint_names == ["j1", "j2"]
    q = (torch.rand(500, 2, dtype=torch.float64) * 2 - 1) * 3
    assert (r.fk(q) - r.fk_reference(q)).abs().max() < 1e-12


def test_joint6_offset_moves_orientation_only(robot):
    q = random_q(500)
    dq = torch.zeros(6, dtype=torch.float64)
    dq[5] = math.radians(1.0)
    a, b = robot.fk(q), robot.fk(q + dq)
    assert (a[:, :3, 3] - b[:, :3, 3]).abs().max() < 1e-12
    assert (a[:, :3, :3] - b[:, :3, :3]).abs().max() > 1e-3


@pytest.mark.parametrize(
    "bad, match",
    [
        (torch.zeros(5, 5, dtype=torch.float64), r"shape \(N, 6\)"),
        (torch.zeros(6, dtype=torch.float64), r"shape \(N, 6\)"),
        (torch.full((2, 6), float("nan"), dtype=torch.float64), "NaN"),
        (torch.zeros(2, 6, dtype=torch.int64), "float32 or float64"),
    ],
)
def test_fk_rejects_bad_input(robot, bad, match):
    with pytest.raises(ValueError, match=match):
        robot.fk(bad)


def test_missing_urdf(tmp_path):
    with pytest.raises(ValueError, match="urdf .*nope.urdf' does not exist and is not a shipped robot"):
        load_robot(tmp_path / "nope.urdf")


def test_branched_urdf_is_not_serial(tmp_path):
    p = tmp_path / "tree.urdf"
    p.write_text("""<robot name="tree"><link name="b"/><link name="x"/><link name="y"/>
<joint name="a" type="revolute"><parent link="b"/><child link="x"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<joint name="c" type="revolute"><parent link="b"/><child link="y"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>""")
    with pytest.raises(ValueError, match="not a serial chain"):
        load_robot(p)


def test_garbage_urdf(tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text("this is not xml")
    with pytest.raises(ValueError, match="not a valid URDF"):
        load_robot(p)
