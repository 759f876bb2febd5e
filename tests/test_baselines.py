"""The honest baselines (ur10fd.learn.baselines) and the pose Jacobian (ur10fd.sim.jacobian).

The noise here is drawn by the tests themselves, exactly per the baselines' model (position +
N(0, sp^2) mm, rotation exp([w]x) R with w ~ N(0, sr^2) deg, left-multiplied), so they do not
depend on any measurement kind.
"""

import inspect
import math
import typing

import numpy as np
import pytest
import torch

from ur10fd.learn.baselines import BASELINES, Bayes, LeastSquares, make_baseline
from ur10fd.learn.features import rotvec_deg
from ur10fd.learn.windows import causal_window_sum, record_starts
from ur10fd.sim.faults import Offset, inject
from ur10fd.sim.jacobian import pose_jacobian, split_frames
from ur10fd.sim.rotations import matrix_to_rotvec, rotvec_to_matrix
from ur10fd.sim.trajectory import make_trajectory

F64 = torch.float64




def _robot(request, name):
    return request.getfixturevalue({"ur10": "ur10", "iiwa14": "iiwa"}[name])


# --------------------------------------------------------------------------------------------
# Sample makers
# --------------------------------------------------------------------------------------------
def uniform_q(robot, n, g):
    lo, hi = robot.lower_rad.clamp(min=-math.pi), robot.upper_rad.clamp(max=math.pi)
    return lo + (hi - lo) * torch.rand(n, robot.dof, generator=g, dtype=F64)


def faulty(q, y, sign, deg):
    """q with class y's joint (y = 0: none) offset by sign * deg, through ur10fd.sim.faults.inject."""
    dof = q.shape[1]
    mask = torch.nn.functional.one_hot(y, dof + 1)[:, 1:].bool()
    out = q.clone()
    for sgn in (1.0, -1.0):
        sel = sign == sgn
        out[sel] = inject(q[sel], torch.zeros(int(sel.sum()), dtype=F64), mask[sel], Offset(offset_deg=sgn * deg))
    return out


def iid_samples(robot, n_per, deg, seed):
    """n_per samples per class at uniform random configurations, random signs: (q, y, pose)."""
    g = torch.Generator().manual_seed(seed)
    n = n_per * (robot.dof + 1)
    q = uniform_q(robot, n, g)
    y = torch.arange(robot.dof + 1).repeat_interleave(n_per)
    sign = torch.where(torch.rand(n, generator=g) < 0.5, -1.0, 1.0).to(F64)
    return q, y, robot.fk(faulty(q, y, sign, deg))


def record_samples(robot, per_class, seconds, hz, deg, seed):
    """``per_class`` records per class along fresh random motions (sign alternating by record):
    (q, y, pose, t_s); t_s restarts at 0 with each record."""
    traj = make_trajectory("random", seed=seed, duration_s=seconds, robot=robot)
    qs, ys, ss, ts = [], [], [], []
    k = seed
    for c in range(robot.dof + 1):
        for r in range(per_class):
            k += 1
            t, q = traj.resample(k).sample(hz)
            qs.append(q)
            ts.append(t)
            ys.append(torch.full((len(t),), c))
            ss.append(torch.full((len(t),), 1.0 if r % 2 == 0 else -1.0, dtype=F64))
    q, y, sign = torch.cat(qs), torch.cat(ys), torch.cat(ss)
    return q, y, robot.fk(faulty(q, y, sign, deg)), torch.cat(ts)


def add_noise(T, sp_mm, sr_deg, seed):
    g = torch.Generator().manual_seed(seed)
    out = T.clone()
    out[:, :3, 3] += torch.randn(len(T), 3, generator=g, dtype=F64) * (sp_mm / 1000.0)
    w = torch.deg2rad(torch.randn(len(T), 3, generator=g, dtype=F64) * sr_deg)
    out[:, :3, :3] = rotvec_to_matrix(w) @ T[:, :3, :3]
    return out


def accuracy(P, y):
    return float((P.argmax(1) == y).double().mean())


