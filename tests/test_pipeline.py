"""Trajectory, fault, feature, normalisation and data-set stages, and the golden check against
the study's exported network."""

import math

import pytest
import torch

from ur10fd.learn.data import (
    FixedBatches,
    OnTheFlyBatches,
    scenario_dataset,
    seed_dataset,
    stratified_split,
)
from ur10fd.learn.features import pose_rpy, zyx_euler_deg
from ur10fd.learn.models import load_exported_bpnn
from ur10fd.learn.normalisation import MinMaxScaler
from ur10fd.sim.faults import FaultSpec, inject, joint_mask, label_from_mask
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import (
    SEED_END_DEG,
    SEED_START_DEG,
    make_trajectory,
    sample_times,
)


# ---- trajectory --------------------------------------------------------------------------------
@pytest.mark.parametrize("hz, n", [(50, 250), (200, 1000), (800, 4000)])
def test_sample_times_follow_linspace(hz, n):
    t = sample_times(5.0, hz)
    assert t.shape == (n,) and t[0] == 0 and t[-1] == 5.0
    assert torch.allclose(t[1] - t[0], torch.tensor(5.0 / (n - 1), dtype=torch.float64))


def test_linear_trajectory_endpoints():
    t, q = make_trajectory("linear").sample(200)
    assert torch.allclose(q[0], torch.deg2rad(torch.tensor(SEED_START_DEG, dtype=torch.float64)))
    assert torch.allclose(q[-1], torch.deg2rad(torch.tensor(SEED_END_DEG, dtype=torch.float64)))
    mid = make_trajectory("linear").q_rad(torch.tensor([2.5]))
    assert torch.allclose(mid[0], (q[0] + q[-1]) / 2)


@pytest.mark.parametrize("hz", [0, -5, float("nan")])
def test_bad_sample_rate(hz):
    with pytest.raises(ValueError, match="sample_hz"):
        sample_times(5.0, hz)


def test_unknown_trajectory_kind():
    with pytest.raises(ValueError, match="unknown trajectory kind 'zigzag'; allowed: file, linear, random, waypoints"):
        make_trajectory("zigzag")


# ---- faults ------------------------------------------------------------------------------------
def test_constant_offset_and_onset():
    t = torch.linspace(0, 5, 11, dtype=torch.float64)
    q = torch.zeros(11, 6, dtype=torch.float64)
    out = inject(q, t, joint_mask(3, 6), FaultSpec(offset_deg=1.0, onset_s=2.0))
    assert torch.all(out[t < 2.0] == 0)
    assert torch.allclose(out[t >= 2.0, 2], torch.full(((t >= 2.0).sum(),), math.radians(1.0), dtype=torch.float64))
    assert torch.all(out[:, [0, 1, 3, 4, 5]] == 0)


def test_sinusoid_on_faulty_joints_only():
    t = torch.linspace(0, 1, 101, dtype=torch.float64)
    q = torch.zeros(101, 6, dtype=torch.float64)
    spec = FaultSpec(offset_deg=0.5, amplitude_deg=0.3, disturbance_hz=3.0)
    out = inject(q, t, joint_mask([2, 5], 6), spec)
    expect = torch.deg2rad(0.5 + 0.3 * torch.sin(2 * math.pi * 3.0 * t))
    assert torch.allclose(out[:, 1], expect) and torch.allclose(out[:, 4], expect)
    assert torch.all(out[:, [0, 2, 3, 5]] == 0)


def test_no_fault_class_stays_clean_with_disturbance():
    X0, _ = seed_dataset(50, 0.5, amplitude_deg=0.0)
    X1, y1 = seed_dataset(50, 0.5, amplitude_deg=0.3, disturbance_hz=3.0)
    assert torch.equal(X0[y1 == 0], X1[y1 == 0])
    assert not torch.allclose(X0[y1 == 3], X1[y1 == 3])


@pytest.mark.parametrize("joints", [7, -1, [0, 2], 2.5])
def test_bad_joint(joints):
    with pytest.raises(ValueError, match="joint must be in 1..6"):
        joint_mask(joints, 6)


