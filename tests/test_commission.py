"""Commissioning (issue 24, item 3): an arm's own kinematics, a tracker's place and clock, and a
marker, estimated from one healthy run of two streams.

The runs are simulated real arms (``draw_true_arm``: joint-origin deviations of real factory
calibrations' sizes) seen by a tracker 2 m from the base through a marker 6 cm off the flange,
with 0.03 mm / 0.006 deg noise per axis, 120 Hz, its clock 37 ms ahead of the robot's, the joints
at 125 Hz (``actual_q``, 4 ms behind the commanded ones).

Tolerances are derived from the noise, not chosen. For Gaussian noise the least-squares
estimate's covariance is the Cramer-Rao bound ``C = (J^T J)^-1`` of the whitened residuals
(``J``: the identification Jacobian, here in closed form, checked against torch's autograd
below): along the SVD's direction ``v_i`` its standard error is ``1 / s_i``, i.e. the noise
``sigma`` over ``sqrt(N)`` times the per-sample sensitivity ``s_i / sqrt(N)`` (``s_i`` grows as
``sqrt(N)``). Each estimate must lie within 4.5 of its standard errors of the truth (31 numbers
a run: a 4.5-sigma miss has odds below 1e-4), the 18 identifiable kinematic directions together
within the 99.9 % point of chi-square with 18 degrees of freedom (Mahalanobis distance); the
clock's standard error is checked against an independent bound (the clock alone, from the
marker's true speeds). The truth is compared in the estimate's gauge: a real arm's shoulder
origin is indistinguishable from a moved tracker (and so on: 18 of the 36 origin parameters),
so the true arm is re-expressed with those directions at the prior (``in_gauge``: an exact
equivalent, the same tracker poses everywhere to 1e-9 mm)."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from real_arms import LAG_S, MARKER, NOISE_DEG, NOISE_MM, OFFSET_S, TRACKER_IN_BASE, reading_keys, simulate

from ur10fd.io.commissioning import CommissioningFileError, commission, load_commissioning
from ur10fd.learn.commissioning import (
    ArmModel,
    JointInterpolator,
    Problem,
    _Batch,
    cayley,
    in_gauge,
    kinematic_parameters,
)
from ur10fd.sim.calibration import draw_true_arm, nominal_origins, origin_transforms
from ur10fd.sim.robot import load_robot
from ur10fd.sim.rotations import pose_vector_to_matrix

REPO = Path(__file__).resolve().parent.parent
Z_MAX = 4.5
CHI2_18_999 = 42.31  # chi-square, 18 degrees of freedom: 99.9 % point


def _simulate(d: Path, seed: int, duration_s: float, moving=range(6), rate_hz=120.0, offset_s=OFFSET_S):
    """A true arm (seed), a random motion of ``duration_s`` moving the joints ``moving`` (the others
    held), the two files (:func:`real_arms.simulate`); returns (true calibration, SimulatedStreams,
    trajectory, recording keys)."""
    cal = draw_true_arm("ur10", seed=seed)
    sim, traj = simulate(d, load_robot("ur10", calibration=cal), seed, duration_s, moving, rate_hz, offset_s)
    return cal, sim, traj, reading_keys(sim)


@pytest.fixture(scope="module")
def healthy(tmp_path_factory):
    """A 45 s run of a real UR10, commissioned from the nominal model."""
    torch.set_num_threads(1)
    d = tmp_path_factory.mktemp("commission")
    cal, sim, traj, rec = _simulate(d, seed=7, duration_s=45.0)
    run = commission(sim.joints_path, sim.tracker_path, "ur10", recording=rec)
    return {"dir": d, "cal": cal, "sim": sim, "traj": traj, "rec": rec, "run": run}


def _pose(v):
    return pose_vector_to_matrix(torch.tensor(v, dtype=torch.float64)).numpy()


def _difference(A, B):
    """``A^-1 B`` as [x y z mm, rx ry rz deg] (small)."""
    D = np.linalg.inv(A) @ B
    w = np.array([D[2, 1] - D[1, 2], D[0, 2] - D[2, 0], D[1, 0] - D[0, 1]]) / 2
    return np.concatenate((D[:3, 3] * 1e3, np.degrees(np.arcsin(w))))


# ---- the model's pieces ------------------------------------------------------------------------------------------
def test_the_closed_form_jacobian_is_autograds():
    """The identification Jacobian (registration, marker, clock through the joints' Hermite, every
    origin; a chain tip; nonzero parameters) equals torch's forward-mode autograd of the residuals."""
    g = torch.Generator().manual_seed(0)

    def rot(*w):
        return cayley(torch.tensor(w, dtype=torch.float64)).numpy()

    B, M, tip = np.eye(4), np.eye(4), np.eye(4)
    B[:3, :3], B[:3, 3] = rot(0.3, -0.2, 2.0), [1.6, -0.9, 0.3]
    M[:3, :3], M[:3, 3] = rot(0.1, 0.5, -0.3), [0.03, -0.02, 0.05]
    tip[:3, :3], tip[:3, 3] = rot(0.2, 0.1, 0.3), [0.01, 0.02, 0.03]
    model = ArmModel(origin_transforms(draw_true_arm("ur10", seed=3).origins), tip, B, M, 0.01)
    tj = np.arange(0.0, 3.0, 0.008)
    joints = JointInterpolator(tj, np.stack([np.sin(0.7 * (k + 1) * tj + k) for k in range(6)], 1))
    n = 40
    b = _Batch(torch.linspace(0.5, 2.5, n, dtype=torch.float64), cayley(torch.randn(n, 3, generator=g, dtype=torch.float64)),
               torch.randn(n, 3, generator=g, dtype=torch.float64), joints)
    problem = Problem(model, 0.05, 0.2)
    p = torch.randn(model.n_params, generator=g, dtype=torch.float64) * 3
    b.refresh(model.tau0 + float(p[12]) * 1e-3)
    r1, J1 = problem.jacobian(p, b)
    r2, J2 = problem.jacobian_autograd(p, b)
    assert float((r1 - r2).abs().max()) < 1e-9
    assert float((J1 - J2).abs().max()) < 1e-10 * float(J2.abs().max())


