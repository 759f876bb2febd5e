"""Feature kinds: residuals against the nominal pose of the commanded joints, rotation vectors exact for tiny angles, 6D, sizes per dof.

Against float64 ground truth; names and sizes on the UR10, UR5 and iiwa14."""

import math

import pytest
import torch

from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.learn.data import plant_dataset
from ur10fd.learn.features import FEATURES, get_features, rotation_6d, rotvec
from ur10fd.sim.faults import Offset
from ur10fd.sim.plant import Plant
from ur10fd.sim.robot import load_robot
from ur10fd.sim.rotations import matrix_to_rotvec, rotvec_to_matrix
from ur10fd.sim.trajectory import make_trajectory

SEVEN = ["trajectory.start_deg=[0,10,0,-60,0,40,0]", "trajectory.end_deg=[30,-20,40,-90,30,60,45]"]


def random_q(n, dof, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(n, dof, generator=g, dtype=torch.float64) - 0.5) * 2 * math.pi


def axes(n, seed=0):
    a = torch.randn(n, 3, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    return a / a.norm(dim=-1, keepdim=True)


def perturbed(nominal, r_rad, t_m):
    """The measured pose R = R(r) R_nom, p = p_nom + t: the residual is exactly (t, r)."""
    T = nominal.clone()
    T[..., :3, :3] = rotvec_to_matrix(r_rad) @ nominal[..., :3, :3]
    T[..., :3, 3] = nominal[..., :3, 3] + t_m
    return T


# ---- rotation vectors: float64 ground truth --------------------------------------------------
@pytest.mark.parametrize("angle_deg", [1e-4, 1e-2, 0.5, 30.0, 89.99, 90.01, 150.0, 179.9, 180.0])
@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_rotvec_matches_float64_ground_truth(angle_deg, dtype):
    r = axes(200, seed=int(angle_deg * 100)) * math.radians(angle_deg)
    R = rotvec_to_matrix(r)  # float64 truth, then rounded to dtype
    got = rotvec(R.to(dtype)).to(torch.float64)
    assert got.dtype == torch.float64 and rotvec(R.to(dtype)).dtype == dtype
    err = (got - r).norm(dim=-1)
    if angle_deg == 180.0:  # r and -r are the same rotation
        err = torch.minimum(err, (got + r).norm(dim=-1))
    rel = float(err.max()) / math.radians(angle_deg)
    assert rel < (1e-13 if dtype == torch.float64 else 1e-6), rel
    assert float(got.norm(dim=-1).max()) <= math.pi * (1 + 1e-6)  # angle in [0, pi]


def test_acos_of_the_trace_would_lose_a_tiny_angle():
    """What the skew-part formula is for: in float32 the trace of a 1e-4 deg rotation is 3 exactly."""
    r = torch.tensor([[1e-4, -0.5e-4, 0.3e-4]], dtype=torch.float64) * math.pi / 180
    R32 = rotvec_to_matrix(r).float()
    trace = R32[0].diagonal().sum()
    assert float(torch.acos(((trace - 1) / 2).clamp(-1, 1))) == 0.0  # acos: everything lost
    assert float((rotvec(R32).double() - r).norm() / r.norm()) < 1e-6  # skew part: kept
    assert torch.equal(rotvec(torch.eye(3, dtype=torch.float32)[None]), torch.zeros(1, 3))


def test_rotvec_agrees_with_the_sims_quaternion_rotvec():
    r = axes(500, 3) * torch.rand(500, 1, generator=torch.Generator().manual_seed(4), dtype=torch.float64) * 3.1
    R = rotvec_to_matrix(r)
    assert float((rotvec(R) - matrix_to_rotvec(R)).abs().max()) < 1e-12


# ---- residual ----------------------------------------------------------------------------------
def test_residual_of_an_unfaulted_pose_is_zero(robot):
    traj = make_trajectory("linear")
    ds = plant_dataset(Plant(robot, Offset(0.5)), traj, 20, "residual", classes=[0, 3])
    healthy, faulty = ds.X[ds.y == 0], ds.X[ds.y == 3]
    assert ds.X.shape[1] == 18 and ds.feature_names == get_features("residual").feature_names(6)
    assert float(healthy[:, :6].abs().max()) < 1e-9  # measured == nominal: no residual
    assert float(faulty[:, :6].abs().max()) > 1.0  # a 0.5 deg joint offset: mm-sized residuals
    q = ds.q_cmd_rad[ds.y == 0]
    torch.testing.assert_close(healthy[:, 6:12], torch.sin(q), rtol=0, atol=1e-15)
    torch.testing.assert_close(healthy[:, 12:], torch.cos(q), rtol=0, atol=1e-15)


@pytest.mark.parametrize("dtype, tol_mm, tol_deg", [(torch.float64, 1e-9, 1e-10), (torch.float32, 1e-3, 2e-5)])
def test_a_known_small_rotation_and_translation_is_recovered(robot, dtype, tol_mm, tol_deg):
    n = 64
    q = random_q(n, 6, seed=1)
    nominal = robot.fk(q)
    g = torch.Generator().manual_seed(2)
    r = axes(n, 5) * torch.logspace(-4, 0, n, dtype=torch.float64)[:, None] * math.pi / 180  # 1e-4 .. 1 deg
    t = (torch.rand(n, 3, generator=g, dtype=torch.float64) - 0.5) * 2e-3  # +-1 mm
    T = perturbed(nominal, r, t)
    X = get_features("residual").compute(q.to(dtype), T.to(dtype), robot)
    assert X.dtype == dtype and X.shape == (n, 18)
    X = X.double()
    assert float((X[:, :3] - t * 1000).abs().max()) < tol_mm
    rel = ((X[:, 3:6] - torch.rad2deg(r)).norm(dim=-1) / torch.rad2deg(r).norm(dim=-1))
    assert float((X[:, 3:6] - torch.rad2deg(r)).abs().max()) < tol_deg
    if dtype == torch.float64:
        assert float(rel.max()) < 1e-6  # 1e-4 deg keeps six digits
    # residual_6d sees the same rotation: (R - I) columns 1-2 = (0, rz, -ry, -rz, 0, rx) to first order
    X6 = get_features("residual_6d").compute(q, T, robot)
    rd = torch.rad2deg(r)
    first = torch.stack((torch.zeros(n, dtype=torch.float64), rd[:, 2], -rd[:, 1], -rd[:, 2],
                         torch.zeros(n, dtype=torch.float64), rd[:, 0]), -1)
    second = (r.norm(dim=-1, keepdim=True) ** 2) * 180 / math.pi  # theta^2 (rad) in the deg-scaled units
    assert bool(((X6[:, 3:9] - first).abs() <= second).all())
    torch.testing.assert_close(X6[:, 3:9], rotation_6d(rotvec_to_matrix(r)), rtol=0, atol=1e-9)
    torch.testing.assert_close(X6[:, :3], X[:, :3].to(X6.dtype), rtol=0, atol=1e-9 if dtype == torch.float64 else 1e-3)


def test_residual_needs_the_nominal_pose_and_the_commanded_joints(robot):
    q = random_q(3, 6)
    T = robot.fk(q)
    feats = get_features("residual")
    with pytest.raises(ValueError, match="needs the nominal pose"):
        feats(T, None, q)
    with pytest.raises(ValueError, match="needs the commanded joints"):
        feats(T, T, None)
    with pytest.raises(ValueError, match="needs the robot"):
        feats.compute(q, T, None)
    with pytest.raises(ValueError, match=r"q_cmd has shape \(2, 6\)"):
        feats(T, T, q[:2])


def test_rotation_6d_is_the_identitys_zero_and_inverts():
    assert torch.equal(rotation_6d(torch.eye(3, dtype=torch.float64)[None]), torch.zeros(1, 6, dtype=torch.float64))
    r = axes(100, 7) * torch.linspace(0.0, 3.1, 100, dtype=torch.float64)[:, None]
    R = rotvec_to_matrix(r)
    six = rotation_6d(R) * math.pi / 180
    eye = torch.eye(3, dtype=torch.float64)
    a, b = six[:, :3] + eye[0], six[:, 3:] + eye[1]
    back = torch.stack((a, b, torch.linalg.cross(a, b)), -1)  # columns 1, 2 and their cross product
    assert float((back - R).abs().max()) < 1e-12


def test_pose_rotvec_is_position_and_rotation_vector(robot):
    q = random_q(16, 6, 3)
    T = robot.fk(q)
    X = get_features("pose_rotvec")(T)
    assert X.shape == (16, 6) and get_features("pose_rotvec").names == ("x_mm", "y_mm", "z_mm", "rx_deg", "ry_deg", "rz_deg")
    torch.testing.assert_close(X[:, :3], T[:, :3, 3] * 1000, rtol=0, atol=0)
    torch.testing.assert_close(rotvec_to_matrix(torch.deg2rad(X[:, 3:])), T[:, :3, :3], rtol=0, atol=1e-12)


# ---- names and sizes follow the dof -----------------------------------------------------------
@pytest.mark.parametrize("urdf, dof", [("ur10", 6), ("ur5", 6), ("iiwa14", 7)])
def test_dims_follow_the_dof(urdf, dof):
    robot = load_robot(urdf)
    assert robot.dof == dof
    res, six = get_features("residual"), get_features("residual_6d")
    names = res.feature_names(dof)
    assert res.dim_for(dof) == len(names) == 6 + 2 * dof and six.dim_for(dof) == 9 + 2 * dof
    assert names[:6] == ("dx_mm", "dy_mm", "dz_mm", "rx_deg", "ry_deg", "rz_deg")
    assert names[6:] == tuple(f"sin_q{j}" for j in range(1, dof + 1)) + tuple(f"cos_q{j}" for j in range(1, dof + 1))
    assert six.feature_names(dof)[3:9] == ("c1x_deg", "c1y_deg", "c1z_deg", "c2x_deg", "c2y_deg", "c2z_deg")
    q = random_q(5, dof, 9)
    T = robot.fk(q)
    assert res.compute(q, T, robot).shape == (5, 6 + 2 * dof)
    assert six.compute(q, T, robot).shape == (5, 9 + 2 * dof)
    assert float(res.compute(q, T, robot)[:, :6].abs().max()) < 1e-9
    for name in ("pose_rpy", "pose_quat", "pose_rotvec"):  # pose kinds: one size for every arm
        assert FEATURES.get(name).dim_for(dof) == FEATURES.get(name).dim


def test_per_joint_kinds_need_the_dof():
    with pytest.raises(ValueError, match="has columns per joint: use feature_names"):
        get_features("residual").names
    with pytest.raises(ValueError, match="dof must be an integer >= 1"):
        get_features("residual").dim_for(0)
    assert get_features("pose_quat").dim == 7 and get_features("pose_rpy").names[3] == "roll_deg"


def test_a_residual_model_for_a_seven_joint_arm_is_built_with_its_size():
    cfg = compose_config("train", ["robot=iiwa14", *SEVEN, "features=residual", "model=mlp"])
    validate(cfg)
    from ur10fd.config.build import build_learner, build_scenario

    sc = build_scenario(cfg)
    model = build_learner(cfg, sc).model
    assert model.in_features == 20 and model.n_classes == 8


def test_residual_polar_is_residual_in_log_magnitude_and_direction():
    robot = load_robot()
    q = random_q(64, 6, seed=3)
    nominal = robot.fk(q)
    r = axes(64, seed=4) * torch.deg2rad(torch.full((64, 1), 0.3, dtype=torch.float64))
    t = axes(64, seed=5) * 0.002  # 2 mm
    polar = get_features("residual_polar").compute(q, perturbed(nominal, r, t), robot)
    plain = get_features("residual").compute(q, perturbed(nominal, r, t), robot)
    assert polar.shape == (64, 26) and get_features("residual_polar").feature_names(7)[-1] == "cos_q7"
    dp, dr = plain[:, :3], plain[:, 3:6]
    assert torch.allclose(polar[:, 0], torch.log(dp.norm(dim=-1) + 1e-3), atol=1e-12)
    assert torch.allclose(polar[:, 0], torch.log(torch.tensor(2.0 + 1e-3, dtype=torch.float64)), atol=1e-9)
    assert torch.allclose(polar[:, 4], torch.log(torch.tensor(0.3 + 1e-4, dtype=torch.float64)), atol=1e-9)
    assert torch.allclose(polar[:, 1:4] * (2.0 + 1e-3), dp, atol=1e-9)
    assert torch.allclose(polar[:, 5:8] * (0.3 + 1e-4), dr, atol=1e-9)
    Rt = nominal[:, :3, :3].transpose(1, 2)
    assert torch.allclose(polar[:, 8:11], (Rt @ polar[:, 1:4, None])[..., 0], atol=1e-12)
    assert torch.allclose(polar[:, 11:14], (Rt @ polar[:, 5:8, None])[..., 0], atol=1e-12)
    assert torch.equal(polar[:, 14:], plain[:, 6:])
    # an unfaulted pose: the magnitudes sit at their floors, the directions at 0
    zero = get_features("residual_polar").compute(q, nominal, robot)
    assert torch.allclose(zero[:, 0], torch.full((64,), math.log(1e-3), dtype=torch.float64), atol=1e-6)
    assert zero[:, 1:4].abs().max() < 1e-6 and zero[:, 5:8].abs().max() < 1e-6
