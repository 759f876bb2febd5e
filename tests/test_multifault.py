"""The ``multi`` fault kind: several faulty joints at once, each its own size; its draws, the plant
with several True entries per mask, the offsets it reports, its config and its refusals."""

import math

import pytest
import torch

from ur10fd.config.build import build_scenario
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.jobs.entry import check_overrides
from ur10fd.sim.faults import (
    FAULT_KINDS,
    Multi,
    Range,
    class_masks,
    inject,
    joint_mask,
    label_from_mask,
    make_fault,
    subset_masks,
)
from ur10fd.sim.measurement import Noisy
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

F64 = torch.float64


# ---- the draws -------------------------------------------------------------------------------
def test_the_number_of_faulty_joints_follows_n_faulty_probs_and_the_joints_are_uniform():
    probs = [0.1, 0.4, 0.3, 0.2]
    n = 60_000
    m = Multi(n_faulty_probs=probs).draw_masks(n, 6, torch.Generator().manual_seed(0))
    assert m.shape == (n, 6) and m.dtype == torch.bool
    counts = torch.bincount(m.sum(1), minlength=7).double() / n
    for k, p in enumerate(probs):  # within 5 standard errors
        assert abs(float(counts[k]) - p) < 5 * math.sqrt(p * (1 - p) / n), (k, float(counts[k]))
    assert float(counts[4:].sum()) == 0
    per_joint = m.double().mean(0)  # E[count] / dof each
    mean_count = sum(k * p for k, p in enumerate(probs))
    assert float((per_joint - mean_count / 6).abs().max()) < 0.01
    pairs = m[m.sum(1) == 2]  # every one of the 15 pairs equally often
    freq = torch.stack([(pairs[:, i] & pairs[:, j]).double().mean() for i in range(6) for j in range(i + 1, 6)])
    assert float((freq - 1 / 15).abs().max()) < 0.01
    never = Multi(n_faulty_probs=[0.5, 0.0, 0.5]).draw_masks(5000, 6, torch.Generator().manual_seed(1))
    assert set(never.sum(1).tolist()) == {0, 2}  # a zero probability is never drawn


def test_the_draws_are_the_documented_ones():
    f = Multi(n_faulty_probs=[0.2, 0.3, 0.5], size_deg=[0.2, 0.9], per="sample")
    n, dof = 50, 6
    g = torch.Generator().manual_seed(3)
    mask = f.draw_masks(n, dof, g)
    t = torch.rand(n, generator=g, dtype=F64)
    delta = f.joint_delta_deg(t, mask, g)
    # by hand: count by inverse CDF, joints the count lowest of dof uniforms, then one Range draw over (n, dof)
    h = torch.Generator().manual_seed(3)
    u = torch.rand(n, generator=h, dtype=F64)
    count = (u >= 0.2).to(torch.int64) + (u >= 0.5).to(torch.int64)
    ranks = torch.rand(n, dof, generator=h, dtype=F64).argsort(1).argsort(1)
    assert torch.equal(mask, ranks < count[:, None])
    torch.rand(n, generator=h, dtype=F64)  # the times
    ref = Range(size_deg=[0.2, 0.9]).delta_deg(torch.zeros(n, dof, dtype=F64), h)
    assert torch.equal(delta, torch.where(mask, ref, torch.zeros((), dtype=F64)))
    sizes = delta[mask].abs()
    assert float(sizes.min()) >= 0.2 and float(sizes.max()) <= 0.9 and len(sizes.unique()) == len(sizes)
    assert (delta[mask] > 0).any() and (delta[mask] < 0).any()