# --------------------------------------------------------------------------------------------
# The Jacobian
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["ur10", "iiwa14"])
def test_jacobian_matches_central_differences_of_fk(request, name):
    robot = _robot(request, name)
    q = uniform_q(robot, 40, torch.Generator().manual_seed(3))
    J, T = pose_jacobian(robot, q, with_pose=True)
    assert J.shape == (40, 6, robot.dof) and J.dtype == F64
    assert float((T - robot.fk(q)).abs().max()) < 1e-12
    h = 1e-5  # rad
    fd = torch.empty_like(J)
    for j in range(robot.dof):
        e = torch.zeros(robot.dof, dtype=F64)
        e[j] = h
        Tp, Tm = robot.fk(q + e), robot.fk(q - e)
        fd[:, :3, j] = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h) * 1000.0 * math.pi / 180.0  # mm/deg
        # the base-frame (left) rotation: R(q + h) = exp([z h]x) R(q): rotvec(R(q+h) R(q-h)^T) / 2h
        fd[:, 3:, j] = matrix_to_rotvec(Tp[:, :3, :3] @ Tm[:, :3, :3].transpose(1, 2)) / (2 * h)
    rel = (J - fd).abs().amax(dim=1) / J.abs().amax(dim=1)  # per sample and joint column
    assert float(rel.max()) < 1e-7, float(rel.max())
    # every joint axis is a unit vector; the chain split reassembles the pose at every joint
    assert torch.allclose(torch.linalg.vector_norm(J[:, 3:], dim=1), torch.ones(40, robot.dof, dtype=F64), atol=1e-12)
    P, S = split_frames(robot, q)
    assert P.shape == (40, robot.dof, 3, 4) and S.shape == (40, robot.dof, 4, 4)
    assert float((P @ S - T[:, None, :3, :]).abs().max()) < 1e-12


def test_rotvec_deg_matches_the_general_rotvec_at_every_angle():
    g = torch.Generator().manual_seed(5)
    for scale in (1e-9, 1e-4, 0.3, 2.0, 3.1):  # rad; 2.0 and 3.1 take the wide-angle branch
        w = torch.randn(200, 3, generator=g, dtype=F64)
        w = w / torch.linalg.vector_norm(w, dim=1, keepdim=True) * scale * torch.rand(200, 1, generator=g, dtype=F64)
        R = rotvec_to_matrix(w)
        assert float((rotvec_deg(R) - torch.rad2deg(w)).abs().max()) < 1e-9


# --------------------------------------------------------------------------------------------
# bayes
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["ur10", "iiwa14"])
def test_noise_free_baselines_are_perfect_on_random_configurations(request, name):
    robot = _robot(request, name)
    q, y, T = iid_samples(robot, 250, 0.1, seed=11)
    for base in ("bayes", "ls"):
        P = make_baseline(base, robot, fault_deg=0.1).diagnose(q, T)
        assert P.shape == (len(y), robot.dof + 1) and P.dtype == F64
        assert accuracy(P, y) == 1.0, (base, accuracy(P, y))
        assert float(P[torch.arange(len(y)), y].min()) > 0.999


