"""The ``noisy`` measurement kind: pose noise, its left-multiplied orientation convention,
quantisation, biases, ranges of stds, reproducibility, nominal-model mismatch, refusals and the
config that builds it."""

import math

import pytest
import torch
from hypothesis import HealthCheck, given, settings

from fuzz import examples
from hypothesis import strategies as st

from ur10fd.config.build import build_scenario
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.jobs.entry import check_overrides
from ur10fd.sim.faults import Offset, joint_mask
from ur10fd.sim.kinematics import load_robot
from ur10fd.sim.measurement import MEASUREMENTS, Exact, Noisy, make_measurement
from ur10fd.sim.plant import Plant
from ur10fd.sim.rotations import matrix_to_rotvec, rotvec_to_matrix
from ur10fd.sim.trajectory import make_trajectory
from override_text import override_text

N = 100_000


def random_poses(n, seed=0, dtype=torch.float64):
    """n poses with rotations far from the identity (a left and a right product differ)."""
    g = torch.Generator().manual_seed(seed)
    T = torch.zeros(n, 4, 4, dtype=torch.float64)
    T[:, :3, :3] = rotvec_to_matrix((torch.rand(n, 3, generator=g, dtype=torch.float64) - 0.5) * 4)
    T[:, :3, 3] = torch.rand(n, 3, generator=g, dtype=torch.float64) * 2 - 1
    T[:, 3, 3] = 1
    q = (torch.rand(n, 6, generator=g, dtype=torch.float64) - 0.5) * 2 * math.pi
    return q, T.to(dtype)


def measure(m, q, T, seed=1):
    return m(q, T, torch.Generator().manual_seed(seed))


def rot_err_deg(R_meas, R_ref):
    """log(R_meas R_ref^T) in degrees, (N, 3)."""
    return torch.rad2deg(matrix_to_rotvec(R_meas @ R_ref.transpose(-1, -2)))


def test_noise_statistics_match_the_configured_sigmas():
    q, T = random_poses(N)
    _, M = measure(Noisy(position_mm=0.2, orientation_deg=0.5), q, T)
    dp_mm = (M[:, :3, 3] - T[:, :3, 3]) * 1000
    w_deg = rot_err_deg(M[:, :3, :3], T[:, :3, :3])
    for err, sigma in ((dp_mm, 0.2), (w_deg, 0.5)):
        assert err.mean(0).abs().max() < 0.02 * sigma  # unbiased (4 sigma of the mean is 1.3 %)
        std = err.std(0)
        assert ((std / sigma - 1).abs() < 0.02).all(), std  # each axis within 2 % (0.2 % expected)
        assert abs(float((err[:, 0] * err[:, 1]).mean()) / sigma ** 2) < 0.02  # isotropic: uncorrelated
    # the rotations stay rotations, the bottom row stays [0 0 0 1]
    R = M[:, :3, :3]
    assert torch.allclose(R @ R.transpose(-1, -2), torch.eye(3, dtype=R.dtype).expand_as(R), atol=1e-12)
    assert torch.equal(M[:, 3], T[:, 3])


def test_orientation_noise_is_left_multiplied_in_the_base_frame():
    q, T = random_poses(1000)
    m = Noisy(position_mm=0.3, orientation_deg=2.0)
    _, M = measure(m, q, T, seed=5)
    # the documented draw order: position noise, then orientation noise, float64
    g = torch.Generator().manual_seed(5)
    dp = torch.randn(1000, 3, generator=g, dtype=torch.float64) * 0.3e-3
    w = torch.deg2rad(torch.randn(1000, 3, generator=g, dtype=torch.float64) * 2.0)
    R = T[:, :3, :3]
    assert torch.allclose(M[:, :3, 3], T[:, :3, 3] + dp, atol=1e-15)
    assert torch.allclose(M[:, :3, :3], rotvec_to_matrix(w) @ R, atol=1e-14)
    assert torch.allclose(matrix_to_rotvec(M[:, :3, :3] @ R.transpose(-1, -2)), w, atol=1e-10)  # log(R_m R^T) = w
    # a right product (tool frame) would be another pose
    right = matrix_to_rotvec(R.transpose(-1, -2) @ M[:, :3, :3])
    assert (right - w).norm(dim=-1).median() > 0.1 * w.norm(dim=-1).median()