def test_per_motion_is_one_size_per_joint_per_call_and_the_onset_holds_it_back(robot):
    traj = make_trajectory("linear")
    masks = subset_masks(6, 2)
    plant = Plant(robot, Multi(size_deg=[0.1, 1.0], per="motion", onset_s=2.0))
    g = torch.Generator().manual_seed(0)
    first = []
    for _ in range(2):
        s = plant.along(traj, 50, masks, g)
        off = s.offset_deg
        after = s.t_s >= 2.0
        assert not off[~after].any() and not s.mask[~after].any()  # before the onset: healthy, not yet faulty
        rows = off[after]
        for j in range(6):
            col = rows[s.mask[after][:, j], j]
            assert len(col) and float((col - col[0]).abs().max()) < 1e-12 and 0.1 <= abs(float(col[0])) <= 1.0  # one size per joint
        first.append(torch.stack([rows[s.mask[after][:, j], j][0] for j in range(6)]))
        assert torch.equal(s.mask[after], masks.repeat_interleave(len(s) // len(masks), 0)[after])
    assert not torch.equal(first[0], first[1])  # a new call, new sizes


# ---- through the plant -----------------------------------------------------------------------
def test_the_plant_draws_several_faulty_joints_and_reports_their_offsets(robot):
    traj = make_trajectory("linear")
    plant = Plant(robot, Multi(), pose_dtype=torch.float32)
    a = plant.draw(traj, 3000, torch.Generator().manual_seed(7))
    b = plant.draw(traj, 3000, torch.Generator().manual_seed(7))
    assert torch.equal(a.q_true_rad, b.q_true_rad) and torch.equal(a.pose, b.pose) and torch.equal(a.mask, b.mask)
    assert set(a.mask.sum(1).tolist()) == {0, 1, 2, 3} and a.known_label is None
    off = a.offset_deg
    assert torch.allclose(off, torch.rad2deg(a.q_true_rad - a.q_cmd_rad), rtol=0, atol=1e-12)
    assert torch.equal(off != 0, a.mask)  # every faulty joint moved, no healthy one did
    assert float(off[a.mask].abs().min()) >= 0.1 - 1e-9 and float(off[a.mask].abs().max()) <= 1.0 + 1e-9
    two = a.mask.sum(1) == 2
    pairs = off[two][a.mask[two]].view(-1, 2)  # the two faulty joints' offsets, row by row
    assert len(pairs) > 500 and bool((pairs[:, 0] != pairs[:, 1]).all())  # each joint its own size
    assert torch.equal(a.pose, robot.fk(a.q_true_rad.float()))
    with pytest.raises(ValueError, match="several faulty joints in one sample: use a multi-label task"):
        a.label  # noqa: B018
    single = a.mask[a.mask.sum(1) <= 1]
    assert torch.equal(label_from_mask(single), (single.to(torch.int64) * torch.arange(1, 7)).sum(1))


def test_the_offsets_are_the_fault_not_the_measured_joints(robot):
    """With encoder quantisation the measured commanded joints move; the offset stays the fault's."""
    plant = Plant(robot, Multi(size_deg=[0.3, 0.3], sign="negative"), Noisy(quantisation_deg=0.01))
    s = plant.draw(make_trajectory("linear"), 500, torch.Generator().manual_seed(2))
    assert torch.allclose(s.offset_deg, torch.where(s.mask, torch.tensor(-0.3, dtype=F64), 0.0), rtol=0, atol=1e-12)
    assert float((torch.rad2deg(s.q_true_rad - s.q_cmd_rad) - s.offset_deg).abs().max()) > 1e-4


def test_inject_and_run_take_given_masks_with_several_joints(robot):
    q = torch.zeros(4, 6, dtype=F64)
    t = torch.zeros(4, dtype=F64)
    mask = torch.stack([joint_mask(j, 6) for j in (0, [1, 2], [2, 5, 6], [1, 2, 3, 4, 5, 6])])
    f = Multi(n_faulty_probs=[0.5, 0.5], size_deg=[0.4, 0.4], sign="positive")
    out = torch.rad2deg(inject(q, t, mask, f, torch.Generator().manual_seed(0)))
    assert torch.allclose(out, torch.where(mask, torch.tensor(0.4, dtype=F64), 0.0), rtol=0, atol=1e-12)  # given masks, any count
    s = Plant(robot, f).run(t, q, mask, torch.Generator().manual_seed(0))
    assert torch.equal(s.mask, mask) and torch.allclose(s.offset_deg, out, rtol=0, atol=1e-12)


def test_subset_masks():
    assert subset_masks(6, 3).shape == (1 + 6 + 15 + 20, 6)
    assert torch.equal(subset_masks(6, 1), class_masks(6))
    m = subset_masks(4, 4)
    assert len({tuple(r.tolist()) for r in m}) == 16 and m.sum(1).tolist() == sorted(m.sum(1).tolist())
    with pytest.raises(ValueError, match=r"max_faulty must be an integer in \[0, 6\]"):
        subset_masks(6, 7)


# ---- refusals --------------------------------------------------------------------------------
def test_the_plant_refuses_what_multi_cannot_do(robot, iiwa):
    traj = make_trajectory("linear")
    with pytest.raises(ValueError, match="classes=\\[0, 2\\] is not allowed with fault kind multi"):
        Plant(robot, Multi()).draw(traj, 10, torch.Generator(), classes=[0, 2])
    eight = [0.2] * 5 + [0.0] * 3  # up to 7 faulty joints
    with pytest.raises(ValueError, match="up to 7 faulty joints but the arm has 6 joints: give at most 7 probabilities"):
        Plant(robot, Multi(n_faulty_probs=eight))
    Plant(iiwa, Multi(n_faulty_probs=eight))  # 7 joints: fine
    with pytest.raises(ValueError, match="fault kind multi gives every faulty joint its own size"):
        Multi().delta_deg(torch.zeros(3, dtype=F64))


@pytest.mark.parametrize("params, message", [
    ({"n_faulty_probs": [0.5, 0.6]}, "n_faulty_probs must sum to 1, got [0.5, 0.6]"),
    ({"n_faulty_probs": [1.5, -0.5]}, "n_faulty_probs must hold probabilities >= 0"),
    ({"n_faulty_probs": 0.5}, "n_faulty_probs must be a list of 1 to 65 probabilities"),
    ({"n_faulty_probs": []}, "n_faulty_probs must be a list of 1 to 65 probabilities"),
    ({"n_faulty_probs": [True, False]}, "n_faulty_probs must be a list of 1 to 65 probabilities"),
    ({"n_faulty_probs": [0.5, float("nan")]}, "n_faulty_probs must be finite"),
    ({"n_faulty_probs": ["a", 1]}, "n_faulty_probs must be a number, got 'a'"),
    ({"size_deg": [0.0, 1.0]}, "size_deg must be > 0 at both ends for distribution=log_uniform"),
    ({"size_deg": [1.0, 0.5]}, "size_deg must have lo <= hi"),
    ({"size_deg": [1, 100]}, "size_deg must be <= 90 at both ends"),
    ({"distribution": "normal"}, "distribution must be one of log_uniform, uniform"),
    ({"sign": "+"}, "sign must be one of both, positive, negative"),
    ({"per": "batch"}, "per must be one of sample, motion"),
    ({"onset_s": -1}, "onset_s must be >= 0"),
    ({"amplitude_deg": [0, 1]}, "fault kind 'multi':"),
])
def test_bad_values_are_refused_in_one_line(params, message):
    with pytest.raises(ValueError) as err:
        make_fault("multi", **params)
    assert message in str(err.value) and "\n" not in str(err.value)


# ---- config ----------------------------------------------------------------------------------
def test_the_config_builds_multi_and_refuses_its_bad_values():
    assert "multi" in FAULT_KINDS
    assert build_scenario(compose_config("train", ["fault=multi"])).fault == Multi()  # YAML = the code's defaults
    sc = build_scenario(compose_config("train", ["fault=multi", "fault.n_faulty_probs=[0.5,0.5]", "fault.per=motion",
                                                 "onset_s=1.5", "fault.size_deg=[0.2,0.4]"]))
    assert sc.fault == Multi(n_faulty_probs=[0.5, 0.5], per="motion", onset_s=1.5, size_deg=[0.2, 0.4])
    assert sc.fault.describe() == "0..1 faulty joints (p 0.5/0.5), each +-0.2..0.4 deg log_uniform per motion, from 1.5 s"
    check_overrides(["fault=multi", "measurement=noisy", "task=fault_multilabel"], "train", validate)
    for args, message in [
        (["fault=multi", "fault.n_faulty_probs=[0.5,0.4]"], "fault.n_faulty_probs must sum to 1"),
        (["fault=multi", "fault.n_faulty_probs=[1.0]"], "is not allowed for training: the fault never moves a joint"),
        (["fault=multi", "fault_deg=0.3"], "fault_deg=0.3 does not reach fault=multi"),
    ]:
        with pytest.raises(ValueError) as err:
            check_overrides(args, "train", validate)
        assert message in str(err.value) and "\n" not in str(err.value)