@pytest.mark.parametrize("model, seed", [("ur10", None), ("ur10e", 4)])
def test_the_model_is_the_robots_own_chain(model, seed):
    """``prod_i Origin_i Rz(q_i)`` of the UR origins is ``load_robot``'s FK (nominal and calibrated)."""
    cal = draw_true_arm(model, seed=seed) if seed is not None else None
    robot = load_robot(model, calibration=cal)
    origins = cal.origins if cal is not None else nominal_origins(model)
    m = ArmModel(origin_transforms(origins), np.eye(4), np.eye(4), np.eye(4), 0.0)
    q = (torch.rand(64, 6, generator=torch.Generator().manual_seed(1), dtype=torch.float64) - 0.5) * 4 * math.pi
    R, p = m.fk(torch.zeros(m.n_params, dtype=torch.float64), q)
    T = robot.fk(q)
    assert float((R - T[:, :3, :3]).abs().max()) < 1e-12 and float((p - T[:, :3, 3]).abs().max()) < 1e-12


def test_the_joints_interpolate_to_the_cubic_bound():
    """The Hermite through 125 Hz samples of a smooth motion errs far below the linear h^2/8 q''
    (its tangents are the parabola's: error O(h^3 q''')), never across a gap, never beyond the ends."""
    t = np.arange(0.0, 4.0, 0.008)
    q = np.stack([np.sin(2.3 * t + 0.4), 0.5 * np.cos(3.1 * t)], 1)
    gap = (t > 2.0) & (t < 2.3)
    ji = JointInterpolator(t[~gap], q[~gap], np.diff(t[~gap]) > 0.05)
    tt = np.linspace(0.1, 3.9, 997)
    ok = ji.valid(tt)
    assert not ok[(tt > 2.0) & (tt < 2.3)].any() and ok[(tt < 1.9) | (tt > 2.4)].all()
    err = np.abs(ji(tt[ok]) - np.stack([np.sin(2.3 * tt[ok] + 0.4), 0.5 * np.cos(3.1 * tt[ok])], 1)).max()
    linear_bound = 0.008 ** 2 / 8 * 2.3 ** 2
    assert err < 0.02 * linear_bound, (err, linear_bound)
    assert not ji.valid(np.array([-0.01, 4.1])).any()