def test_a_range_of_stds_draws_each_samples_std_within_it():
    q, T = random_poses(N)
    _, M = measure(Noisy(position_mm=[0.1, 0.3], orientation_deg=0.0), q, T, seed=2)
    dp = (M[:, :3, 3] - T[:, :3, 3]) * 1000
    # a uniform scale mixture: E[s^2] = (lo^2 + lo hi + hi^2) / 3, heavier tails than one Gaussian
    expected = math.sqrt((0.1 ** 2 + 0.1 * 0.3 + 0.3 ** 2) / 3)
    assert ((dp.std(0) / expected - 1).abs() < 0.02).all()
    kurtosis = float((dp ** 4).mean() / (dp ** 2).mean() ** 2)
    assert kurtosis > 3.2  # one Gaussian: 3; this mixture: 3 E[s^4] / E[s^2]^2 = 3.48
    # each sample's std is inside [lo, hi]: the documented draws, reproduced
    g = torch.Generator().manual_seed(2)
    s = 0.1 + 0.2 * torch.rand(N, generator=g, dtype=torch.float64)
    noise = torch.randn(N, 3, generator=g, dtype=torch.float64) * s[:, None]
    assert torch.allclose(dp, noise, atol=1e-9) and s.min() >= 0.1 and s.max() <= 0.3
    # a range of one value is that number exactly (nothing drawn for the std)
    a = measure(Noisy(position_mm=[0.2, 0.2], orientation_deg=[0.1, 0.1]), q[:100], T[:100])[1]
    b = measure(Noisy(position_mm=0.2, orientation_deg=0.1), q[:100], T[:100])[1]
    assert torch.equal(a, b)


def test_quantisation_rounds_the_reported_joints():
    q, T = random_poses(20_000)
    step = 0.01
    qm, M = measure(Noisy(position_mm=0, orientation_deg=0, quantisation_deg=step), q, T)
    ticks = torch.rad2deg(qm) / step
    assert torch.allclose(ticks, ticks.round(), atol=1e-6)  # multiples of the resolution
    err = (qm - q).abs()
    assert err.max() <= math.radians(step) / 2 * (1 + 1e-9)  # the nearest multiple
    assert err.max() > 0.49 * math.radians(step)  # and not always the same one
    assert M is T  # the pose is not touched
    assert measure(Noisy(position_mm=0, orientation_deg=0), q, T)[0] is q  # 0 = off


def test_biases_are_constant_and_applied_before_the_noise():
    q, T = random_poses(500)
    b_mm, b_deg = [1.0, -2.0, 3.0], [0.1, 0.2, -0.3]
    _, B = measure(Noisy(position_mm=0, orientation_deg=0, bias_mm=b_mm, bias_deg=b_deg), q, T)
    assert torch.allclose((B[:, :3, 3] - T[:, :3, 3]) * 1000, torch.tensor(b_mm, dtype=torch.float64), atol=1e-9)
    assert torch.allclose(rot_err_deg(B[:, :3, :3], T[:, :3, :3]), torch.tensor(b_deg, dtype=torch.float64).expand(500, 3),
                          atol=1e-9)
    # with noise: the noise is about the biased pose, left-multiplied
    _, M = measure(Noisy(position_mm=0.1, orientation_deg=0.5, bias_mm=b_mm, bias_deg=b_deg), q, T, seed=3)
    _, M0 = measure(Noisy(position_mm=0.1, orientation_deg=0.5), q, T, seed=3)
    assert torch.allclose(M[:, :3, 3] - B[:, :3, 3], M0[:, :3, 3] - T[:, :3, 3], atol=1e-12)
    assert torch.allclose(rot_err_deg(M[:, :3, :3], B[:, :3, :3]), rot_err_deg(M0[:, :3, :3], T[:, :3, :3]), atol=1e-8)


def test_draws_are_seeded_float64_and_exact_draws_nothing():
    q, T = random_poses(2000)
    m = Noisy(position_mm=[0.05, 0.2], orientation_deg=[0.01, 0.1], quantisation_deg=0.001)
    a, b, c = measure(m, q, T, 7), measure(m, q, T, 7), measure(m, q, T, 8)
    assert torch.equal(a[0], b[0]) and torch.equal(a[1], b[1]) and not torch.equal(a[1], c[1])
    f32 = measure(m, q, T.to(torch.float32), 7)[1]  # the same draws in another dtype
    assert f32.dtype == torch.float32 and torch.allclose(f32.double(), a[1], atol=1e-6)
    for quiet in (Exact(), Noisy(position_mm=0, orientation_deg=0)):
        g = torch.Generator().manual_seed(0)
        before = g.get_state()
        out = quiet(q, T, g)
        assert out[0] is q and out[1] is T and torch.equal(g.get_state(), before)


