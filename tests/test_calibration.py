"""A UR arm's own calibration file (UR's ``kinematics:`` YAML) and the shipped UR arms' nominal models:
their FK against an independent product of their origins, the kinematics hash, one-line refusals of
files that cannot be the arm's, ``robot.calibration=`` through the config, and simulated real arms
whose deviations are drawn at the sizes real factory calibrations show.

The reference everywhere is ``prod_i Origin_i Rz(q_i)`` written here with NumPy from the numbers
typed in this file (the origins: ``Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll)``), not the package's code.
"""

import math
import os
from pathlib import Path

import numpy as np
import pytest
import torch

from ur10fd.sim.calibration import (
    CALIBRATION_JOINTS,
    ORIGIN_KEYS,
    ROTATION_DEVIATION,
    TRANSLATION_DEVIATION,
    UR_ARMS,
    UR_URDF_ARMS,
    CalibrationError,
    content_hash,
    draw_origin_deviations,
    draw_true_arm,
    read_calibration,
    ur_urdf,
    write_ur_urdfs,
)
from ur10fd.sim.fk import SampleKinematics, compile_chain
from ur10fd.sim.robot import load_robot

DATA = Path(__file__).resolve().parent / "data"
EPS = np.finfo(np.float64).eps

#: (d1, a2, a3, d4, d5, d6) m, typed from Universal Robots' published tables (ur10: the study's d4 = 163.9 mm).
DH = {
    "ur3": (0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819),
    "ur5": (0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823),
    "ur10": (0.1273, -0.612, -0.5723, 0.1639, 0.1157, 0.0922),
    "ur3e": (0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921),
    "ur5e": (0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996),
    "ur10e": (0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655),
    "ur16e": (0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655),
    "ur20": (0.2363, -0.862, -0.7287, 0.201, 0.1593, 0.1543),
    "ur30": (0.2363, -0.637, -0.5037, 0.201, 0.1593, 0.1543),
}
MODELS = list(DH)


def nominal(model):
    """(6, 6) x y z roll pitch yaw of UR's layout (config/<model>/default_kinematics.yaml), exact right angles."""
    d1, a2, a3, d4, d5, d6 = DH[model]
    h, p = math.pi / 2, math.pi
    return np.array([[0, 0, d1, 0, 0, 0], [0, 0, 0, h, 0, 0], [a2, 0, 0, 0, 0, 0], [a3, 0, d4, 0, 0, 0],
                     [0, -d5, 0, h, 0, 0], [0, d6, 0, h, p, p]], dtype=np.float64)


def origin(x, y, z, roll, pitch, yaw):
    def rot(axis, a):
        c, s = math.cos(a), math.sin(a)
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        R = np.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R

    T = np.eye(4)
    T[:3, :3] = rot(2, yaw) @ rot(1, pitch) @ rot(0, roll)
    T[:3, 3] = (x, y, z)
    return T


def product(origins, q):
    """(N, 4, 4): prod_i Origin_i Rz(q_i), one configuration at a time, plain NumPy float64."""
    out = np.empty((len(q), 4, 4))
    O = [origin(*row) for row in origins]
    for n, qn in enumerate(q):
        T = np.eye(4)
        for i, qi in enumerate(qn):
            T = T @ O[i] @ origin(0, 0, 0, 0, 0, qi)
        out[n] = T
    return out


def errors(T, ref):
    """(max position error m, max rotation angle rad) over the batch; the angle from the chord
    ||R - R_ref||_F = 2 sqrt(2) sin(angle / 2), which stays accurate near zero."""
    pos = np.linalg.norm(T[:, :3, 3] - ref[:, :3, 3], axis=1).max()
    chord = np.linalg.norm(T[:, :3, :3] - ref[:, :3, :3], axis=(1, 2)).max()
    return pos, 2 * math.asin(min(1.0, chord / (2 * math.sqrt(2))))


def tolerance(origins):
    """Rounding of a 12-factor float64 product of unit-size rotations over the arm's reach: a few
    eps per factor times (1 + reach); float32 anywhere (~1e-7) would be far above it."""
    reach = 1.0 + np.abs(np.asarray(origins)[:, :3]).sum()
    return 64 * EPS * reach


def random_q(n, seed):
    return np.random.default_rng(seed).uniform(-2 * math.pi, 2 * math.pi, (n, 6))


