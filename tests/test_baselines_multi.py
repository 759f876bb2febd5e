"""The baselines on several faulty joints: ``bayes`` over the subsets of faulty joints (the
multi-label Bayes bound) and ``ls`` fitting every joint's offset at once with Gauss-Newton.

Noise is drawn by the tests themselves, per the baselines' model (as tests/test_baselines.py)."""

import math
from itertools import product

import numpy as np
import pytest
import torch

from ur10fd.learn.baselines import make_baseline
from ur10fd.learn.metrics import multilabel_decision_metrics
from ur10fd.learn.windows import record_starts
from ur10fd.sim.faults import Multi, class_masks, subset_masks
from ur10fd.sim.jacobian import pose_jacobian
from ur10fd.sim.rotations import matrix_to_rotvec, rotvec_to_matrix
from ur10fd.sim.trajectory import make_trajectory

F64 = torch.float64


def uniform_q(robot, n, g):
    lo, hi = robot.lower_rad.clamp(min=-math.pi), robot.upper_rad.clamp(max=math.pi)
    return lo + (hi - lo) * torch.rand(n, robot.dof, generator=g, dtype=F64)


def add_noise(T, sp_mm, sr_deg, g):
    out = T.clone()
    out[:, :3, 3] += torch.randn(len(T), 3, generator=g, dtype=F64) * (sp_mm / 1000.0)
    w = torch.deg2rad(torch.randn(len(T), 3, generator=g, dtype=F64) * sr_deg)
    out[:, :3, :3] = rotvec_to_matrix(w) @ T[:, :3, :3]
    return out


def multi_samples(robot, n, fault, seed):
    """n i.i.d. configurations, each with its own subset and sizes drawn by ``fault`` (a Multi):
    (q_cmd, pose, mask, true offsets deg)."""
    g = torch.Generator().manual_seed(seed)
    q = uniform_q(robot, n, g)
    mask = fault.draw_masks(n, robot.dof, g)
    off = fault.joint_delta_deg(torch.zeros(n, dtype=F64), mask, g)
    return q, robot.fk(q + torch.deg2rad(off)), mask, off


def motion_records(robot, n_records, seconds, hz, fault, seed):
    """Records along fresh random motions, one subset and size per record (per motion):
    (q_cmd, pose, mask, offsets deg, t_s restarting at 0 with each record)."""
    g = torch.Generator().manual_seed(seed)
    traj = make_trajectory("random", seed=seed, duration_s=seconds, robot=robot)
    parts = []
    for k in range(n_records):
        t, q = traj.resample(seed + 1 + k).sample(hz)
        m = fault.draw_masks(1, robot.dof, g).expand(len(t), robot.dof)
        off = fault.joint_delta_deg(t, m, g)
        parts.append((q, robot.fk(q + torch.deg2rad(off)), m, off, t))
    return tuple(torch.cat(x) for x in zip(*parts))


# --------------------------------------------------------------------------------------------
# bayes over subsets
# --------------------------------------------------------------------------------------------
def test_bayes_with_max_faulty_1_is_the_single_fault_bayes(ur10):
    g = torch.Generator().manual_seed(1)
    q = uniform_q(ur10, 60, g)
    T = add_noise(ur10.fk(q + torch.deg2rad(torch.tensor([0, 0.1, 0, 0, 0, 0], dtype=F64))), 0.5, 0.05, g)
    t = (torch.arange(60) % 20).to(F64)
    b = make_baseline("bayes", ur10, fault_deg=0.1, position_mm=0.5, orientation_deg=0.05, window=4)
    P = b.diagnose(q, T, t)
    r = b.results(q, T, t)
    assert torch.equal(b.subset_masks, class_masks(6)) and torch.equal(r["posteriors"], P)
    assert torch.equal(r["subset_posteriors"], P) and torch.equal(r["joint_prob"], P[:, 1:] @ torch.eye(6, dtype=F64))
    assert torch.equal(r["map_subset"], class_masks(6)[P.argmax(1)])
    assert b.source == "bayes(fault_deg=0.1, position_mm=0.5, orientation_deg=0.05, window=4)"