@pytest.mark.parametrize("params, message", [
    ({"position_mm": -0.1}, "position_mm must be >= 0, got -0.1"),
    ({"position_mm": float("nan")}, "position_mm must be finite"),
    ({"orientation_deg": [0.2, 0.1]}, "orientation_deg must have lo <= hi, got [0.2, 0.1]"),
    ({"orientation_deg": [0.1, 0.2, 0.3]}, "orientation_deg must be a number >= 0 or a range [lo, hi]"),
    ({"position_mm": "big"}, "position_mm must be a number >= 0 or a range [lo, hi]"),
    ({"position_mm": True}, "position_mm must be a number >= 0"),
    ({"quantisation_deg": -1}, "quantisation_deg must be >= 0, got -1"),
    ({"position_mm": [0.1, 1e300]}, "position_mm must be at most 1000 mm in magnitude"),
    ({"orientation_deg": 100}, "orientation_deg must be at most 90 deg in magnitude"),
    ({"bias_mm": [0, 0, -2000]}, "bias_mm must be at most 1000 mm in magnitude"),
    ({"true_origin_mm": [[1, 0, 0, 1e6]]}, "true_origin_mm must be at most 1000 mm in magnitude"),
    ({"bias_mm": [1, 2]}, "bias_mm must be exactly 3 numbers [x, y, z], got [1, 2]"),
    ({"bias_deg": [0, 0, float("inf")]}, "bias_deg must be finite"),
    ({"true_origin_mm": [[0, 1, 2, 3]]}, "true_origin_mm: the joint of a row must be a joint number >= 1"),
    ({"true_origin_mm": [[2, 1, 2]]}, "true_origin_mm rows must be [joint, dx, dy, dz]"),
    ({"true_origin_mm": [[2, 1, 2, 3], [2, 0, 0, 1]]}, "true_origin_mm: joint 2 is given twice"),
])
def test_bad_values_are_refused_in_one_line_naming_the_field(params, message):
    with pytest.raises(ValueError) as err:
        make_measurement("noisy", **params)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_true_arm_has_its_joint_origin_moved_in_its_parent_frame(robot, tmp_path):
    # the UR10's d4 (wrist_2's origin z in its parent frame): 163.941 mm true, 163.9 nominal
    text = (load_robot().urdf_path).read_text()
    assert 'xyz="0.0 0 0.1639"' in text
    true_urdf = tmp_path / "ur10_true.urdf"
    true_urdf.write_text(text.replace('xyz="0.0 0 0.1639"', 'xyz="0.0 0 0.163941"'))
    m = Noisy(position_mm=0, orientation_deg=0, true_origin_mm=[[5, 0, 0, 0.041]])
    moved, reference = m.true_robot(robot), load_robot(true_urdf)
    q = (torch.rand(64, 6, generator=torch.Generator().manual_seed(0), dtype=torch.float64) - 0.5) * 6
    assert torch.allclose(moved.fk(q), reference.fk(q), atol=1e-13)
    assert torch.allclose(moved.fk_reference(q), reference.fk(q), atol=1e-12)
    shift = (moved.fk(q) - robot.fk(q))[:, :3, 3].norm(dim=-1)
    assert torch.allclose(shift, torch.full_like(shift, 0.041e-3), atol=1e-12)  # a translation: 0.041 mm everywhere
    assert robot.fk(q).equal(load_robot().fk(q))  # the nominal arm is untouched
    assert Noisy().true_robot(robot) is robot and Exact().true_robot(robot) is robot
    with pytest.raises(ValueError, match=r"true_origin_mm: joint 7 is not a joint of robot 'ur10' \(it has 6"):
        Noisy(true_origin_mm=[[7, 0, 0, 1]]).true_robot(robot)