def test_negative_amplitude():
    with pytest.raises(ValueError, match="amplitude_deg must be >= 0"):
        FaultSpec(amplitude_deg=-0.1)


def test_labels_from_masks():
    m = torch.stack([joint_mask(0, 6), joint_mask(1, 6), joint_mask(6, 6)])
    assert label_from_mask(m).tolist() == [0, 1, 6]
    with pytest.raises(ValueError, match="multi-label"):
        label_from_mask(joint_mask([1, 2], 6)[None])


# ---- features ----------------------------------------------------------------------------------
def test_zyx_euler_roundtrip():
    g = torch.Generator().manual_seed(1)
    rpy = (torch.rand(1000, 3, generator=g, dtype=torch.float64) - 0.5) * torch.tensor([2 * math.pi, 3.0, 2 * math.pi])
    r, p, y = rpy.unbind(-1)

    def rot(axis, a):
        c, s = torch.cos(a), torch.sin(a)
        o, z = torch.ones_like(a), torch.zeros_like(a)
        m = {"x": [[o, z, z], [z, c, -s], [z, s, c]], "y": [[c, z, s], [z, o, z], [-s, z, c]],
             "z": [[c, -s, z], [s, c, z], [z, z, o]]}[axis]
        return torch.stack([torch.stack(row, -1) for row in m], -2)

    R = rot("z", y) @ rot("y", p) @ rot("x", r)
    assert torch.allclose(zyx_euler_deg(R), torch.rad2deg(rpy), atol=1e-9)


def test_pose_rpy_units(robot):
    T = robot.fk(torch.zeros(1, 6, dtype=torch.float64))
    f = pose_rpy(T)
    assert torch.allclose(f[0, :3], T[0, :3, 3] * 1000)


# ---- data set and golden check -----------------------------------------------------------------
@pytest.mark.parametrize("hz, size", [(50, 1750), (200, 7000), (800, 28000)])
def test_table_iii_sizes(hz, size):
    X, y = seed_dataset(hz, 0.5)
    assert X.shape == (size, 6) and X.dtype == torch.float64 and y.dtype == torch.int64
    n = size // 7
    assert torch.equal(y, torch.arange(7).repeat_interleave(n))


def test_seed_dataset_bounds_match_exported(exported_json):
    X, _ = seed_dataset(200, 0.5)
    xmin, xmax = exported_json["normalisation"]["xmin"], exported_json["normalisation"]["xmax"]
    lo, hi = X.min(0).values, X.max(0).values
    for k in range(6):
        assert abs(hi[k].item() - xmax[k]) <= 1e-6
        if k != 4:  # the pitch minimum came from the study's train split
            assert abs(lo[k].item() - xmin[k]) <= 1e-6
    assert lo[4] <= xmin[4]


def test_golden_check_exported_network(exported_path):
    model, scaler, meta = load_exported_bpnn(exported_path)
    assert meta["class_order"][0] == "no_fault"
    X, y = seed_dataset(200, 0.5)
    with torch.no_grad():
        pred = model(scaler(X)).argmax(1)
    assert (pred == y).double().mean() >= 0.997
    recall = [(pred[y == c] == c).double().mean().item() * 100 for c in range(7)]
    for got, want in zip(recall, [100, 100, 100, 100, 100, 100, 98.3]):
        assert abs(got - want) <= 1.0, recall


def test_stratified_split_sizes_and_disjoint():
    _, y = seed_dataset(200, 0.5)
    tr, va, te = stratified_split(y, seed=3)
    assert (len(tr), len(va), len(te)) == (7 * 700, 7 * 150, 7 * 150)
    allidx = torch.cat([tr, va, te])
    assert len(torch.unique(allidx)) == 7000
    for part in (tr, va, te):
        counts = torch.bincount(y[part], minlength=7)
        assert torch.all(counts == counts[0])
    tr2, _, _ = stratified_split(y, seed=3)
    tr3, _, _ = stratified_split(y, seed=4)
    assert torch.equal(tr, tr2) and not torch.equal(tr, tr3)