def write_yaml(path, origins, hash_="calib_123", fmt=repr):
    lines = ["kinematics:"]
    for j, row in zip(CALIBRATION_JOINTS, origins):
        lines.append(f"  {j}:")
        lines += [f"    {k}: {fmt(float(v))}" for k, v in zip(ORIGIN_KEYS, row)]
    lines.append(f"  hash: {hash_}")
    path.write_text("\n".join(lines) + "\n")
    return path


def perturbed(model, seed, t_m=1e-3, r_rad=math.radians(0.3)):
    """The model's nominal origins moved by up to t_m and turned by up to r_rad per value (uniform)."""
    rng = np.random.default_rng(seed)
    o = nominal(model).copy()
    o[:, :3] += rng.uniform(-t_m, t_m, (6, 3)) / math.sqrt(3)
    o[:, 3:] += rng.uniform(-r_rad, r_rad, (6, 3)) / math.sqrt(3)
    return o


def fk_all_paths(robot, q):
    """The arm's poses through every FK engine: Robot.fk (batched and <= 4 poses), pytorch-kinematics'
    chain, the per-sample twin and the compiled chain."""
    qt = torch.tensor(q, dtype=torch.float64)
    out = {"fk": robot.fk(qt).numpy(), "fk_small": robot.fk(qt[:3]).numpy(), "fk_reference": robot.fk_reference(qt).numpy()}
    kin = SampleKinematics(robot)
    out["sample"] = np.stack([kin(qn).copy() for qn in q])
    fk = compile_chain(robot.folded_transforms)
    rows = np.array([fk(list(np.cos(qn)), list(np.sin(qn))) for qn in q]).reshape(-1, 3, 4)
    out["compiled"] = np.concatenate([rows, np.broadcast_to([[[0, 0, 0, 1.0]]], (len(q), 1, 4))], axis=1)
    return out


# --------------------------------------------------------------------------------------------
# A calibration file's FK, every UR model, every engine
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
def test_calibrated_fk_equals_the_product_of_the_files_origins(model, tmp_path):
    origins = perturbed(model, seed=len(model) + int(DH[model][0] * 1e4))
    path = write_yaml(tmp_path / f"{model}.yaml", origins, "calib_42")
    robot = load_robot(model, calibration=path)
    q = random_q(300, seed=7)
    ref = product(origins, q)
    tol = tolerance(origins)
    assert tol <= 1e-9
    for name, T in fk_all_paths(robot, q).items():
        n = len(T)
        pos, rot = errors(T, ref[:n])
        assert pos <= tol and rot <= tol, (name, pos, rot, tol)
    # the calibration is not the nominal arm: the same check against the nominal product fails
    assert errors(robot.fk(torch.tensor(q)).numpy(), product(nominal(model), q))[0] > 1e-4
    assert robot.dof == 6 and robot.root_link == "base_link" and robot.tip_link == "tool0"


@pytest.mark.parametrize("name", ["ur10_calibration.yaml", "ur10e_calibration.yaml"])
def test_committed_synthetic_files_load_with_their_hash(name):
    import yaml

    path = DATA / name
    raw = yaml.safe_load(path.read_text())["kinematics"]
    origins = np.array([[float(raw[j][k]) for k in ORIGIN_KEYS] for j in CALIBRATION_JOINTS])
    model = name.split("_")[0]
    robot = load_robot(model, calibration=path)
    assert robot.kinematics_hash == raw["hash"] and robot.calibration.source == path
    q = random_q(200, seed=3)
    pos, rot = errors(robot.fk(torch.tensor(q)).numpy(), product(origins, q))
    assert pos <= tolerance(origins) and rot <= tolerance(origins)


def test_equivalent_rotations_written_differently_load_as_the_same_arm(tmp_path):
    """roll pitch yaw and (roll + pi, pi - pitch, yaw + pi), or an angle + 2 pi, are one rotation:
    the file is accepted and its FK is the product of what it says."""
    o = perturbed("ur5e", seed=5)
    flipped = o.copy()
    flipped[3, 3:] = o[3, 3] + math.pi, math.pi - o[3, 4], o[3, 5] + math.pi
    flipped[1, 3] += 2 * math.pi
    a = load_robot("ur5e", calibration=write_yaml(tmp_path / "a.yaml", o))
    b = load_robot("ur5e", calibration=write_yaml(tmp_path / "b.yaml", flipped))
    q = random_q(100, seed=9)
    ref = product(flipped, q)
    assert errors(b.fk(torch.tensor(q)).numpy(), ref)[0] <= tolerance(o)
    assert errors(a.fk(torch.tensor(q)).numpy(), ref)[0] <= 8 * tolerance(o)  # 2 pi and pi shifts round differently