# ---- a healthy run -----------------------------------------------------------------------------------------------
def test_the_clock_offset_is_recovered_within_its_bound(healthy):
    """``time_offset_s`` within 4.5 standard errors of the truth (and far within 1 ms); the standard
    error at least the clock-alone Cramer-Rao bound ``1 / sqrt(sum |v|^2 / s_p^2 + |w|^2 / s_r^2)``
    (v, w the marker's true speeds at the fitted samples) and no more than twice it."""
    run, traj = healthy["run"], healthy["traj"]
    r = run.result
    err_s = r.time_offset_s - OFFSET_S
    se_s = r.stderr["time_offset_ms"] * 1e-3
    assert abs(err_s) <= Z_MAX * se_s and abs(err_s) < 1e-3
    true = load_robot("ur10", calibration=healthy["cal"])
    t0, t1 = r.run["robot_time_s"]
    n_fit = r.run["fitted"]
    t = torch.linspace(t0, r.run["held_out_from_s"], n_fit, dtype=torch.float64) - 1000.0
    h = 1e-4
    Tp, Tm = (true.fk(traj.q_rad((t + s - LAG_S).clamp(0, traj.duration_s))).numpy() @ _pose(MARKER) for s in (h, -h))
    v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h)  # m/s
    dR = np.einsum("nji,njk->nik", Tm[:, :3, :3], Tp[:, :3, :3])
    w = np.stack([dR[:, 2, 1] - dR[:, 1, 2], dR[:, 0, 2] - dR[:, 2, 0], dR[:, 1, 0] - dR[:, 0, 1]], 1) / 2 / (2 * h)
    info = (v ** 2).sum() / (NOISE_MM * 1e-3) ** 2 + (w ** 2).sum() / math.radians(NOISE_DEG) ** 2
    alone = 1 / math.sqrt(info)
    assert alone <= se_s * 1.05 and se_s <= 2 * alone, (se_s, alone)


def test_the_registration_marker_and_kinematics_are_recovered_within_their_bounds(healthy):
    """In the estimate's gauge (the true arm re-expressed with the unidentifiable directions at the
    prior: exact to 1e-9 mm), each registration and marker component within 4.5 standard errors,
    the 18 identifiable kinematic directions within chi-square(18)'s 99.9 % point."""
    r = healthy["run"].result
    g = in_gauge(r, origin_transforms(healthy["cal"].origins), _pose(TRACKER_IN_BASE), _pose(MARKER))
    assert g["rms_mm"] < 1e-9
    for key in ("registration", "marker"):
        z = _difference(getattr(r, key), g[key]) / np.array(r.stderr[key])
        assert np.abs(z).max() < Z_MAX, (key, z)
    d = r.parameters[13:] - g["kinematic_parameters"]
    C = r.covariance[13:, 13:]
    maha = float(d @ np.linalg.pinv(C, rcond=1e-10) @ d)
    assert maha < CHI2_18_999, maha
    # the bounds themselves: sub-micrometre registration, the marker's and the kinematics' a few micrometres
    assert max(r.stderr["registration"][:3]) < 0.01 and max(r.stderr["marker"][:3]) < 0.01
    # the kinematic correction (the true arm's deviations from nominal) is far larger than its error
    assert np.abs(kinematic_parameters(g["origins"], r.prior_origins)).max() > 20 * np.abs(d).max()


def test_the_unidentifiable_directions_are_reported_and_held_at_the_prior(healthy):
    """18 of the 36 origin parameters' directions cannot be seen by any run of a 6R arm (4 R + 6 =
    30 identifiable with the registration and the marker): reported, and held exactly at the
    prior (the shoulder's whole origin is the registration's; along each joint axis one
    translation and one rotation belong to the next origin, the last joint's to the marker)."""
    r = healthy["run"].result
    obs = r.observability
    assert (obs["parameters"], obs["identifiable"], obs["kinematic_identifiable"], obs["unidentifiable"]) == (49, 31, 18, 18)
    assert obs["condition_number"] < 100 and len(obs["unidentifiable_directions"]) == 18
    share = np.asarray(obs["identifiable_share"])
    assert (share[0] < 1e-12).all()  # the shoulder: all six held
    assert share[5, 1] < 1e-12 and share[5, 5] < 1e-12  # wrist_3 dy (its joint axis) and rz: the marker's
    held = share.reshape(-1) < 1e-12
    assert np.all(r.parameters[13:][held] == 0.0) and held.sum() == 10  # the shoulder 6, upper_arm dz ry, wrist_3 dy rz
    assert np.array_equal(healthy["run"].calibration.origins[0], nominal_origins("ur10")[0])  # digit for digit
    assert abs(sum(share.reshape(-1)) - 18) < 1e-9  # the identifiable span has dimension 18