def _brute_force_posterior(robot, q, T, fault_deg, sp, sr, window, t_s, prior=None):
    """The bayes posteriors sample by sample: per-pose FK, general rotvec, explicit sums."""
    n, dof = q.shape
    hyps = [(None, 0.0)] + [(j, sgn * fault_deg) for j in range(dof) for sgn in (1.0, -1.0)]
    ll = np.zeros((n, len(hyps)))
    for k in range(n):
        for h, (j, deg) in enumerate(hyps):
            qh = q[k:k + 1].clone()
            if j is not None:
                qh[0, j] += math.radians(deg)
            Tc = robot.fk(qh)[0]
            ep = (T[k, :3, 3] - Tc[:3, 3]) * 1000.0
            er = torch.rad2deg(matrix_to_rotvec(T[k, :3, :3] @ Tc[:3, :3].T))
            ll[k, h] = -0.5 * (float(ep @ ep) / sp ** 2 + float(er @ er) / sr ** 2)
    start = 0
    logp0 = math.log(prior) if prior is not None else math.log(1.0 / (dof + 1))
    logpj = math.log((1 - prior) / dof) if prior is not None else math.log(1.0 / (dof + 1))
    out = np.zeros((n, dof + 1))
    for k in range(n):
        if k > 0 and t_s[k] < t_s[k - 1]:
            start = k
        s = ll[max(start, k - window + 1):k + 1].sum(0)
        cls = [s[0] + logp0]
        for j in range(dof):
            a, b = s[1 + 2 * j], s[2 + 2 * j]
            m = max(a, b)
            cls.append(m + math.log(0.5 * (math.exp(a - m) + math.exp(b - m))) + logpj)
        m = max(cls)
        e = [math.exp(c - m) for c in cls]
        out[k] = [v / sum(e) for v in e]
    return torch.from_numpy(out)


@pytest.mark.parametrize("window, prior", [(1, None), (3, None), (4, 0.3)])
def test_bayes_agrees_with_a_brute_force_per_sample_computation(ur10, window, prior):
    q, y, T, t = record_samples(ur10, 1, 0.2, 50.0, 0.1, seed=21)  # 7 records of 10 samples
    T = add_noise(T, 0.5, 0.05, seed=22)
    keep = torch.arange(0, len(y), 2)  # 35 rows; records of 5, t_s restarting between them
    q, T, t = q[keep], T[keep], t[keep]
    b = make_baseline("bayes", ur10, fault_deg=0.1, position_mm=0.5, orientation_deg=0.05, window=window,
                      no_fault_prior=prior)
    P = b.diagnose(q, T, t)
    ref = _brute_force_posterior(ur10, q, T, 0.1, 0.5, 0.05, window, t.tolist(), prior)
    assert float((P - ref).abs().max()) < 1e-9
    assert 0.01 < float(P.max(1).values.min())  # not degenerate: the noise leaves doubt to compare
    assert float(P.max(1).values.min()) < 0.99


def test_bayes_is_at_least_as_accurate_as_ls_under_noise(ur10):
    q, y, T = iid_samples(ur10, 1500, 0.1, seed=31)
    T = add_noise(T, 0.5, 0.05, seed=32)
    kw = dict(fault_deg=0.1, position_mm=0.5, orientation_deg=0.05)
    acc_b = accuracy(make_baseline("bayes", ur10, **kw).diagnose(q, T), y)
    acc_l = accuracy(make_baseline("ls", ur10, **kw).diagnose(q, T), y)
    print(f"0.5 mm / 0.05 deg, 0.1 deg fault, 7 x 1500: bayes {acc_b:.4f}, ls {acc_l:.4f}")
    assert 0.3 < acc_l <= acc_b < 0.95  # the noise makes it hard; the optimal rule still wins


def test_a_window_improves_bayes_under_noise_and_stops_at_record_starts(ur10):
    q, y, T, t = record_samples(ur10, 4, 1.0, 100.0, 0.1, seed=41)  # 7 x 4 records of 100
    T = add_noise(T, 0.5, 0.05, seed=42)
    kw = dict(fault_deg=0.1, position_mm=0.5, orientation_deg=0.05)
    b1, b10 = make_baseline("bayes", ur10, **kw), make_baseline("bayes", ur10, window=10, **kw)
    P1, P10 = b1.diagnose(q, T, t), b10.diagnose(q, T, t)
    acc1, acc10 = accuracy(P1, y), accuracy(P10, y)
    print(f"bayes window 1 {acc1:.4f}, window 10 {acc10:.4f}")
    assert acc10 > acc1 + 0.2
    firsts = torch.nonzero(t == 0).flatten()
    assert len(firsts) == 28
    assert torch.equal(P10[firsts], P1[firsts])  # a window never reaches into the previous record
    P10_untimed = b10.diagnose(q, T)  # without t_s the rows form one record: windows cross
    assert not torch.allclose(P10_untimed[firsts[1:]], P1[firsts[1:]])
    assert torch.equal(P10_untimed[firsts[0]], P1[firsts[0]])