def test_numbers_yaml_reads_as_strings_are_numbers(tmp_path):
    """YAML 1.1 reads ``1e-05`` (no dot) as a string; ur_calibration's writers may put it so."""
    o = perturbed("ur10", seed=2)
    path = write_yaml(tmp_path / "c.yaml", o, fmt=lambda v: f"{round(v * 1e15)}e-15")
    assert "0e-15" in path.read_text() and "." not in path.read_text()
    robot = load_robot("ur10", calibration=path)
    q = random_q(50, seed=1)
    assert errors(robot.fk(torch.tensor(q)).numpy(), product(read_calibration(path).origins, q))[0] <= tolerance(o)


# --------------------------------------------------------------------------------------------
# The shipped nominal arms
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
def test_nominal_arm_equals_the_product_of_its_nominal_origins(model):
    robot = load_robot(model)
    q = random_q(300, seed=11)
    ref = product(nominal(model), q)
    pos, rot = errors(robot.fk(torch.tensor(q)).numpy(), ref)
    assert pos <= tolerance(nominal(model)) and rot <= tolerance(nominal(model)), (pos, rot)
    assert robot.name == model and robot.calibration is None


#: Per model: velocity limits deg/s, efforts N m (UR's joint_limits.yaml); ur3 / ur3e: wrist 3 endless.
LIMITS = {
    "ur3e": ((180, 180, 180, 360, 360, 360), (54, 54, 28, 9, 9, 9)),
    "ur5e": ((180,) * 6, (150, 150, 150, 28, 28, 28)),
    "ur10e": ((120, 120, 180, 180, 180, 180), (330, 330, 150, 54, 54, 54)),
    "ur16e": ((120, 120, 180, 180, 180, 180), (330, 330, 150, 54, 54, 54)),
    "ur20": ((120, 120, 150, 210, 210, 210), (738, 738, 433, 107, 107, 107)),
    "ur30": ((120, 120, 150, 210, 210, 210), (738, 738, 433, 107, 107, 107)),
}


@pytest.mark.parametrize("model", list(LIMITS))
def test_ur_arms_carry_their_joint_limits(model):
    robot = load_robot(model)
    vel, _ = LIMITS[model]
    assert np.allclose(robot.velocity_rad_s.numpy(), np.radians(vel), rtol=0, atol=4 * EPS)
    endless = 5 if model == "ur3e" else None
    for j in range(6):
        lo, hi = float(robot.lower_rad[j]), float(robot.upper_rad[j])
        assert (lo, hi) == ((-math.inf, math.inf) if j == endless else (-2 * math.pi, 2 * math.pi))


def test_shipped_ur_urdfs_are_generated_from_the_tables(tmp_path):
    for name in UR_URDF_ARMS:
        assert (Path(load_robot(name).urdf_path)).read_text() == ur_urdf(name)
    assert set(UR_URDF_ARMS) == set(LIMITS) and set(UR_ARMS) == set(MODELS)
    assert write_ur_urdfs(check=True) == []
    write_ur_urdfs(tmp_path)
    (tmp_path / "ur5e.urdf").write_text(ur_urdf("ur5e").replace("0.3922", "0.3921"))
    assert write_ur_urdfs(tmp_path, check=True) == [tmp_path / "ur5e.urdf"]


#: Universal Robots' own default_kinematics.yaml values (Universal_Robots_ROS2_Description 2.4.5):
#: the converter's rounding (1.570796327, 1.570796326589793, -2e-11) stays below 3e-10.
UR_FILES = {  # the entries where a file differs from an exact layout of its DH lengths
    "ur10e": {(1, 3): 1.570796327, (4, 3): 1.570796327, (4, 2): -2.458164590756244e-11, (5, 2): -2.390480459346185e-11,
              (5, 3): 1.570796326589793, (5, 4): 3.141592653589793, (5, 5): 3.141592653589793},
}


def test_nominal_origins_are_ur_published_values_to_their_rounding():
    for model in MODELS:
        assert np.array_equal(UR_ARMS[model].origins(), nominal(model)), model
    ur = nominal("ur10e").copy()
    for (i, k), v in UR_FILES["ur10e"].items():
        ur[i, k] = v
    assert 0 < np.abs(ur - nominal("ur10e")).max() <= 3e-10