def test_the_residuals_reach_the_tracker_noise(healthy):
    """After commissioning the position residual's RMS is the tracker noise (sqrt(3) sigma for a 3-D
    distance) in-sample and on the held-out tail, the orientation's likewise, each within 4 of the
    RMS's own relative spread 1 / sqrt(6 N) (an RMS of 3 N Gaussian values; the fit's 31
    parameters shrink the in-sample one by a negligible 31 / (6 N)); before (the nominal arm, its
    registration, marker and clock fitted) several times larger; the noise estimated per axis
    within 3 % of the truth."""
    r = healthy["run"].result
    after, before = r.residuals["after"], r.residuals["before"]
    pos, rot = math.sqrt(3) * NOISE_MM, math.sqrt(3) * NOISE_DEG
    for part in ("in_sample", "held_out"):
        tol = 4 / math.sqrt(6 * after[part]["samples"])
        assert abs(after[part]["position_mm"] / pos - 1) < tol, (part, after, tol)
        assert abs(after[part]["orientation_deg"] / rot - 1) < tol, (part, after, tol)
        assert before[part]["position_mm"] > 5 * after[part]["position_mm"]
    assert after["held_out"]["position_mm"] <= 1.5 * pos  # the goal: <= 1.5 x the tracker's noise
    assert abs(r.noise["position_mm"] / NOISE_MM - 1) < 0.03 and abs(r.noise["orientation_deg"] / NOISE_DEG - 1) < 0.03


def test_the_file_round_trips_and_loads_as_the_arms_calibration(healthy, tmp_path):
    """commissioning.yaml holds every estimate exactly (repr floats); ``load_commissioning`` gives them
    back; its kinematics block is UR's format: ``load_robot(calibration=...)`` and
    ``robot.calibration=`` load the commissioned arm (FK equal to the estimate's)."""
    import yaml

    run = healthy["run"]
    paths = run.write(tmp_path)
    assert all(p.is_file() for p in paths.values())
    f = load_commissioning(paths["yaml"], robot="ur10")
    assert np.array_equal(f.registration, run.registration) and np.array_equal(f.marker, run.marker)
    assert f.time_offset_s == run.time_offset_s and f.prior_kinematics_hash == load_robot("ur10").kinematics_hash
    assert np.array_equal(f.calibration.origins, run.calibration.origins) and f.kinematics_hash == run.calibration.hash
    doc = yaml.safe_load(paths["yaml"].read_text())
    for key in ("registration", "marker"):
        assert {doc[key]["parent"], doc[key]["child"]} <= {"base", "tracker", "tool0", "marker"}
    assert set(doc["frames"]) >= {"base", "tool0", "tracker", "marker"} and set(doc["clocks"]) >= {"robot", "tracker"}
    arm = load_robot("ur10", calibration=paths["yaml"])
    assert arm.kinematics_hash == run.calibration.hash
    q = (torch.rand(32, 6, generator=torch.Generator().manual_seed(2), dtype=torch.float64) - 0.5) * 6
    assert float((arm.fk(q) - run.result.fk(q)).abs().max()) < 1e-12
    from ur10fd.config.build import build_robot

    assert build_robot({"urdf": "ur10", "calibration": str(paths["yaml"])}).kinematics_hash == run.calibration.hash
    load_commissioning(paths["yaml"], robot=arm)  # the commissioned arm itself: accepted
    text = paths["report"].read_text()
    assert "commissioning.png" in text and "held:" in text and "| after, held-out |" in text


def test_commissioning_from_the_arms_own_calibration(healthy):
    """Started from the arm's true factory calibration (robot.calibration=): the prior already fits
    to the noise, the commissioning moves the identifiable kinematics by no more than their errors
    (chi-square(18)), and the file records the calibration's hash as its start."""
    cal_path = healthy["dir"] / "true_calibration.yaml"
    healthy["cal"].write(cal_path)
    sim, rec = healthy["sim"], healthy["rec"]
    run = commission(sim.joints_path, sim.tracker_path, "ur10", calibration=cal_path, recording=rec)
    r = run.result
    pos = math.sqrt(3) * NOISE_MM
    assert r.residuals["before"]["held_out"]["position_mm"] < 1.05 * pos
    assert r.residuals["after"]["held_out"]["position_mm"] < 1.05 * pos
    d = r.parameters[13:]
    assert float(d @ np.linalg.pinv(r.covariance[13:, 13:], rcond=1e-10) @ d) < CHI2_18_999
    assert run.prior_kinematics_hash == healthy["cal"].hash and run.prior_calibration == str(cal_path)


# ---- refusals: one line saying what the run lacks ----------------------------------------------------------------
REFUSALS = [
    ("one joint moving", dict(duration_s=30, moving=[5]), {}, "does not move every joint", "only joint 6 moves"),
    ("too short", dict(duration_s=15), {}, "too short", "min_duration_s"),
    ("too little rotation", dict(duration_s=30, moving=[1, 2]), {"min_joint_range_deg": 0},
     "turns the tool too little", "min_rotation_deg"),
    ("unobservable", dict(duration_s=30, moving=[1, 2, 3, 4, 5]), {"min_joint_range_deg": 0, "min_rotation_deg": 0},
     "cannot identify the arm", "condition number"),
    ("no overlap", dict(duration_s=30, offset_s=600.0), {}, "do not overlap", "about 600"),
    ("clock beyond the window", dict(duration_s=30, offset_s=0.6), {}, "outside the search window", "time_search_s"),
]