def test_causal_window_sum_is_the_windowed_sum():
    g = torch.Generator().manual_seed(7)
    x = torch.randn(50, 3, generator=g, dtype=F64)
    t = torch.cat([torch.arange(20.0), torch.arange(13.0), torch.arange(17.0)]).to(F64)
    starts = record_starts(t, 50)
    assert starts.tolist() == [0] * 20 + [20] * 13 + [33] * 17
    for w in (1, 2, 5, 60):
        ref = torch.stack([x[max(int(starts[k]), k - w + 1):k + 1].sum(0) for k in range(50)])
        assert torch.allclose(causal_window_sum(x, w, starts), ref, rtol=0, atol=1e-12)


def test_bayes_posteriors_are_probabilities_without_underflow(ur10):
    q, y, T = iid_samples(ur10, 40, 0.1, seed=51)
    far = ur10.fk(q + torch.deg2rad(torch.tensor([20.0, -15, 10, 0, 5, 30], dtype=F64)))  # no hypothesis is near
    for kw in (dict(), dict(position_mm=0.1, orientation_deg=0.01, window=7), dict(position_mm=2.0, orientation_deg=0.5)):
        b = make_baseline("bayes", ur10, fault_deg=0.1, **kw)
        for pose in (T, far, add_noise(T, 1.0, 0.1, seed=52)):
            P = b.diagnose(q, pose)
            assert bool(torch.isfinite(P).all()) and float(P.min()) >= 0.0
            assert float((P.sum(1) - 1).abs().max()) < 1e-12


# --------------------------------------------------------------------------------------------
# ls
# --------------------------------------------------------------------------------------------
def _offset_errors(robot, deg, iters, seed):
    g = torch.Generator().manual_seed(seed)
    n = 300
    q = uniform_q(robot, n, g)
    y = torch.randint(1, robot.dof + 1, (n,), generator=g)
    sign = torch.where(torch.rand(n, generator=g) < 0.5, -1.0, 1.0).to(F64)
    T = robot.fk(faulty(q, y, sign, deg))
    ls = make_baseline("ls", robot, fault_deg=deg, gauss_newton_iters=iters)
    est = ls.estimate_offsets_deg(q, T)
    assert est.shape == (n, robot.dof)
    return float((est[torch.arange(n), y - 1] - sign * deg).abs().max())


def test_ls_recovers_a_small_offset(ur10):
    err = _offset_errors(ur10, 0.1, 0, seed=61)
    print(f"ls 0.1 deg offset, linear: max error {err:.3e} deg")
    assert err < 1e-3


def test_gauss_newton_improves_a_large_offset(ur10, iiwa):
    for robot in (ur10, iiwa):
        lin, gn = _offset_errors(robot, 1.0, 0, seed=62), _offset_errors(robot, 1.0, 2, seed=62)
        print(f"{robot.name}: ls 1 deg offset: linear {lin:.3e} deg, Gauss-Newton (2) {gn:.3e} deg")
        assert gn < lin / 100 and gn < 1e-9