def _brute_subset_posterior(robot, q, T, deg, sp, sr, window, t_s, max_faulty, log_prior):
    """Subset posteriors sample by sample: per-pose FK, general rotvec, explicit sums and mixtures."""
    n, dof = q.shape
    subsets = [m for m in subset_masks(dof, max_faulty)]
    out = np.zeros((n, len(subsets)))
    lls = []
    for k in range(n):
        row = []
        for m in subsets:
            joints = torch.nonzero(m).flatten().tolist()
            per_sign = []
            for signs in product((1.0, -1.0), repeat=len(joints)):
                qh = q[k:k + 1].clone()
                for j, sg in zip(joints, signs):
                    qh[0, j] += math.radians(sg * deg)
                Tc = robot.fk(qh)[0]
                ep = (T[k, :3, 3] - Tc[:3, 3]) * 1000.0
                er = torch.rad2deg(matrix_to_rotvec(T[k, :3, :3] @ Tc[:3, :3].T))
                per_sign.append(-0.5 * (float(ep @ ep) / sp ** 2 + float(er @ er) / sr ** 2))
            row.append(per_sign)
        lls.append(row)
    start = 0
    for k in range(n):
        if k > 0 and t_s[k] < t_s[k - 1]:
            start = k
        cls = []
        for s in range(len(subsets)):
            sums = np.sum([lls[i][s] for i in range(max(start, k - window + 1), k + 1)], axis=0)
            m = sums.max()
            cls.append(m + math.log(np.mean(np.exp(sums - m))) + float(log_prior[s]))
        cls = np.array(cls)
        e = np.exp(cls - cls.max())
        out[k] = e / e.sum()
    return torch.from_numpy(out)


@pytest.mark.parametrize("max_faulty, window, prior", [(2, 1, None), (2, 3, [0.2, 0.5, 0.3]), (3, 2, None)])
def test_bayes_subsets_agree_with_a_brute_force_computation(ur10, max_faulty, window, prior):
    f = Multi(n_faulty_probs=[0.25, 0.25, 0.25, 0.25], size_deg=[0.1, 0.1], per="motion")
    q, T, _, _, t = motion_records(ur10, 3, 0.08, 50.0, f, seed=11)  # 3 records of 4 samples
    g = torch.Generator().manual_seed(12)
    T = add_noise(T, 0.5, 0.05, g)
    b = make_baseline("bayes", ur10, fault_deg=0.1, position_mm=0.5, orientation_deg=0.05, window=window,
                      max_faulty=max_faulty, n_faulty_prior=prior)
    r = b.diagnose(q, T, t)  # max_faulty > 1: the mapping
    assert set(r) == {"subset_posteriors", "joint_prob", "map_subset"}
    ref = _brute_subset_posterior(ur10, q, T, 0.1, 0.5, 0.05, window, t.tolist(), max_faulty, b.log_prior)
    assert float((r["subset_posteriors"] - ref).abs().max()) < 1e-9
    assert float((r["subset_posteriors"].sum(1) - 1).abs().max()) < 1e-12
    member = b.subset_masks.to(F64)
    assert torch.allclose(r["joint_prob"], ref @ member, atol=1e-9)
    assert 0.01 < float(r["subset_posteriors"].max(1).values.min()) < 0.99  # not degenerate
    if prior is not None:  # a subset's prior is its count's probability shared by the subsets of that count
        sizes = b.subset_masks.sum(1)
        assert torch.allclose(b.log_prior.exp(), torch.tensor([prior[int(k)] / math.comb(6, int(k)) for k in sizes],
                                                              dtype=F64))


def test_bayes_picks_the_true_subset_noise_free(ur10):
    f = Multi(n_faulty_probs=[0.25] * 4, size_deg=[0.5, 0.5])
    q, T, mask, _ = multi_samples(ur10, 400, f, seed=21)
    b = make_baseline("bayes", ur10, fault_deg=0.5, max_faulty=3)
    r = b.results(q, T)
    assert r["subset_posteriors"].shape == (400, 42) and b.offsets_rad.shape == (1 + 12 + 60 + 160, 6)
    assert float((r["subset_posteriors"].sum(1) - 1).abs().max()) < 1e-12 and float(r["joint_prob"].max()) <= 1 + 1e-12
    s = multilabel_decision_metrics(r["map_subset"], mask)
    print(f"bayes max_faulty=3, 0.5 deg noise-free: exact match {s['exact_match']:.4f} {s['exact_match_by_n_faulty']}")
    assert s["exact_match"] == 1.0 and set(s["n_by_n_faulty"]) == {"0", "1", "2", "3"}
    assert torch.equal(r["joint_prob"] >= 0.5, mask) and float(r["subset_posteriors"].max(1).values.min()) > 0.999


def test_a_window_lifts_the_multilabel_bound_under_noise(ur10):
    f = Multi(n_faulty_probs=[1 / 3] * 3, size_deg=[0.1, 0.1], per="motion")
    q, T, mask, _, t = motion_records(ur10, 24, 0.3, 100.0, f, seed=31)  # 24 records of 30 samples
    T = add_noise(T, 0.5, 0.05, torch.Generator().manual_seed(32))
    kw = {"fault_deg": 0.1, "position_mm": 0.5, "orientation_deg": 0.05, "max_faulty": 2}
    full = torch.arange(len(t)) - record_starts(t, len(t)) >= 9  # rows whose 10-sample window is complete
    em = {}
    for w in (1, 10):
        r = make_baseline("bayes", ur10, window=w, **kw).results(q, T, t)
        em[w] = multilabel_decision_metrics(r["map_subset"][full], mask[full])["exact_match"]
    print(f"bayes max_faulty=2, 0.1 deg, 0.5 mm / 0.05 deg: exact match window 1 {em[1]:.4f}, window 10 {em[10]:.4f}")
    assert em[10] > em[1] + 0.3 and em[10] > 0.85