def test_the_plant_measures_the_true_arm_and_reports_the_nominal_joints(robot):
    traj, masks = make_trajectory("linear"), torch.stack([joint_mask(c, 6) for c in range(7)])
    exact = Plant(robot, Offset(0.5)).along(traj, 50, masks)
    # joint 1's origin is in the base frame: the whole arm moves by (1, 2, 3) mm
    m = Noisy(position_mm=0, orientation_deg=0, true_origin_mm=[[1, 1, 2, 3]])
    s = Plant(robot, Offset(0.5), m).along(traj, 50, masks, torch.Generator().manual_seed(0))
    assert torch.equal(s.q_true_rad, exact.q_true_rad) and torch.equal(s.q_cmd_rad, exact.q_cmd_rad)
    assert torch.allclose(s.pose[:, :3, 3] - exact.pose[:, :3, 3], torch.tensor([1e-3, 2e-3, 3e-3], dtype=torch.float64),
                          atol=1e-12)
    assert torch.allclose(s.pose[:, :3, :3], exact.pose[:, :3, :3], atol=1e-12)
    # noise through the plant: seeded, the same rows as the exact plant plus the noise
    noisy = Plant(robot, Offset(0.5), Noisy(position_mm=0.1, orientation_deg=0.01))
    a = noisy.along(traj, 50, masks, torch.Generator().manual_seed(4))
    b = noisy.along(traj, 50, masks, torch.Generator().manual_seed(4))
    assert torch.equal(a.pose, b.pose) and not torch.equal(a.pose, exact.pose)
    assert (a.pose - exact.pose)[:, :3, 3].abs().max() < 1e-3  # 0.1 mm noise: below 1 mm everywhere
    d = noisy.draw(traj, 500, torch.Generator().manual_seed(1))
    e = noisy.draw(traj, 500, torch.Generator().manual_seed(1))
    assert torch.equal(d.pose, e.pose) and torch.equal(d.label, e.label)


def test_the_training_config_builds_the_noisy_measurement():
    assert "noisy" in MEASUREMENTS
    cfg = compose_config("train", ["measurement=noisy", "measurement.position_mm=[0.05,0.2]",
                                   "measurement.bias_deg=[0,0,0.01]", "measurement.true_origin_mm=[[5,0,0,0.041]]"])
    sc = build_scenario(cfg)
    m = sc.measurement
    assert isinstance(m, Noisy) and m.position_mm == (0.05, 0.2) and m.orientation_deg == (0.01, 0.01)
    assert m.bias_deg == (0.0, 0.0, 0.01) and m.true_origin_mm == ((5, 0.0, 0.0, 0.041),)
    assert sc.plant().true_robot is not sc.robot
    validate(cfg)
    default = build_scenario(compose_config("train", ["measurement=noisy"])).measurement
    assert default == Noisy()  # the YAML says what the code's defaults say


@pytest.mark.parametrize("args, message", [
    (["measurement=noisy", "measurement.position_mm=[0.3,0.1]"], "measurement.position_mm must have lo <= hi"),
    (["measurement=noisy", "measurement.orientation_deg=-1"], "measurement.orientation_deg must be >= 0, got -1"),
    (["measurement=noisy", "measurement.bias_mm=[1,2]"], "measurement.bias_mm must be exactly 3 numbers"),
    (["measurement=noisy", "measurement.true_origin_mm=[[7,0,0,1]]"], "measurement.true_origin_mm: joint 7 is not a joint"),
    (["measurement=noisy", "measurement.sigma=1"], "unknown key 'measurement.sigma'"),
    (["measurement.position_mm=0.1"], "unknown key 'measurement.position_mm'"),  # exact takes no fields
])
def test_bad_measurement_overrides_are_refused_before_any_work(args, message):
    with pytest.raises(ValueError) as err:
        check_overrides(args, "train", validate)
    assert message in str(err.value) and "\n" not in str(err.value)


_numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=False),
                     st.integers(min_value=-10 ** 30, max_value=10 ** 30), st.sampled_from([0, -1, 1e-300, 1e308]))
_values = st.one_of(_numbers, st.lists(_numbers, max_size=4), st.lists(st.lists(_numbers, max_size=5), max_size=3),
                    st.text(alphabet="abc_-019.", max_size=8), st.booleans(), st.none())




@settings(max_examples=examples(30), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from(["measurement.position_mm", "measurement.orientation_deg", "measurement.quantisation_deg",
                            "measurement.bias_mm", "measurement.bias_deg", "measurement.true_origin_mm",
                            "fault.size_deg", "fault.amplitude_deg", "fault.disturbance_hz", "fault.sign",
                            "fault.per", "fault.distribution", "fault.onset_s", "fault_deg"]), value=_values)
def test_any_new_kind_override_is_accepted_or_refused_in_one_line(key, value):
    group = ["measurement=noisy"] if key.startswith("measurement") else ["fault=range"]
    try:
        check_overrides([*group, f"{key}={override_text(value)}"], "train", validate)
    except ValueError as exc:
        assert str(exc) and "\n" not in str(exc)