@pytest.mark.parametrize("case, sim_kw, opts, what, hint", REFUSALS, ids=[c[0] for c in REFUSALS])
def test_a_run_that_cannot_commission_is_refused_in_one_line(tmp_path, case, sim_kw, opts, what, hint):
    torch.set_num_threads(1)
    _, sim, _, rec = _simulate(tmp_path, seed=3, rate_hz=50.0, **sim_kw)
    with pytest.raises(ValueError) as e:
        commission(sim.joints_path, sim.tracker_path, "ur10", recording=rec, out_dir=tmp_path / "out", **opts)
    msg = str(e.value)
    assert "\n" not in msg and what in msg and hint in msg, msg
    assert not (tmp_path / "out").exists()  # nothing written


def test_a_commissioning_file_of_another_arm_is_refused_in_one_line(healthy, tmp_path):
    run = healthy["run"]
    path = run.write(tmp_path)["yaml"]
    other = load_robot("ur10", calibration=draw_true_arm("ur10", seed=99))
    cases = [(lambda: load_commissioning(path, robot="ur5"), "a ur10's commissioning, not a ur5's"),
             (lambda: load_commissioning(path, robot=other), "another arm's"),
             (lambda: load_commissioning(tmp_path / "none.yaml"), "does not exist")]
    bad = tmp_path / "bad.yaml"
    bad.write_text(path.read_text().replace("format: ur10fd-commissioning-1", "format: other"))
    cases.append((lambda: load_commissioning(bad), "not a ur10fd commissioning file"))
    edited = tmp_path / "edited.yaml"
    edited.write_text(path.read_text().replace("    z: 0.1273", "    z: 0.1274"))
    cases.append((lambda: load_commissioning(edited), "is not its origins'"))
    for call, text in cases:
        with pytest.raises(CommissioningFileError) as e:
            call()
        assert "\n" not in str(e.value) and text in str(e.value), str(e.value)


def test_the_config_refuses_in_one_line(healthy):
    from ur10fd.config.commission import validate
    from ur10fd.config.compose import compose_config

    sim = healthy["sim"]
    base = [f"log={sim.joints_path}", f"recording.pose_log={sim.tracker_path}"]
    validate(compose_config("commission", base))
    for extra, text in ((["robot=iiwa14"], "a UR arm"), (["recording.base_offset=[1,0,0,0,0,0]"], "identity"),
                        (["commission.held_out_fraction=0.9"], "commission.held_out_fraction"),
                        (["commission.max_condition=1"], "commission.max_condition")):
        with pytest.raises(ValueError) as e:
            validate(compose_config("commission", base + extra))
        assert "\n" not in str(e.value) and text in str(e.value), str(e.value)
    with pytest.raises(ValueError, match="recording.pose_log is required"):
        validate(compose_config("commission", base[:1]))


def test_the_public_api():
    import importlib

    import ur10fd
    from ur10fd import commission as c1
    from ur10fd import load_commissioning as lc

    assert callable(c1) and callable(lc) and {"commission", "load_commissioning"} <= set(ur10fd.__all__)
    importlib.import_module("ur10fd.commission")  # the entry point's module: the package attribute is now it
    from ur10fd import commission as c2

    assert callable(c2)


def test_the_entry_point_end_to_end(healthy, tmp_path):
    """``python -m ur10fd.commission log=... recording.pose_log=... robot=ur10``: the closing line,
    commissioning.yaml / .md / .png and summary.json in the run folder."""
    import json

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "ur10fd.commission", f"log={healthy['sim'].joints_path}",
           *[o for o in healthy["sim"].overrides()[1:] if not o.split("=")[0].endswith(("_offset", "offset_s"))],
           "robot=ur10", f"hydra.run.dir={out}"]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0, r.stderr
    last = r.stdout.strip().splitlines()[-1]
    assert last.startswith("ur10fd.commission: ur10 commissioned from") and "time_offset_s 0.03" in last, last
    for name in ("commissioning.yaml", "commissioning.md", "commissioning.png", "summary.json"):
        assert (out / name).is_file(), name
    s = json.loads((out / "summary.json").read_text())
    assert abs(s["time_offset_s"] - OFFSET_S) < 1e-3 and s["identifiable"] == 31
    f = load_commissioning(out / "commissioning.yaml", robot="ur10")
    assert np.allclose(f.registration, healthy["run"].registration, atol=1e-9)