# --------------------------------------------------------------------------------------------
# The kinematics hash
# --------------------------------------------------------------------------------------------
def test_kinematics_hash(tmp_path):
    import re

    a, b = load_robot("ur10e"), load_robot("ur10e")
    assert re.fullmatch(r"nominal_[0-9a-f]{16}", a.kinematics_hash) and a.kinematics_hash == b.kinematics_hash
    hashes = {load_robot(m).kinematics_hash for m in MODELS + ["iiwa14"]}
    assert len(hashes) == len(MODELS) + 1
    path = write_yaml(tmp_path / "c.yaml", perturbed("ur10e", 1), "calib_98765")
    cal = load_robot("ur10e", calibration=path)
    assert cal.kinematics_hash == "calib_98765" and str(path) in repr(cal)
    moved = a.with_joint_origins_moved({1: (1e-4, 0, 0)})
    assert moved.kinematics_hash != a.kinematics_hash and a.kinematics_hash == b.kinematics_hash


# --------------------------------------------------------------------------------------------
# Refusals: one line, naming the file and what is wrong
# --------------------------------------------------------------------------------------------
def _good_text(model="ur10e"):
    lines = ["kinematics:"]
    for j, row in zip(CALIBRATION_JOINTS, perturbed(model, 3)):
        lines += [f"  {j}:"] + [f"    {k}: {float(v)!r}" for k, v in zip(ORIGIN_KEYS, row)]
    return "\n".join(lines + ["  hash: calib_1", ""])


def _edit(model, i, k, delta):
    o = perturbed(model, 3)
    o[i, k] += delta
    return o


REFUSED = {
    "another model": ("ur10", lambda p: write_yaml(p, nominal("ur10e")), r"this looks like a ur10e's calibration, not a ur10's"),
    "ur3e as ur3": ("ur3", lambda p: write_yaml(p, perturbed("ur3e", 4)), r"this looks like a ur3e's calibration, not a ur3's"),
    "ur3 as ur3e": ("ur3e", lambda p: write_yaml(p, perturbed("ur3", 4)), r"this looks like a ur3's calibration, not a ur3e's"),
    "ur16e as ur10e": ("ur10e", lambda p: write_yaml(p, perturbed("ur16e", 4)), r"looks like a ur16e's calibration"),
    "wrist 0.78 m off": ("ur10e", lambda p: write_yaml(p, _edit("ur10e", 3, 0, 0.78)),
                         r"not a consistent ur10e chain: its wrist_1 origin is 7\d\d\.\d mm .*tool0 at q = 0 is 7\d\d mm"),
    "a turned origin": ("ur5e", lambda p: write_yaml(p, _edit("ur5e", 4, 4, math.radians(8))),
                        r"not a consistent ur5e chain: its wrist_2 origin is .* [78]\.\d\d deg"),
    "missing joint": ("ur10e", lambda p: p.write_text(_good_text().replace("  wrist_2:", "  wrist_9:")),
                      r"unknown entries under 'kinematics': wrist_9"),
    "missing key": ("ur10e", lambda p: p.write_text(_good_text().replace("    pitch:", "    pich:", 1)),
                    r"kinematics.shoulder must have exactly x y z roll pitch yaw \(missing pitch; unknown pich\)"),
    "no joint": ("ur10e", lambda p: p.write_text(_good_text().split("  wrist_3:")[0] + "  hash: calib_1\n"),
                 r"missing joints under 'kinematics': wrist_3"),
    "non-numeric": ("ur10e", lambda p: p.write_text(_good_text().replace("    z: ", "    z: abc #", 1)),
                    r"kinematics.shoulder.z must be a number \(m or rad\), got 'abc"),
    "boolean": ("ur10e", lambda p: p.write_text(_good_text().replace("    x: ", "    x: true #", 1)),
                r"kinematics.shoulder.x must be a number .*got True"),
    "not finite": ("ur10e", lambda p: p.write_text(_good_text().replace("    y: ", "    y: .nan #", 1)),
                   r"kinematics.shoulder.y must be a finite number"),
    "empty value": ("ur10e", lambda p: p.write_text(_good_text().replace("    yaw: ", "    yaw: #", 1)),
                    r"kinematics.shoulder.yaw must be a number .*got None"),
    "no hash": ("ur10e", lambda p: p.write_text(_good_text().replace("  hash: calib_1", "")),
                r"kinematics.hash must be the calibration's hash"),
    "malformed YAML": ("ur10e", lambda p: p.write_text("kinematics:\n  shoulder: [x: 1\n"), r"not valid YAML \(.* at line \d"),
    "no kinematics block": ("ur10e", lambda p: p.write_text("shoulder:\n  x: 0\n"), r"no 'kinematics:' block"),
    "empty file": ("ur10e", lambda p: p.write_text(""), r"no 'kinematics:' block \(an empty file"),
    "a list": ("ur10e", lambda p: p.write_text("- 1\n- 2\n"), r"no 'kinematics:' block \(a list"),
    "missing file": ("ur10e", lambda p: None, r"the calibration file does not exist"),
    "a directory": ("ur10e", lambda p: p.mkdir(), r"the calibration file cannot be read \(IsADirectoryError"),
}


