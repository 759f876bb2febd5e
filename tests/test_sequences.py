"""Causal window data (ur10fd.learn.sequences): windows cut from one motion each, a split by motion,
fixed and on-the-fly window sources with exact resume, motions from the plant."""

import math

import pytest
import torch

from ur10fd.learn.normalisation import MinMaxScaler
from ur10fd.learn.sequences import (FixedWindows, OnTheFlyWindows, as_motions, motion_windows, plant_motions,
                                    split_motions, window_count, window_starts)
from ur10fd.learn.tasks import get_task
from ur10fd.sim.faults import Offset, make_fault
from ur10fd.sim.measurement import make_measurement
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

LENGTHS = [23, 7, 40, 12, 31]  # motion 1 is shorter than the windows below


def tagged_motions(lengths=LENGTHS, F=4):
    """Motions whose features name themselves: column 0 the motion, column 1 the sample, the rest random."""
    g = torch.Generator().manual_seed(0)
    xs, ys = [], []
    for m, n in enumerate(lengths):
        x = torch.rand(n, F, generator=g, dtype=torch.float64)
        x[:, 0], x[:, 1] = m, torch.arange(n)
        xs.append(x)
        ys.append(torch.full((n,), m % 3, dtype=torch.int64) + (torch.arange(n) >= n // 2))
    return xs, ys


def test_windows_are_the_motions_samples():
    xs, ys = tagged_motions()
    for T, stride in ((10, 1), (10, 3), (1, 1), (40, 5)):
        w = motion_windows(xs, ys, T, stride)
        assert w.X.shape == (len(w), T, 4) and w.Y.shape == (len(w), T)
        assert len(w) == window_count(LENGTHS, T, stride) == sum((n - T) // stride + 1 for n in LENGTHS if n >= T)
        for b in range(len(w)):
            m, s = int(w.motion[b]), int(w.start[b])
            assert s % stride == 0 and s + T <= LENGTHS[m]  # inside its motion: nothing after it, nothing of another
            assert torch.equal(w.X[b], xs[m][s:s + T]) and torch.equal(w.Y[b], ys[m][s:s + T])
        if T > 7:
            assert 1 not in w.motion.tolist()  # too short for a window


def test_windows_of_a_tensor_of_motions_and_a_subset():
    X = torch.rand(3, 20, 2)
    w = motion_windows(X, None, window=5, stride=5, motions=[2, 0])
    assert w.Y is None and w.motion.tolist() == [2] * 4 + [0] * 4 and w.start.tolist() == [0, 5, 10, 15] * 2
    assert torch.equal(w.X[0], X[2, :5]) and torch.equal(w.X[-1], X[0, 15:])


def test_motions_and_windows_refused_in_one_line():
    for bad, msg in ((torch.zeros(5), "must be"), ([], "holds no motion"), ([torch.zeros(3, 2), torch.zeros(3, 4)],
                                                                         "motion 1 has samples of shape")):
        with pytest.raises(ValueError, match=msg):
            as_motions(bad)
    with pytest.raises(ValueError, match="window must be an integer in"):
        window_starts([10], 0)
    with pytest.raises(ValueError, match="stride must be an integer in"):
        window_starts([10], 3, stride=0)
    with pytest.raises(ValueError, match=r"motions must be indices in \[0, 2\)"):
        window_starts([10, 10], 3, motions=[2])
    with pytest.raises(ValueError, match="Y: motion 0 has 9 samples but X 10"):
        motion_windows([torch.zeros(10, 2)], [torch.zeros(9)], 3)


def test_split_by_motion_is_disjoint_and_seeded():
    labels = torch.arange(40) % 4
    tr, va, te = split_motions(40, 0.5, 0.25, seed=3, strata=labels)
    assert len(tr) == 20 and len(va) == 12 and len(te) == 8  # per stratum round(0.5 * 10), round(0.25 * 10), rest
    assert sorted(torch.cat((tr, va, te)).tolist()) == list(range(40))
    for part in (tr, va, te):
        assert torch.bincount(labels[part], minlength=4).min() >= 2  # every class in every part
    assert all(torch.equal(a, b) for a, b in zip((tr, va, te), split_motions(40, 0.5, 0.25, seed=3, strata=labels)))
    assert not torch.equal(tr, split_motions(40, 0.5, 0.25, seed=4, strata=labels)[0])
    # no window of a test motion in the train source
    xs, ys = tagged_motions([15] * 40)
    tr, va, te = split_motions(40, seed=1)
    src = FixedWindows(xs, ys, 3, window=5, stride=2, batch_size=16, motions=tr)
    seen = torch.cat([X[:, :, 0].flatten() for X, _ in src]).long().unique()
    assert set(seen.tolist()) == set(tr.tolist()) and not set(seen.tolist()) & set(te.tolist() + va.tolist())
    with pytest.raises(ValueError, match="strata must be a tensor of one class per motion"):
        split_motions(5, strata=torch.zeros(4))
    with pytest.raises(ValueError, match="n_motions must be an integer"):
        split_motions(0)


def test_fixed_source_serves_every_window_once_an_epoch():
    xs, ys = tagged_motions()
    src = FixedWindows([x.to(torch.float32) for x in xs], ys, 4, window=10, stride=2, batch_size=7, seed=5)
    n = window_count(LENGTHS, 10, 2)
    assert src.n_windows == n and len(src) == math.ceil(n / 7) and src.n_features == 4 and src.n_classes == 4
    epochs = []
    for _ in range(2):
        batches = list(src)
        assert len(batches) == len(src) and all(X.dtype == torch.float32 and X.shape[1:] == (10, 4) for X, _ in batches)
        keys = sorted((int(X[b, 0, 0]), int(X[b, 0, 1])) for X, _ in batches for b in range(X.shape[0]))
        assert keys == sorted(zip(src.motion.tolist(), src.start.tolist()))  # each window once
        for X, Y in batches:  # targets travel with their windows
            for b in range(X.shape[0]):
                m, s = int(X[b, 0, 0]), int(X[b, 0, 1])
                assert torch.equal(Y[b], ys[m][s:s + 10])
        epochs.append(torch.cat([X[:, 0, :2] for X, _ in batches]))
    assert not torch.equal(epochs[0], epochs[1])  # reshuffled
    ordered = FixedWindows(xs, ys, 4, window=10, stride=2, batch_size=None, shuffle=False)
    (X, Y), = list(ordered)
    assert len(ordered) == 1 and torch.equal(X, motion_windows(xs, None, 10, 2).X.to(torch.float32))


def _take(src, n):
    out, it = [], iter(src)
    for _ in range(n):
        out.append(next(it))
    return out, it


def _same(a, b):
    return len(a) == len(b) and all(torch.equal(x, y) and torch.equal(u, v) for (x, u), (y, v) in zip(a, b))


def test_fixed_source_resumes_exactly_mid_epoch_and_between_epochs():
    xs, ys = tagged_motions()
    make = lambda: FixedWindows(xs, ys, 4, window=8, stride=1, batch_size=9, seed=2)  # noqa: E731
    ref = make()
    n = len(ref)
    run = [b for _ in range(3) for b in ref]  # three epochs
    # mid-epoch: three batches into epoch 2
    src = make()
    list(src)
    first, it = _take(src, 3)
    state = src.state_dict()
    assert state["pos"] == 3 and state["order"].shape == (src.n_windows,)
    other = make()
    other.load_state_dict(state)
    assert all(torch.equal(other.state_dict()[k], state[k]) for k in ("rng", "order"))  # a loaded state saves as is
    rest = list(other) + list(other)
    assert _same(first, run[n:n + 3]) and _same(rest, run[n + 3:])
    # between epochs: the state is the generator's alone
    src = make()
    list(src)
    state = src.state_dict()
    assert state["pos"] == 0 and "order" not in state
    other = make()
    other.load_state_dict(state)
    assert _same(list(other) + list(other), run[n:])
    with pytest.raises(ValueError, match="state pos must be an integer in"):
        other.load_state_dict({**state, "pos": n + 1})
    with pytest.raises(ValueError, match="must hold its epoch's window order"):
        other.load_state_dict({**state, "pos": 2})  # mid-epoch without the order


def test_fixed_source_refusals():
    xs, ys = tagged_motions()
    with pytest.raises(ValueError, match="window=41 is longer than every motion given"):
        FixedWindows(xs, ys, 4, window=41)
    with pytest.raises(ValueError, match="Y has 4 motions but X has 5"):
        FixedWindows(xs, ys[:4], 4, window=5)
    with pytest.raises(ValueError, match="batch_size must be"):
        FixedWindows(xs, ys, 4, window=5, batch_size=-1)


# --------------------------------------------------------------------------------------------
# From the plant
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def linear_plant(robot):
    return Plant(robot, Offset(0.5))


def _fit(plant, traj, feature="residual"):
    ms = plant_motions(plant, traj, 20, 7, feature=feature, fresh_motions=False)
    return MinMaxScaler().fit(ms.rows())


def test_plant_motions_balanced_with_onsets(robot, linear_plant):
    traj = make_trajectory("random", robot=robot, n_waypoints=3)
    ms = plant_motions(linear_plant, traj, 25, 14, seed=3, onset_prob=0.5)
    assert ms.label.tolist() == list(range(7)) * 2 and len(ms) == 14
    assert len(set(ms.lengths)) > 1  # fresh motions of the family
    labels = ms.targets()
    for m in range(14):
        c, k, N = int(ms.label[m]), int(ms.onset[m]), ms.lengths[m]
        assert ms.X[m].shape == (N, 18) and ms.mask[m].shape == (N, 6)
        if c == 0:
            assert k == N and not ms.mask[m].any()
        else:
            assert 0 <= k < N and torch.equal(labels[m], torch.where(torch.arange(N) >= k, c, 0))
            # the residual features: zero before the onset (exact measurement), not after
            dp = ms.X[m][:, :6].abs().amax(1)
            assert float(dp[:k].sum()) < 1e-9 and dp[k:].min() > 1e-6
    assert (ms.onset[ms.label > 0] > 0).any()  # some onsets mid-motion
    again = plant_motions(linear_plant, traj, 25, 14, seed=3, onset_prob=0.5)
    assert all(torch.equal(a, b) for a, b in zip(ms.X, again.X))
    one = plant_motions(linear_plant, make_trajectory("linear"), 25, 3)  # one trajectory, many motions
    assert one.lengths == [125] * 3 and one.onset.tolist() == [125, 0, 0]
    late = plant_motions(Plant(robot, Offset(0.5, onset_s=1.0)), make_trajectory("linear"), 25, 3)
    assert late.onset.tolist() == [125, 25, 25] and float(late.t_s[1][25]) >= 1.0 > float(late.t_s[1][24])
    with pytest.raises(ValueError, match="fresh_motions=true needs a trajectory kind that makes new motions"):
        plant_motions(linear_plant, make_trajectory("linear"), 25, 3, fresh_motions=True)
    with pytest.raises(ValueError, match=r"classes must be an integer in \[0, 6\], got 7"):
        plant_motions(linear_plant, traj, 25, 3, classes=[0, 7])
    with pytest.raises(ValueError, match=r"onset_prob must be in \[0, 1\]"):
        plant_motions(linear_plant, traj, 25, 3, onset_prob=1.5)


def test_fixed_windows_from_plant_motions_feed_a_sequence_model(robot, linear_plant):
    from ur10fd.learn.models import build_model

    traj = make_trajectory("random", robot=robot, n_waypoints=3)
    ms = plant_motions(linear_plant, traj, 25, 7, seed=1)
    tr, va, te = split_motions(len(ms), 0.6, 0.2, seed=0)
    scaler = MinMaxScaler().fit(ms.rows(tr))
    src = FixedWindows(ms.scaled(scaler), ms.targets(), 7, window=16, stride=8, batch_size=8, motions=tr)
    model = build_model("gru", src.n_features, src.n_classes, hidden_size=8)
    X, Y = next(iter(src))
    logits = model(X)
    loss = get_task("fault_class").loss(logits.reshape(-1, 7), Y.reshape(-1))
    loss.backward()
    assert X.shape == (8, 16, 18) and Y.shape == (8, 16) and torch.isfinite(loss)


def test_on_the_fly_windows_are_consecutive_samples_of_one_motion(robot, linear_plant):
    """On the linear path the commanded joints (the sin / cos columns of ``residual``) advance by the
    same step every sample: each window is T consecutive samples at sample_hz of one motion; the
    pose residual is zero exactly where the labels say healthy."""
    traj = make_trajectory("linear")
    scaler = MinMaxScaler(torch.zeros(18, dtype=torch.float64), torch.ones(18, dtype=torch.float64), clip=False)
    src = OnTheFlyWindows(linear_plant, traj, scaler, window=12, sample_hz=40, batch_size=8, batches_per_epoch=2,
                          seed=4, onset_prob=0.7)
    assert len(src) == 2 and src.n_features == 18 and src.n_classes == 7
    step = (torch.tensor([30.0, -30.0, 40.0, -30.0, 40.0, 30.0], dtype=torch.float64) / 5.0 / 40.0)
    n_onsets = 0
    for X, Y in src:
        assert X.shape == (8, 12, 18) and X.dtype == torch.float32 and Y.shape == (8, 12) and Y.dtype == torch.int64
        q = torch.rad2deg(torch.atan2(X[..., 6:12].double(), X[..., 12:18].double()))
        assert torch.allclose(q.diff(dim=1), step.expand(8, 11, 6), atol=2e-4)
        for b in range(8):
            c = int(Y[b].max())
            k = int((Y[b] > 0).nonzero()[0]) if c else 12
            assert torch.equal(Y[b], torch.where(torch.arange(12) >= k, c, 0))  # one class, from an onset on
            n_onsets += 0 < k < 12
            dp = X[b, :, :6].abs().amax(1)
            assert float(dp[:k].sum()) < 1e-6 and (dp[k:] > 1e-3).all()
    assert n_onsets > 0


def test_on_the_fly_windows_resume_exactly(robot):
    plant = Plant(robot, make_fault("range", per="motion"), make_measurement("noisy", position_mm=0.5), torch.float32)
    traj = make_trajectory("random", robot=robot, n_waypoints=3)
    scaler = _fit(plant, make_trajectory("linear"))
    make = lambda: OnTheFlyWindows(plant, traj, scaler, window=10, sample_hz=50, batch_size=4,  # noqa: E731
                                   batches_per_epoch=3, seed=9, onset_prob=0.5)
    ref = make()
    run = list(ref) + list(ref)
    src = make()
    head, _ = _take(src, 2)
    state = src.state_dict()
    other = make()
    other.load_state_dict(state)
    assert _same(head, run[:2]) and _same(list(other) + list(other), run[2:])
    assert not torch.equal(run[0][0], run[3][0])  # fresh windows every batch
    # multi-label targets come from the task (here the masks themselves would be the targets)
    src = OnTheFlyWindows(plant, traj, scaler, window=10, sample_hz=50, batch_size=4, task=get_task("fault_class"))
    X, Y = next(iter(src))
    assert Y.shape == (4, 10)


def test_windows_per_call_changes_only_the_shared_draws(robot, linear_plant):
    """With a fault and a measurement that draw nothing, one plant call a window and one a batch
    serve the same windows."""
    traj = make_trajectory("random", robot=robot, n_waypoints=3)
    scaler = _fit(linear_plant, make_trajectory("linear"))
    a, b = (OnTheFlyWindows(linear_plant, traj, scaler, window=8, sample_hz=50, batch_size=6, batches_per_epoch=2,
                            seed=1, windows_per_call=k) for k in (1, 6))
    for (Xa, Ya), (Xb, Yb) in zip(a, b):
        assert torch.equal(Ya, Yb) and (Xa - Xb).abs().max() <= 1e-6


def test_on_the_fly_refusals(robot, linear_plant):
    traj = make_trajectory("linear")
    scaler = _fit(linear_plant, traj)
    ok = dict(window=10, sample_hz=50, batch_size=4)
    for kw, msg in ((dict(window=0), "window must be an integer"),
                    (dict(window=400), "spans 7.98 s, longer than the trajectory"),
                    (dict(windows_per_call=3), "windows_per_call must divide batch_size=4"),
                    (dict(fresh_motions=True), "fresh_motions=true needs a trajectory kind"),
                    (dict(sample_hz=0), "sample_hz must be > 0"),
                    (dict(batch_size=2 ** 20, window=8), "over MAX_BATCH_SAMPLES"),
                    (dict(onset_prob=-0.1), r"onset_prob must be in \[0, 1\]")):
        with pytest.raises(ValueError, match=msg) as exc:
            OnTheFlyWindows(linear_plant, traj, scaler, **{**ok, **kw})
        assert "\n" not in str(exc.value)
    short = make_trajectory("random", robot=robot, duration_s=0.5)
    src = OnTheFlyWindows(linear_plant, short, scaler, window=200, sample_hz=100, batch_size=2)
    with pytest.raises(ValueError, match="longer than a drawn motion"):
        next(iter(src))


def test_offsets_and_several_faulty_joints_reach_the_targets(robot, linear_plant):
    """A task that needs each joint's offset gets it (true minus commanded angle, deg), and a
    multi-joint fault kind draws each motion's faulty joints, held for the whole window."""
    from ur10fd.learn.tasks import TASKS
    from ur10fd.sim.faults import FAULT_KINDS

    if "fault_size" not in TASKS or "multi" not in FAULT_KINDS:
        pytest.skip("needs the fault_size task and the multi fault kind")
    traj = make_trajectory("linear")
    scaler = _fit(linear_plant, traj)
    src = OnTheFlyWindows(linear_plant, traj, scaler, window=6, sample_hz=25, batch_size=8, onset_prob=0.5,
                          task=get_task("fault_size"))
    X, Y = next(iter(src))
    assert Y.shape == (8, 6, 6) and set(Y.unique().tolist()) <= {0.0, 0.5}
    ms = plant_motions(linear_plant, traj, 25, 3)
    assert torch.allclose(ms.targets(get_task("fault_size"))[1][:, 0], torch.full((125,), 0.5))
    multi = Plant(robot, make_fault("multi", n_faulty_probs=[0.0, 0.0, 1.0], per="motion"))
    src = OnTheFlyWindows(multi, traj, scaler, window=6, sample_hz=25, batch_size=8,
                          task=get_task("fault_multilabel"))
    X, Y = next(iter(src))
    assert Y.shape == (8, 6, 6) and (Y.sum(-1) == 2).all() and (Y == Y[:, :1]).all()  # two joints, all window
    ms = plant_motions(multi, traj, 25, 4)
    assert ms.label.tolist() == [2] * 4 and all((m.sum(1) == 2).all() for m in ms.mask)
    with pytest.raises(ValueError, match="classes=.* is not allowed with fault kind multi"):
        OnTheFlyWindows(multi, traj, scaler, window=6, sample_hz=25, classes=[0, 1])