def test_split_rounds_half_away_from_zero():
    _, y = seed_dataset(50, 0.5)  # 250 per class: 0.15 * 250 = 37.5 -> 38
    tr, va, te = stratified_split(y)
    assert (len(tr), len(va), len(te)) == (7 * 175, 7 * 38, 7 * 37)


def test_scaler_fit_clip_and_state():
    X = torch.tensor([[0.0, 10.0], [2.0, 10.0]], dtype=torch.float64)
    s = MinMaxScaler().fit(X)
    U = s(torch.tensor([[1.0, 10.0], [-1.0, 11.0], [3.0, 9.0]], dtype=torch.float64))
    assert torch.allclose(U, torch.tensor([[0.5, 0.0], [0.0, 1.0], [1.0, 0.0]], dtype=torch.float64))
    s2 = MinMaxScaler.from_state_dict(s.state_dict())
    assert torch.equal(s2.xmin, s.xmin) and torch.equal(s2.xmax, s.xmax)
    with pytest.raises(ValueError, match="not fitted"):
        MinMaxScaler()(X)
    with pytest.raises(ValueError, match="expects 2 features"):
        s(torch.zeros(1, 3))


def test_fixed_batches_full_and_minibatch():
    X, y = torch.randn(10, 3), torch.arange(10) % 2
    full = list(FixedBatches(X, y, 2))
    assert len(full) == 1 and torch.equal(full[0][1], y)
    mini = list(FixedBatches(X, y, 2, batch_size=4, seed=0))
    assert [len(b[1]) for b in mini] == [4, 4, 2]
    assert sorted(torch.cat([b[1] for b in mini]).tolist()) == sorted(y.tolist())


def test_on_the_fly_batches_fresh_seeded_and_consistent(robot):
    traj = make_trajectory("linear")
    ds = scenario_dataset(traj, 200, FaultSpec(offset_deg=1.0))
    scaler = MinMaxScaler().fit(ds.X)
    src = OnTheFlyBatches(Plant(robot, FaultSpec(offset_deg=1.0), pose_dtype=torch.float32), traj, scaler, batch_size=256,
                          batches_per_epoch=2, seed=5)
    b1 = list(src)
    b2 = list(src)
    assert b1[0][0].shape == (256, 6) and b1[0][0].dtype == torch.float32
    assert not torch.equal(b1[0][0], b2[0][0])  # fresh each batch
    again = list(OnTheFlyBatches(Plant(robot, FaultSpec(offset_deg=1.0), pose_dtype=torch.float32), traj, scaler,
                                 batch_size=256, batches_per_epoch=2, seed=5))
    assert torch.equal(again[0][0], b1[0][0])  # seeded
    assert float(b1[0][0].min()) >= 0 and float(b1[0][0].max()) <= 1
    # a drawn sample equals the data-set pipeline at the same time and class
    X, y = src.draw(1)
    assert X.shape == (1, 6) and 0 <= int(y) <= 6


def test_on_the_fly_draw_matches_the_float64_pipeline(robot):
    """A drawn batch is the data-set pipeline at the drawn times and classes, to float32's precision."""
    traj, spec = make_trajectory("linear"), FaultSpec(offset_deg=0.5, amplitude_deg=0.2, disturbance_hz=3.0)
    scaler = MinMaxScaler().fit(scenario_dataset(traj, 50, spec).X)
    src = OnTheFlyBatches(Plant(robot, spec, pose_dtype=torch.float32), traj, scaler, batch_size=64, seed=11)
    g_state = src.state_dict()
    U, y = src.draw(64)
    src.load_state_dict(g_state)
    y2 = torch.randint(0, 7, (64,), generator=src._g)
    t = torch.rand(64, generator=src._g, dtype=torch.float64) * traj.duration_s
    assert torch.equal(y, y2)
    from ur10fd.learn.features import get_features
    from ur10fd.sim.faults import inject

    mask = torch.stack([joint_mask(int(c), 6) for c in y])
    X64 = get_features("pose_rpy")(robot.fk(inject(traj.q_rad(t), t, mask, spec)))  # by hand, float64
    assert (U.double() - scaler(X64)).abs().max() < 1e-4