@pytest.mark.parametrize("kwargs, fragment", [
    ({"max_faulty": 0}, "max_faulty must be an integer in [1, 6]"),
    ({"max_faulty": 7}, "max_faulty must be an integer in [1, 6]"),
    ({"max_faulty": 2, "n_faulty_prior": [0.5, 0.5]}, "n_faulty_prior must have max_faulty + 1 = 3 entries"),
    ({"max_faulty": 2, "n_faulty_prior": [0.5, 0.5, 0.5]}, "n_faulty_prior must sum to 1"),
    ({"max_faulty": 2, "n_faulty_prior": 0.5}, "n_faulty_prior must be a list of 1 to 3 probabilities"),
    ({"no_fault_prior": 0.5, "n_faulty_prior": [0.5, 0.5]}, "no_fault_prior and n_faulty_prior are not allowed together"),
])
def test_bad_bayes_parameters_are_refused_in_one_line(ur10, kwargs, fragment):
    with pytest.raises(ValueError) as exc:
        make_baseline("bayes", ur10, **kwargs)
    assert fragment in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="bayes with max_faulty=2 has no single-fault classes"):
        make_baseline("bayes", ur10, max_faulty=2).log_posteriors(torch.zeros(1, 6, dtype=F64), ur10.fk(torch.zeros(1, 6, dtype=F64)))


# --------------------------------------------------------------------------------------------
# ls, every joint at once
# --------------------------------------------------------------------------------------------
def _single_joint(robot, n, deg, seed):
    g = torch.Generator().manual_seed(seed)
    q = uniform_q(robot, n, g)
    j = torch.randint(0, robot.dof, (n,), generator=g)
    sign = torch.where(torch.rand(n, generator=g) < 0.5, -1.0, 1.0).to(F64)
    true = torch.zeros(n, robot.dof, dtype=F64)
    true[torch.arange(n), j] = sign * deg
    return q, robot.fk(q + torch.deg2rad(true)), true


def test_gauss_newton_beats_linear_least_squares_on_a_single_faulty_joint(ur10):
    """Noise-free, one joint at 0.1 and 1 deg: the offset MAE over every (sample, joint)."""
    rows = {}
    for deg in (0.1, 1.0):
        q, T, true = _single_joint(ur10, 300, deg, seed=41)
        for joints in ("one", "all"):
            for iters in (0, 3):
                off = make_baseline("ls", ur10, fault_deg=deg, joints=joints, gauss_newton_iters=iters).results(q, T)["offset_deg"]
                err = (off - true).abs()
                rows[deg, joints, iters] = (float(err.mean()), float(err.amax(1).median()))
                print(f"ls joints={joints} gauss_newton_iters={iters}, {deg} deg: offset MAE {rows[deg, joints, iters][0]:.3g} "
                      f"deg, median per-sample max error {rows[deg, joints, iters][1]:.3g} deg")
    for deg in (0.1, 1.0):
        lin, gn = rows[deg, "all", 0], rows[deg, "all", 3]
        assert gn[1] < 1e-9 < lin[1] and gn[0] < lin[0] / 3  # linearisation error gone but where no pose can tell
        assert rows[deg, "one", 3][0] < 1e-12 < rows[deg, "one", 0][0]
    assert rows[1.0, "all", 0][0] > 0.005 and rows[1.0, "all", 3][0] < 0.01 and rows[0.1, "all", 3][0] < 0.005


def test_two_simultaneous_faulty_joints_are_estimated_and_called(ur10):
    f = Multi(n_faulty_probs=[0.0, 0.0, 1.0], size_deg=[0.3, 1.0])
    q, T, mask, true = multi_samples(ur10, 300, f, seed=51)
    ls = make_baseline("ls", ur10, fault_deg=0.3, joints="all", gauss_newton_iters=4)
    r = ls.diagnose(q, T)  # joints=all: the mapping
    assert set(r) == {"joint_prob", "offset_deg", "faulty"}
    err = (r["offset_deg"] - true).abs().amax(1)
    print(f"ls joints=all, two joints 0.3..1 deg noise-free: median max error {float(err.median()):.2e} deg, "
          f"share under 1e-6 deg {float((err < 1e-6).double().mean()):.4f}")
    assert float(err.median()) < 1e-9 and float((err < 1e-6).double().mean()) > 0.98
    assert multilabel_decision_metrics(r["faulty"], mask)["exact_match"] > 0.98
    assert torch.equal(r["joint_prob"] >= 0.5, r["faulty"]) and torch.equal(r["faulty"], r["offset_deg"].abs() >= 0.15)
    lin = make_baseline("ls", ur10, fault_deg=0.3, joints="all").estimate_offsets_deg(q, T)
    assert float((lin - true).abs().amax(1).median()) > 1e-4  # the linear fit alone does not get there