def test_gauss_newton_evaluations_equal_the_fk(ur10):
    """The closed-form per-offset evaluation of the window sums equals robot.fk at q + delta e_j,
    including residuals beyond 90 deg (the general-rotvec branch)."""
    g = torch.Generator().manual_seed(71)
    n, dof, w = 9, ur10.dof, 3
    q = uniform_q(ur10, n, g)
    T = add_noise(ur10.fk(uniform_q(ur10, n, g)), 1.0, 0.1, seed=72)  # far from q_cmd's poses
    t = torch.tensor([0.0, 1, 2, 3, 0, 1, 2, 3, 4], dtype=F64)
    starts = record_starts(t, n)
    delta = torch.randn(n, dof, generator=g, dtype=F64) * 30.0
    ls = LeastSquares(ur10, position_mm=0.3, orientation_deg=0.02, window=w)
    got = ls._at_offsets(q, T, starts, delta)
    wts = ls.weights
    ref = [torch.zeros(n, dof, dtype=F64) for _ in range(3)]
    for k in range(n):
        for i in range(max(int(starts[k]), k - w + 1), k + 1):
            for j in range(dof):
                qj = q[i:i + 1].clone()
                qj[0, j] += math.radians(float(delta[k, j]))
                J, Tj = pose_jacobian(ur10, qj, with_pose=True)
                r = ls.residual(robot_fk := ur10.fk(qj), T[i:i + 1])[0]
                assert float((robot_fk - Tj).abs().max()) < 1e-12
                ref_r = torch.cat(((T[i, :3, 3] - robot_fk[0, :3, 3]) * 1000,
                                   torch.rad2deg(matrix_to_rotvec(T[i, :3, :3] @ robot_fk[0, :3, :3].T))))
                assert float((r - ref_r).abs().max()) < 1e-9
                a = J[0, :, j]
                ref[0][k, j] += float((a * wts * r).sum())
                ref[1][k, j] += float((a * wts * a).sum())
                ref[2][k, j] += float((r * wts * r).sum())
    for x, rx in zip(got, ref):
        assert torch.allclose(x, rx, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("window, iters", [(1, 0), (3, 0), (3, 1)])
def test_ls_posteriors_are_probabilities_whose_argmax_is_the_decision(ur10, window, iters):
    q, y, T, t = record_samples(ur10, 1, 0.4, 50.0, 0.1, seed=81)
    T = add_noise(T, 0.5, 0.05, seed=82)
    ls = make_baseline("ls", ur10, fault_deg=0.1, position_mm=0.5, orientation_deg=0.05, window=window,
                       gauss_newton_iters=iters)
    fit = ls.fit(q, T, t)
    n = len(y)
    P = fit.posterior
    assert P.shape == (n, 7) and float(P.min()) >= 0 and float((P.sum(1) - 1).abs().max()) < 1e-12
    assert torch.equal(fit.chosen, fit.cost.argmin(1) + 1)
    d = fit.offset_deg[torch.arange(n), fit.chosen - 1].abs()
    assert torch.equal(fit.decision, torch.where(d < 0.05, 0, fit.chosen))
    assert torch.equal(P.argmax(1), fit.decision)
    assert 0 < int((fit.decision == 0).sum()) < n  # both outcomes occur
    assert torch.equal(ls.diagnose(q, T, t), P)
    # the threshold exactly at a sample's |delta|: not under it, so a fault, and argmax agrees
    k = int(torch.nonzero(fit.decision == 0).flatten()[0])
    edge = make_baseline("ls", ur10, threshold_deg=float(d[k]), position_mm=0.5, orientation_deg=0.05,
                         window=window, gauss_newton_iters=iters).fit(q, T, t)
    assert int(edge.decision[k]) == int(fit.chosen[k]) == int(edge.posterior[k].argmax())


# --------------------------------------------------------------------------------------------
# The objects, their parameters and inputs
# --------------------------------------------------------------------------------------------
def test_registry_attributes_and_input_kinds(ur10):
    assert BASELINES.names() == ["bayes", "ls"]
    b = make_baseline("bayes", ur10, fault_deg=0.1, position_mm=0.1, orientation_deg=0.01)
    assert isinstance(b, Bayes) and b.kind == "baseline" and b.robot_dof == 6
    assert b.class_names == ["no_fault"] + [f"joint{j}" for j in range(1, 7)]
    assert b.source == "bayes(fault_deg=0.1, position_mm=0.1, orientation_deg=0.01)"
    ls = make_baseline("ls", ur10, fault_deg=0.1, window=5, gauss_newton_iters=2)
    assert ls.source == "ls(threshold_deg=0.05, position_mm=0, orientation_deg=0, window=5, gauss_newton_iters=2)"
    assert ls.class_names == b.class_names and ls.kind == "baseline"
    q, y, T = iid_samples(ur10, 3, 0.1, seed=91)
    for base in (b, ls):
        P = base.diagnose(q, T)
        assert torch.equal(base.diagnose(q.numpy(), T.numpy()), P)  # numpy in
        assert torch.allclose(base.diagnose(q.float(), T.float()), P, atol=1e-3)  # float32 in
        assert base.diagnose(q[:0], T[:0]).shape == (0, 7)
    assert make_baseline("bayes", ur10).source == "bayes(fault_deg=0.5, position_mm=0, orientation_deg=0)"


def test_constructors_are_config_fields(ur10):
    """Every parameter but the run-time robot has a default and a type annotation (the config
    schemas are generated from the signature)."""
    for name in BASELINES.names():
        impl = BASELINES.get(name)
        hints = typing.get_type_hints(impl.__init__)
        params = [p for p in inspect.signature(impl).parameters.values() if p.name != "robot"]
        assert params and all(p.default is not p.empty and p.name in hints for p in params)


@pytest.mark.parametrize("name, kwargs, fragment", [
    ("bayes", {"fault_deg": 0}, "fault_deg must be > 0"),
    ("bayes", {"fault_deg": float("nan")}, "fault_deg must be finite"),
    ("bayes", {"fault_deg": True}, "fault_deg must be a number"),
    ("bayes", {"position_mm": -0.1}, "position_mm must be >= 0"),
    ("ls", {"orientation_deg": "a"}, "orientation_deg must be a number"),
    ("bayes", {"window": 0}, "window must be an integer in [1, 100000]"),
    ("ls", {"window": 2.5}, "window must be an integer"),
    ("ls", {"window": True}, "window must be an integer"),
    ("bayes", {"no_fault_prior": 1.0}, "no_fault_prior must be in (0, 1)"),
    ("ls", {"threshold_deg": -0.01}, "threshold_deg must be > 0"),
    ("ls", {"gauss_newton_iters": -1}, "gauss_newton_iters must be an integer in [0, 100]"),
    ("ls", {"no_fault_prior": 0.5}, "baseline 'ls': "),
    ("nope", {}, "unknown baseline 'nope'; allowed: bayes, ls"),
])
def test_bad_parameters_are_refused_in_one_line(ur10, name, kwargs, fragment):
    with pytest.raises(ValueError) as exc:
        make_baseline(name, ur10, **kwargs)
    assert fragment in str(exc.value) and "\n" not in str(exc.value)


def test_bad_inputs_are_refused_in_one_line(ur10):
    q, y, T = iid_samples(ur10, 2, 0.1, seed=95)
    b = make_baseline("bayes", ur10)
    nan_q = q.clone()
    nan_q[3, 2] = float("nan")
    skew = T.clone()
    skew[1, :3, :3] *= 1.01
    mirror = T.clone()
    mirror[2, :3, 0] *= -1
    cases = [
        ((q.tolist(), T), "q_cmd_rad must be a numpy array or torch tensor"),
        ((q[:, :5], T), "q_cmd_rad must have shape (N, 6)"),
        ((q, T[:5]), "pose must have shape (14, 4, 4)"),
        ((q, T[:, :3]), "pose must have shape (14, 4, 4)"),
        ((nan_q, T), "q_cmd_rad contains NaN"),
        ((q, skew), "pose[1] has no rotation"),
        ((q, mirror), "pose[2] has a reflection"),
        ((q, T, torch.zeros(3)), "t_s must have shape (14,)"),
        ((q, T, torch.full((14,), float("inf"))), "t_s contains NaN or infinite"),
        ((q.bool(), T), "q_cmd_rad must hold real numbers"),
    ]
    for base in (b, make_baseline("ls", ur10)):
        for args, fragment in cases:
            with pytest.raises(ValueError) as exc:
                base.diagnose(*args)
            assert fragment in str(exc.value) and "\n" not in str(exc.value), (fragment, str(exc.value))
    with pytest.raises(ValueError, match="robot must be a ur10fd Robot"):
        make_baseline("bayes", "ur10")
