"""The plant: trajectory -> fault -> kinematics -> measurement, in one place."""

import pytest
import torch

from ur10fd.sim.faults import FAULT_KINDS, Offset, inject, joint_mask, label_from_mask, make_fault
from ur10fd.sim.measurement import MEASUREMENTS, Exact, make_measurement
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory


def test_along_is_the_stages_by_hand(robot):
    traj, fault = make_trajectory("linear"), Offset(0.5, amplitude_deg=0.2, disturbance_hz=3.0)
    masks = torch.stack([joint_mask(c, 6) for c in range(7)])
    s = Plant(robot, fault).along(traj, 50, masks)
    t, q = traj.sample(50)
    assert len(s) == 7 * len(t) and s.pose.dtype == torch.float64
    for c in (0, 3, 6):
        rows = slice(c * len(t), (c + 1) * len(t))
        q_true = inject(q, t, masks[c].expand_as(q), fault)
        assert torch.equal(s.q_true_rad[rows], q_true) and torch.equal(s.pose[rows], robot.fk(q_true))
        assert torch.equal(s.q_cmd_rad[rows], q) and torch.equal(s.t_s[rows], t)
        assert (s.label[rows] == c).all()


def test_onset_masks_the_fault_before_it_acts(robot):
    fault = Offset(1.0, onset_s=2.0)
    s = Plant(robot, fault).along(make_trajectory("linear"), 50, joint_mask(4, 6)[None])
    before = s.t_s < 2.0
    assert before.any() and (~before).any()
    assert not s.mask[before].any() and s.mask[~before, 3].all()
    assert torch.equal(s.q_true_rad[before], s.q_cmd_rad[before])  # the arm is still healthy
    assert (s.label[before] == 0).all() and (s.label[~before] == 4).all()


def test_draw_is_seeded_and_its_labels_are_the_masks(robot):
    plant = Plant(robot, Offset(0.5), pose_dtype=torch.float32)
    traj = make_trajectory("linear")
    a = plant.draw(traj, 300, torch.Generator().manual_seed(3))
    b = plant.draw(traj, 300, torch.Generator().manual_seed(3))
    assert torch.equal(a.pose, b.pose) and a.pose.dtype == torch.float32
    assert torch.equal(a.label, label_from_mask(a.mask)) and set(a.label.tolist()) == set(range(7))
    only = plant.draw(traj, 200, torch.Generator().manual_seed(4), classes=[0, 2])
    assert set(only.label.tolist()) == {0, 2}


def test_exact_measurement_and_registries():
    q, pose = torch.zeros(2, 6, dtype=torch.float64), torch.eye(4, dtype=torch.float64).expand(2, 4, 4)
    assert Exact()(q, pose) == (q, pose)
    assert "exact" in MEASUREMENTS and "offset" in FAULT_KINDS
    assert make_fault("offset", offset_deg=0.1).offset_deg == 0.1 and isinstance(make_measurement("exact"), Exact)
    with pytest.raises(ValueError, match="fault kind 'offset':"):
        make_fault("offset", size_deg=1)
    with pytest.raises(ValueError, match="unknown measurement kind 'tracker'"):
        make_measurement("tracker")


def test_plant_refuses_a_motion_of_another_arm(robot):
    with pytest.raises(ValueError, match="trajectory has 2 joints but robot"):
        Plant(robot, Offset()).along(make_trajectory("linear", start_deg=[0, 0], end_deg=[1, 1]), 50,
                                     joint_mask(0, 6)[None])