@pytest.mark.parametrize("case", list(REFUSED))
def test_refusals_are_one_line_naming_the_file(case, tmp_path):
    model, make, match = REFUSED[case]
    path = tmp_path / "my_robot_calibration.yaml"
    make(path)
    with pytest.raises(CalibrationError, match=match) as e:
        load_robot(model, calibration=path)
    assert "\n" not in str(e.value) and str(e.value).startswith(f"{path}: ")


def test_real_sized_deviations_pass_and_beyond_the_threshold_is_refused(tmp_path):
    """Every origin 3.5 mm and 1.1 deg off (the largest real deviations) loads for every model; one
    origin 21 mm or 5.5 deg off does not."""
    t, r = 3.5e-3 / math.sqrt(3), math.radians(1.1) / math.sqrt(3)
    for model in MODELS:
        for sign in (1, -1):
            o = nominal(model) + sign * np.array([t, t, t, r, r, r])
            load_robot(model, calibration=write_yaml(tmp_path / f"{model}{sign}.yaml", o))
    for i, k, d in ((2, 0, 0.021), (0, 3, math.radians(5.5))):
        with pytest.raises(CalibrationError, match="not a consistent ur10 chain"):
            load_robot("ur10", calibration=write_yaml(tmp_path / "far.yaml", _edit("ur10", i, k, d)))


def test_calibration_needs_a_ur_arm_and_its_whole_chain(tmp_path):
    path = write_yaml(tmp_path / "c.yaml", perturbed("ur10", 1))
    with pytest.raises(ValueError, match=r"calibration= needs a shipped UR arm as urdf .*got urdf='iiwa14'"):
        load_robot("iiwa14", calibration=path)
    with pytest.raises(ValueError, match=r"tip_link='link5' is not allowed with calibration="):
        load_robot("ur10", tip_link="link5", calibration=path)
    assert load_robot(None, root_link="base_link", tip_link="tool0", calibration=path).name == "ur10"


# --------------------------------------------------------------------------------------------
# robot.calibration= through the config
# --------------------------------------------------------------------------------------------
def test_robot_calibration_composes_and_reaches_the_robot(tmp_path):
    from ur10fd.config.build import absolute_paths, build_robot
    from ur10fd.config.compose import compose_config
    from ur10fd.config.schema import check_keys

    path = write_yaml(tmp_path / "arm.yaml", perturbed("ur10e", 8), "calib_777")
    for entry, extra in (("train", []), ("evaluate", ["checkpoint=study"]), ("monitor", ["checkpoint=study"])):
        cfg = compose_config(entry, [*extra, "robot=ur10e", f"robot.calibration={path}"])
        assert cfg.robot.calibration == str(path) and cfg.robot.urdf == "ur10e"
    check_keys(cfg)
    robot = build_robot(cfg.robot)
    assert robot.kinematics_hash == "calib_777" and robot.name == "ur10e"
    assert compose_config("train", []).robot.calibration is None and build_robot(compose_config("train", []).robot).calibration is None
    write_yaml(path, perturbed("ur10e", 9), "calib_778")  # the file changed: built again
    os.utime(path, ns=(1, 10 ** 18))
    assert build_robot(cfg.robot).kinematics_hash == "calib_778"
    rel = compose_config("train", ["robot=ur10e", f"robot.calibration={os.path.relpath(path)}"])
    absolute_paths(rel)
    assert rel.robot.calibration == str(path.resolve())