def test_a_window_pins_down_a_seven_joint_arm(iiwa):
    """One pose cannot fix 7 offsets (6 equations); a window along a motion can."""
    f = Multi(n_faulty_probs=[0.0, 0.5, 0.5], size_deg=[0.5, 0.5], per="motion")
    q, T, _, true, t = motion_records(iiwa, 6, 1.0, 20.0, f, seed=61)
    err = {}
    for w in (1, 8):
        ls = make_baseline("ls", iiwa, fault_deg=0.5, joints="all", gauss_newton_iters=3, window=w)
        fit = ls.fit_all(q, T, t)
        full = torch.arange(len(t)) - record_starts(t, len(t)) >= w - 1
        err[w] = float((fit.offset_deg - true).abs()[full].mean())
        assert torch.equal(fit.faulty, fit.offset_deg.abs() >= 0.25) and bool((fit.std_deg > 0).all())
    print(f"ls joints=all on iiwa14, noise-free: offset MAE window 1 {err[1]:.3g} deg, window 8 {err[8]:.3g} deg")
    assert err[1] > 0.01 and err[8] < 1e-6


def test_the_window_sums_at_offsets_equal_per_sample_fk(ur10):
    g = torch.Generator().manual_seed(71)
    n, w = 7, 3
    q = uniform_q(ur10, n, g)
    T = add_noise(ur10.fk(uniform_q(ur10, n, g)), 1.0, 0.1, g)
    t = torch.tensor([0.0, 1, 2, 0, 1, 2, 3], dtype=F64)
    starts = record_starts(t, n)
    delta = torch.randn(n, 6, generator=g, dtype=F64) * 5.0
    ls = make_baseline("ls", ur10, position_mm=0.3, orientation_deg=0.02, window=w, joints="all")
    A, b, c = ls._joint_sums(q, T, starts, delta)
    for k in range(n):
        rA, rb, rc = torch.zeros(6, 6, dtype=F64), torch.zeros(6, dtype=F64), 0.0
        for i in range(max(int(starts[k]), k - w + 1), k + 1):
            qi = q[i:i + 1] + torch.deg2rad(delta[k])
            Tc = ur10.fk(qi)[0]
            r = torch.cat(((T[i, :3, 3] - Tc[:3, 3]) * 1000, torch.rad2deg(matrix_to_rotvec(T[i, :3, :3] @ Tc[:3, :3].T))))
            J = pose_jacobian(ur10, qi)[0]
            rA += J.T @ torch.diag(ls.weights) @ J
            rb += J.T @ (ls.weights * r)
            rc += float((r * ls.weights * r).sum())
        assert torch.allclose(A[k], rA, rtol=1e-10) and torch.allclose(b[k], rb, rtol=1e-10)
        assert c[k] == pytest.approx(rc, rel=1e-10)


def test_ls_results_name_the_size_answer_and_its_parameters(ur10):
    q, T, true = _single_joint(ur10, 50, 0.5, seed=81)
    one = make_baseline("ls", ur10, fault_deg=0.5, gauss_newton_iters=2)
    r, fit = one.results(q, T), one.fit(q, T)
    assert set(r) == {"posteriors", "joint_prob", "offset_deg"} and torch.equal(r["posteriors"], one.diagnose(q, T))
    rows = torch.arange(50)
    assert torch.equal(r["offset_deg"][rows, fit.chosen - 1], fit.offset_deg[rows, fit.chosen - 1])
    assert int((r["offset_deg"] != 0).sum(1).max()) == 1 and float((r["offset_deg"] - true).abs().max()) < 1e-9
    assert make_baseline("ls", ur10, joints="all", offset_prior_deg=5).source == (
        "ls(threshold_deg=0.25, position_mm=0, orientation_deg=0, joints=all, offset_prior_deg=5)")
    assert one.source == "ls(threshold_deg=0.25, position_mm=0, orientation_deg=0, gauss_newton_iters=2)"
    assert make_baseline("ls", ur10, joints="all").results(q[:0], T[:0])["offset_deg"].shape == (0, 6)
    for kwargs, fragment in [({"joints": "both"}, "joints must be one of one, all; got 'both'"),
                             ({"offset_prior_deg": 0}, "offset_prior_deg must be > 0")]:
        with pytest.raises(ValueError) as exc:
            make_baseline("ls", ur10, **kwargs)
        assert fragment in str(exc.value) and "\n" not in str(exc.value)
