"""The model-based feature kinds `evidence` and `joint_ls` (ur10fd.learn.features): the residual
projected on the pose Jacobian, checked against the least-squares baseline that computes the same
sums its own way (ur10fd.learn.baselines.LeastSquares), against injected offsets, and through the
training job, the saved checkpoint and the monitor's streaming diagnoser (streamed == batched)."""

import math

import numpy as np
import pytest
import torch

from ur10fd import jobs
from ur10fd.config.compose import compose_config
from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.learn.baselines import LeastSquares
from ur10fd.learn.features import EVIDENCE_DEG, EVIDENCE_MM, JOINT_LS_ITERS, JOINT_LS_PRIOR_DEG, get_features
from ur10fd.online.sample import check_motion
from ur10fd.online.streaming import StreamDiagnoser
from ur10fd.sim.jacobian import pose_jacobian
from ur10fd.sim.robot import load_robot

QUIET = ["trainer.progress=none", "trainer.figures=false", "trainer.tensorboard=false"]


def random_q(n, dof, seed=0, spread=math.pi):
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(n, dof, generator=g, dtype=torch.float64) - 0.5) * 2 * spread


def faulted(robot, q, offsets_deg):
    return robot.fk(q + torch.deg2rad(offsets_deg))


def noisy_pose(robot, q, seed=1):
    """Poses off their nominal ones by a random ~1 deg joint offset on every joint."""
    g = torch.Generator().manual_seed(seed)
    return faulted(robot, q, torch.randn(q.shape, generator=g, dtype=torch.float64))


@pytest.mark.parametrize("arm", ["ur10", "iiwa14"])
def test_evidence_is_the_least_squares_baselines_linear_sums(arm):
    robot = load_robot(arm)
    q = random_q(300, robot.dof, seed=3)
    T = noisy_pose(robot, q)
    X = get_features("evidence").compute(q, T, robot)
    dof = robot.dof
    assert X.shape == (300, 6 + 4 * dof) and X.dtype == torch.float64
    assert get_features("evidence").feature_names(dof)[6] == "s_q1" and get_features("evidence").dim_for(dof) == 6 + 4 * dof
    ls = LeastSquares(robot, position_mm=EVIDENCE_MM, orientation_deg=EVIDENCE_DEG)
    aWr, aWa, _ = ls._linear_sums(q, T)
    assert torch.allclose(X[:, 6:6 + dof], aWr, rtol=1e-9, atol=1e-9)
    assert torch.allclose(X[:, 6 + dof:6 + 2 * dof], aWa, rtol=1e-9, atol=1e-9)
    assert torch.allclose(X[:, :6], get_features("residual").compute(q, T, robot)[:, :6], atol=1e-12)
    assert torch.allclose(X[:, -2 * dof:], torch.cat((torch.sin(q), torch.cos(q)), 1), atol=0)