def test_robot_calibration_refusals_name_the_key(tmp_path):
    from ur10fd.config.build import build_robot
    from ur10fd.config.compose import compose_config
    from ur10fd.config.schema import check_keys

    cfg = compose_config("train", ["robot=ur10", f"robot.calibration={tmp_path / 'nope.yaml'}"])
    with pytest.raises(ValueError, match=r"^robot.calibration='.*nope.yaml' is not allowed: must be null \(the nominal "
                                         r"model\) or a readable file"):
        check_keys(cfg)
    with pytest.raises(ValueError, match=r"^robot.calibration='.*nope.yaml': the calibration file does not exist$"):
        build_robot(cfg.robot)
    cfg.robot.calibration = str(write_yaml(tmp_path / "e.yaml", nominal("ur10e")))
    with pytest.raises(ValueError, match=r"^robot.calibration='.*e.yaml': this looks like a ur10e's calibration, not a ur10's"):
        build_robot(cfg.robot)


# --------------------------------------------------------------------------------------------
# Simulated real arms (issue 24, part 5)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("spec, unit, median, p90, cap", [(TRANSLATION_DEVIATION, 1e-3, 0.2, 1.0, 3.5),
                                                          (ROTATION_DEVIATION, math.radians(1), 0.05, 0.25, 1.1)],
                         ids=["translation_mm", "rotation_deg"])
def test_drawn_deviations_have_the_real_calibrations_quantiles(spec, unit, median, p90, cap):
    """The fraction below the median (90 % point) is 0.5 (0.9) within 4 binomial standard errors of
    n draws; none beyond the cap, and the few beyond its half as many as the truncated log-normal
    of ``spec.params()`` puts there (within 4 standard errors)."""
    n = 40000
    dt, dr = draw_origin_deviations(np.random.default_rng(1), n)
    size = np.linalg.norm(dt if spec is TRANSLATION_DEVIATION else dr, axis=1) / unit
    for q, x in ((0.5, median), (0.9, p90)):
        assert abs(np.mean(size < x) - q) <= 4 * math.sqrt(q * (1 - q) / n), (q, np.mean(size < x))
    mu, sigma = spec.params()
    cdf = lambda x: 0.5 * math.erfc(-(math.log(x) - mu) / (sigma * math.sqrt(2)))  # noqa: E731
    tail = (cdf(spec.cap) - cdf(spec.cap / 2)) / cdf(spec.cap)
    assert 0 < tail < 0.05  # "a few up to the cap"
    assert size.max() <= cap and abs(np.mean(size > cap / 2) - tail) <= 4 * math.sqrt(tail * (1 - tail) / n)


def test_a_drawn_true_arm_is_a_calibration_of_its_model(tmp_path):
    cal = draw_true_arm("ur10e", seed=4)
    assert np.array_equal(cal.origins, draw_true_arm("ur10e", seed=4).origins)
    assert not np.array_equal(cal.origins, draw_true_arm("ur10e", seed=5).origins)
    assert cal.hash == content_hash(cal.origins) and cal.hash.startswith("calib_")
    # its deviations, measured here: translation and rotation of every origin within the caps
    for row, nom in zip(cal.origins, nominal("ur10e")):
        A, B = origin(*row), origin(*nom)
        assert np.linalg.norm(A[:3, 3] - B[:3, 3]) <= 3.5e-3
        assert np.linalg.norm(A[:3, :3] - B[:3, :3]) <= 2 * math.sqrt(2) * math.sin(math.radians(1.1) / 2) + 1e-15
    path = cal.write(tmp_path / "true_arm.yaml")
    back = read_calibration(path)
    assert np.array_equal(back.origins, cal.origins) and back.hash == cal.hash  # the YAML round-trips exactly
    q = random_q(100, seed=2)
    for robot in (load_robot("ur10e", calibration=path), load_robot("ur10e", calibration=cal)):
        assert errors(robot.fk(torch.tensor(q)).numpy(), product(cal.origins, q))[0] <= tolerance(cal.origins)
    assert np.array_equal(draw_true_arm("ur10", seed=1, scale=0).origins[:, :3], nominal("ur10")[:, :3])
    for bad in ({"scale": -1}, {"scale": math.nan}, {"seed": -1}, {"seed": 1.5}):
        with pytest.raises(ValueError, match="is not allowed"):
            draw_true_arm("ur10", **bad)


def test_every_model_draws_arms_it_accepts():
    for model in MODELS:
        for seed in range(5):
            load_robot(model, calibration=draw_true_arm(model, seed))
