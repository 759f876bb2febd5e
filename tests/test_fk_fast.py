"""The fast FK path (:meth:`Robot.fk`) equals pytorch-kinematics' own FK (:meth:`Robot.fk_reference`)
in float32 and float64, for the UR10 and for generated serial revolute chains with arbitrary axes,
origins and fixed joints, on every code path (per-sample, batched, sliced batches)."""

import math

import pytest
import torch

from ur10fd.sim import kinematics
from ur10fd.sim.kinematics import Robot, dh_fk

# float32: both sides round differently (pk in float32 end to end); poses are O(1 m)
TOL = {torch.float64: 1e-12, torch.float32: 2e-5}
SIZES = (1, 3, 5, 257, 2 * kinematics._FK_CHUNK_N + 11)  # per-sample path, batched, several slices


def random_q(n, dof, seed=0, span=2 * math.pi):
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(n, dof, generator=g, dtype=torch.float64) * 2 - 1) * span


def random_chain_urdf(seed: int, n_revolute: int = 7) -> str:
    """A serial chain with random origins (xyz, rpy), random non-unit axes (some negative z, some
    exactly on x or y) and fixed joints between, before and after the revolute ones."""
    g = torch.Generator().manual_seed(seed)

    def u(lo, hi, k=3):
        return [lo + (hi - lo) * float(v) for v in torch.rand(k, generator=g, dtype=torch.float64)]

    special_axes = [(0, 0, -1), (1, 0, 0), (0, 2.5, 0), (0, 0, 1)]
    links, joints = ["base"], []

    def add(kind, axis=None):
        name = f"{kind[0]}{len(joints)}"
        child = f"link{len(joints)}"
        xyz, rpy = u(-0.5, 0.5), u(-math.pi, math.pi)
        body = (f'<joint name="{name}" type="{kind}"><parent link="{links[-1]}"/><child link="{child}"/>'
                f'<origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>')
        if kind == "revolute":
            body += (f'<axis xyz="{axis[0]!r} {axis[1]!r} {axis[2]!r}"/>'
                     '<limit lower="-3.1" upper="3.1" effort="1" velocity="1"/>')
        joints.append(body + "</joint>")
        links.append(child)

    add("fixed")
    for i in range(n_revolute):
        axis = special_axes[i] if i < len(special_axes) else u(-1, 1)
        add("revolute", axis)
        if i % 3 == 1:
            add("fixed")
    add("fixed")
    return (f'<?xml version="1.0" encoding="utf-8"?>\n<robot name="random{seed}">'
            + "".join(f'<link name="{ln}"/>' for ln in links) + "".join(joints) + "</robot>")


@pytest.fixture(scope="module", params=[1, 2])
def random_robot(request, tmp_path_factory):
    p = tmp_path_factory.mktemp("chains") / f"random{request.param}.urdf"
    p.write_text(random_chain_urdf(request.param))
    return Robot(p)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("n", SIZES)
def test_ur10_fast_fk_equals_pytorch_kinematics(robot, dtype, n):
    q = random_q(n, robot.dof, seed=n).to(dtype)
    T, ref = robot.fk(q), robot.fk_reference(q)
    assert T.shape == (n, 4, 4) and T.dtype == dtype
    assert (T - ref).abs().max() <= TOL[dtype]
    assert torch.equal(T[:, 3], ref[:, 3])  # the bottom row exactly [0 0 0 1]


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
@pytest.mark.parametrize("n", SIZES)
def test_random_chain_fast_fk_equals_pytorch_kinematics(random_robot, dtype, n):
    assert random_robot.dof == 7
    q = random_q(n, random_robot.dof, seed=100 + n).to(dtype)
    T, ref = random_robot.fk(q), random_robot.fk_reference(q)
    assert T.shape == (n, 4, 4) and T.dtype == dtype
    assert (T - ref).abs().max() <= TOL[dtype]
    assert torch.equal(T[:, 3], ref[:, 3])


def test_fast_fk_float64_exact_against_closed_form_every_path(robot):
    """The per-sample path and the batched path both keep float64 exactness (1e-7 m, 1e-9)."""
    for n in SIZES:
        q = random_q(n, 6, seed=7 + n)
        ref, T = dh_fk(q), robot.fk(q)
        assert (T[:, :3, 3] - ref[:, :3, 3]).abs().max() <= 1e-7
        assert (T[:, :3, :3] - ref[:, :3, :3]).abs().max() <= 1e-9


def test_batch_size_does_not_change_a_pose_float64(robot):
    q = random_q(64, 6, seed=3)
    whole = robot.fk(q)
    one_by_one = torch.cat([robot.fk(q[i:i + 1]) for i in range(64)])
    assert (whole - one_by_one).abs().max() <= 1e-14


def test_non_contiguous_input(robot):
    q = random_q(300, 12, seed=4)[:, ::2]  # a strided view (300, 6)
    assert not q.is_contiguous()
    assert (robot.fk(q) - robot.fk_reference(q.contiguous())).abs().max() <= TOL[torch.float64]


def test_gradients_flow_through_fast_fk(robot):
    q = random_q(16, 6, seed=5).requires_grad_(True)
    T = robot.fk(q)
    T[:, :3, 3].sum().backward()
    qr = q.detach().clone().requires_grad_(True)
    robot.fk_reference(qr)[:, :3, 3].sum().backward()
    assert (q.grad - qr.grad).abs().max() <= 1e-10


def test_rounded_right_angles_keep_float32_finite(tmp_path):
    """ROS URDFs write pi/2 as 1.57079632679 (cos = 5e-12): a folded column's leading term must be
    its largest, or the column program's tensors grow by 1/5e-12 per such joint (float32 inf)."""
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0.1 0.05" rpy="0 1.57079632679 0"/><axis xyz="0 1 0"/>'
        f'<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>' for i in range(8))
    p = tmp_path / "right_angles.urdf"
    links = "".join(f'<link name="l{i}"/>' for i in range(9))
    p.write_text(f'<robot name="r">{links}{joints}</robot>')
    robot = Robot(p)
    for n in (3, 257):  # per-sample and batched paths
        q = random_q(n, 8, seed=n)
        ref = robot.fk_reference(q)
        assert (robot.fk(q) - ref).abs().max() <= TOL[torch.float64]
        assert (robot.fk(q.float()).double() - ref).abs().max() <= TOL[torch.float32]


@pytest.mark.parametrize("name", ["ur10", "ur5", "ur3", "iiwa14"])
def test_compiled_chain_equals_robot_fk(name):
    from ur10fd.sim.fk import compile_chain
    from ur10fd.sim.robot import load_robot

    robot = load_robot(name)
    fk = compile_chain(robot.folded_transforms)
    q = (torch.rand(16, robot.dof, generator=torch.Generator().manual_seed(3), dtype=torch.float64) - 0.5) * 4 * math.pi
    ref = robot.fk(q)[:, :3, :].reshape(16, 12)
    got = torch.tensor([fk([math.cos(v) for v in row], [math.sin(v) for v in row]) for row in q.tolist()],
                       dtype=torch.float64)
    assert float((got - ref).abs().max()) < 1e-12