def test_evidence_gives_the_log_likelihood_ratio_of_a_single_joint_fault(robot):
    """d s_j - d^2 n_j / 2 = -(|r - J_j d|_W^2 - |r|_W^2) / 2 exactly (the quadratic identity)."""
    q = random_q(200, robot.dof, seed=5)
    T = noisy_pose(robot, q, seed=6)
    X = get_features("evidence").compute(q, T, robot)
    r, s, n = X[:, :6], X[:, 6:12], X[:, 12:18]
    J = pose_jacobian(robot, q)
    w = torch.tensor([EVIDENCE_MM ** -2] * 3 + [EVIDENCE_DEG ** -2] * 3, dtype=torch.float64)
    d = 0.37
    for j in range(robot.dof):
        e = r - J[:, :, j] * d
        llr = -0.5 * ((e * e * w).sum(1) - (r * r * w).sum(1))
        assert torch.allclose(d * s[:, j] - 0.5 * d * d * n[:, j], llr, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("arm", ["ur10", "iiwa14"])
def test_joint_ls_is_the_all_joint_least_squares_fit(arm):
    robot = load_robot(arm)
    q = random_q(200, robot.dof, seed=7)
    T = noisy_pose(robot, q, seed=8)
    X = get_features("joint_ls").compute(q, T, robot)
    dof = robot.dof
    assert X.shape == (200, 6 + 3 * dof)
    ls = LeastSquares(robot, position_mm=EVIDENCE_MM, orientation_deg=EVIDENCE_DEG, joints="all",
                      gauss_newton_iters=JOINT_LS_ITERS, offset_prior_deg=JOINT_LS_PRIOR_DEG)
    ref = ls.fit_all(q, T).offset_deg
    assert torch.allclose(X[:, 6:6 + dof], ref, rtol=1e-7, atol=1e-9)


def test_joint_ls_recovers_several_injected_offsets(robot):
    q = random_q(400, robot.dof, seed=9, spread=2.0)
    J = pose_jacobian(robot, q)
    good = torch.linalg.svdvals(J)[:, -1] > 0.2  # away from a singularity (mm/deg, deg/deg)
    g = torch.Generator().manual_seed(10)
    d = torch.zeros(400, robot.dof, dtype=torch.float64)
    for row in range(400):
        joints = torch.randperm(robot.dof, generator=g)[:2]
        d[row, joints] = (torch.rand(2, generator=g, dtype=torch.float64) + 0.1) * torch.tensor([1.0, -1.0], dtype=torch.float64)
    X = get_features("joint_ls").compute(q, faulted(robot, q, d), robot)
    err = (X[:, 6:12] - d).abs()[good]
    assert good.sum() > 200 and float(err.max()) < 1e-3  # the 100 deg prior biases a poorly conditioned pose a little
    linear_only = (torch.linalg.solve(J.transpose(1, 2) @ J, (J.transpose(1, 2) @ X[:, :6, None]))[..., 0] - d).abs()[good]
    assert float(linear_only.max()) > 10 * float(err.max())  # the Gauss-Newton steps matter at 1 deg


def test_the_jacobian_kinds_need_the_robot(robot):
    q = random_q(4, robot.dof)
    T = robot.fk(q)
    for name in ("evidence", "joint_ls"):
        kind = get_features(name)
        assert kind.needs_robot and kind.needs_nominal and kind.needs_q_cmd
        with pytest.raises(ValueError, match=f"feature kind '{name}' needs the robot"):
            kind(T, T, q)
        with pytest.raises(ValueError, match="joints but robot"):
            kind(T, T, q[:, :5], load_robot("ur10"))
    assert not get_features("residual").needs_robot


# ---- through training, the checkpoint and the monitor's diagnosers --------------------------------
RANDOM = ["trajectory=random", "trajectory.n_waypoints=3", "freq=20", "data.n_motions=6", "data.window=16"]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("jacfeat")
    runs = {
        "gru": QUIET + RANDOM + ["features=evidence", "scaler=zscore", "model=gru", "model.hidden_size=8",
                                 "trainer.max_epochs=2"],
        "heads": QUIET + ["features=joint_ls", "scaler=zscore", "model=mlp", "model.hidden=[16]", "task=fault_heads",
                          "fault=multi", "fault.size_deg=[0.5,1.0]", "freq=20", "trainer.max_epochs=3"],
    }
    out = {}
    for name, ov in runs.items():
        result = jobs.train(compose_config("train", ov), tmp / name, ov)
        out[name] = (tmp / name / "checkpoints" / "best.pt", result)
    return out


def test_a_sequence_model_trains_on_evidence_and_streams_as_it_runs_batched(trained, robot):
    path, result = trained["gru"]
    assert result["status"] == "completed" and len(result["feature_names"]) == 30
    d = load_diagnoser(path)
    assert d.feature == "evidence"
    q, nominal, T = check_motion(robot, 50)
    ref = d.diagnose(q, T)
    for fast in (True, False):
        diag = StreamDiagnoser(d, robot=robot, fast=fast)  # its construction checks streamed == batched
        assert diag.fast_features == fast and diag.computes_nominal == fast  # the Python-float Jacobian
        diag.reset()
        for k in range(50):
            ans, f, _ = diag(T[k].numpy(), None if k % 3 else nominal[k].numpy(), q[k].numpy())
            assert np.abs(ans["posteriors"] - ref["posteriors"][k].numpy()).max() < 1e-5
            want = get_features("evidence").compute(q[k:k + 1], T[k:k + 1], robot)[0].numpy()
            assert np.abs(f - want).max() <= 1e-9 * (1 + np.abs(want).max())


def test_a_per_sample_model_on_joint_ls_serves_every_answer(trained, robot):
    path, result = trained["heads"]
    assert result["status"] == "completed" and len(result["feature_names"]) == 24
    d = load_diagnoser(path)
    q, nominal, T = check_motion(robot, 20)
    out = d.diagnose(q, T)
    assert set(out) == {"posteriors", "joint_prob", "offset_deg"} and out["offset_deg"].shape == (20, robot.dof)
    diag = StreamDiagnoser(d, robot=robot)
    assert diag.answers == ("posteriors", "joint_prob", "offset_deg")
    for k in range(20):
        ans, _, _ = diag(T[k].numpy(), None, q[k].numpy())  # the nominal pose computed by the diagnoser
        for name in diag.answers:
            assert np.abs(ans[name] - out[name][k].numpy()).max() < 1e-5, name


@pytest.mark.parametrize("arm", ["ur10", "iiwa14"])
def test_the_compiled_chain_gives_every_joints_axis_and_origin(arm):
    from ur10fd.sim.fk import compile_chain
    from ur10fd.sim.jacobian import chain_frames

    robot = load_robot(arm)
    q = random_q(20, robot.dof, seed=12)
    z, o, T = chain_frames(robot, q)
    fk = compile_chain(robot.folded_transforms, axes=True)
    for k in range(20):
        v = fk(torch.cos(q[k]).tolist(), torch.sin(q[k]).tolist())
        assert len(v) == 12 + 6 * robot.dof
        assert np.allclose(np.array(v[:12]).reshape(3, 4), T[k, :3].numpy(), atol=1e-12)
        axes = np.array(v[12:]).reshape(robot.dof, 6)
        assert np.allclose(axes[:, :3], z[k].numpy(), atol=1e-12) and np.allclose(axes[:, 3:], o[k].numpy(), atol=1e-12)
