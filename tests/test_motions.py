"""The motion kinds ``random``, ``waypoints`` and ``file`` (ur10fd.sim.motions): limits, speeds,
smoothness, seeds, dof, exact waypoints, recorded files, one-line refusals."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
import torch

from ur10fd.config.components import build
from ur10fd.sim.motions import Random, Waypoints
from ur10fd.sim.recorded import File
from ur10fd.sim.robot import load_robot
from ur10fd.sim.trajectory import SEED_END_DEG, SEED_START_DEG, make_trajectory

F64 = torch.float64
HZ = 1000.0
STUDY_CSV = Path(__file__).resolve().parent / "data" / "motions" / "study_path.csv"




def _fine(traj, hz: float = HZ):
    """(t, q, v, a) at ``hz``: q at the samples, finite-difference velocity and acceleration."""
    t = torch.arange(0.0, traj.duration_s, 1.0 / hz, dtype=F64)
    q = traj.q_rad(t)
    v = torch.diff(q, dim=0) * hz
    return t, q, v, torch.diff(v, dim=0) * hz


def _velocity_jump(traj, hz: float = HZ) -> float:
    """The largest change of the finite-difference velocity from one 1 ms step to the next, over
    the peak acceleration times the step: about 1 for a C1 motion, >> 1 at a corner."""
    _, _, v, a = _fine(traj, hz)
    jumps = torch.diff(v, dim=0).abs().amax()
    typical = torch.quantile(a.abs().amax(dim=1), 0.99) / hz
    return float(jumps / typical)


# ---- random ------------------------------------------------------------------------------------
@pytest.mark.parametrize("arm, range_deg", [("ur10", 400.0), ("ur10", 180.0), ("iiwa14", 180.0)])
def test_random_stays_inside_the_position_limits(arm, range_deg):
    robot = load_robot(arm)
    m = Random(seed=7, n_waypoints=20, range_deg=range_deg, robot=robot)
    _, q, _, _ = _fine(m)
    lo = robot.lower_rad.clamp(min=-math.radians(range_deg))
    hi = robot.upper_rad.clamp(max=math.radians(range_deg))
    assert bool((q >= lo).all() and (q <= hi).all())
    assert bool((q.amax(0) - q.amin(0) > 0.5 * (hi - lo)).all())  # and it uses the room it has


@pytest.mark.parametrize("fraction", [0.5, 0.25, 1.0])
def test_random_keeps_within_the_speed_fraction(ur10, fraction):
    # short random durations: most segments are as fast as the fraction allows, so the bound is reached
    m = Random(seed=3, n_waypoints=12, speed_fraction=fraction, min_segment_s=0.01, max_segment_s=0.02, robot=ur10)
    _, _, v, _ = _fine(m)
    ratio = v.abs().amax(0) / (fraction * ur10.velocity_rad_s)
    assert float(ratio.max()) <= 1.0 + 1e-6
    assert float(ratio.max()) > 0.999  # the bound is the one the durations were made for


def test_random_default_segments_are_slower_than_the_fraction(ur10):
    m = Random(seed=1, robot=ur10)
    _, _, v, _ = _fine(m)
    assert float((v.abs().amax(0) / (0.5 * ur10.velocity_rad_s)).max()) <= 1.0 + 1e-6
    assert 0.5 <= float((m.knots_s[1:] - m.knots_s[:-1]).min())  # each segment at least min_segment_s


def test_random_is_c2_smooth_at_its_waypoints(ur10):
    m = Random(seed=5, n_waypoints=8, robot=ur10)
    h = 1.0 / HZ
    inner = m.knots_s[1:-1]
    q0, qp, qm = m.q_rad(inner), m.q_rad(inner + h), m.q_rad(inner - h)
    assert torch.equal(q0, m.waypoints_rad[1:-1])  # it passes through each waypoint at its time
    _, _, v, a = _fine(m)
    peak_v, peak_a = v.abs().max(), a.abs().max()
    assert float(((qp - qm) / (2 * h)).abs().max()) < 1e-4 * float(peak_v)  # at rest at the waypoints
    assert float(((qp - 2 * q0 + qm) / h ** 2).abs().max()) < 1e-2 * float(peak_a)  # no acceleration there
    assert _velocity_jump(m) < 1.5  # velocity continuous everywhere


def test_the_smoothness_check_can_fail(ur10, tmp_path):
    m = Random(seed=5, n_waypoints=8, robot=ur10)
    t, q = m.knots_s.numpy(), m.waypoints_rad.numpy()
    np.savez(tmp_path / "corners.npz", t_s=t, q_rad=q)
    corners = File(str(tmp_path / "corners.npz"))  # the same waypoints joined by straight lines
    assert _velocity_jump(corners) > 100


def test_random_differs_by_seed_and_repeats_with_it(ur10):
    t = torch.linspace(0, 5, 501, dtype=F64)
    a, b, a2 = Random(seed=1, robot=ur10), Random(seed=2, robot=ur10), Random(seed=1, robot=ur10)
    assert torch.equal(a.q_rad(t), a2.q_rad(t)) and torch.equal(a.knots_s, a2.knots_s)
    assert not torch.allclose(a.waypoints_rad, b.waypoints_rad)
    assert float((a.q_rad(t) - b.q_rad(t)).abs().max()) > 0.1


def test_resample_draws_the_next_motion_of_the_family(ur10):
    fam = Random(seed=0, duration_s=6.0, speed_fraction=0.3, robot=ur10)
    nxt = fam.resample(11)
    ref = Random(seed=11, duration_s=6.0, speed_fraction=0.3, robot=ur10)
    assert torch.equal(nxt.knots_s, ref.knots_s) and torch.equal(nxt.waypoints_rad, ref.waypoints_rad)
    assert nxt.duration_s == fam.duration_s == 6.0 and fam.seed == 0  # the family's motion is untouched
    assert torch.equal(fam.waypoints_rad, Random(seed=0, duration_s=6.0, speed_fraction=0.3, robot=ur10).waypoints_rad)


def test_random_follows_the_dof_of_a_7_dof_arm(iiwa):
    m = Random(seed=0, robot=iiwa)
    assert m.dof == 7 and m.q_rad(torch.zeros(3, 4, dtype=F64)).shape == (3, 4, 7)
    t, q = m.sample(100)
    assert q.shape == (len(t), 7) and q.dtype == F64
    assert bool((q >= iiwa.lower_rad).all() and (q <= iiwa.upper_rad).all())


def test_random_duration_mode(ur10):
    m = Random(seed=4, duration_s=7.5, robot=ur10)
    assert m.duration_s == 7.5 and float(m.knots_s[-1]) >= 7.5 > float(m.knots_s[-2])
    t, q = m.sample(200)
    assert q.shape == (1500, 6) and t[-1] == 7.5


def test_random_without_a_robot():
    m = Random(seed=0, dof=2, speed_limit_deg_s=[90.0, 45.0], range_deg=30.0)
    _, q, v, _ = _fine(m)
    assert m.dof == 2 and float(q.abs().max()) <= math.radians(30.0)
    assert bool((v.abs().amax(0) <= 0.5 * torch.deg2rad(torch.tensor([90.0, 45.0], dtype=F64)) * (1 + 1e-6)).all())
    m = make_trajectory("random", lower_deg=[-10, 0, 5], upper_deg=[10, 20, 5], speed_limit_deg_s=[60, 60, 60])
    _, q, _, _ = _fine(m)
    assert m.dof == 3 and float((q[:, 2] - math.radians(5)).abs().max()) < 1e-15  # a locked joint stays put
    with pytest.raises(ValueError, match=r"^dof must be given for a random motion without a robot"):
        Random()
    with pytest.raises(ValueError, match=r"^speed_limit_deg_s must be given"):
        Random(dof=2)


def test_random_and_waypoints_through_the_config(ur10, iiwa):
    from ur10fd.config.build import build_scenario
    from ur10fd.config.compose import compose_config

    sc = build_scenario(compose_config("train", ["trajectory=random", "trajectory.seed=3"]))
    assert isinstance(sc.trajectory, Random) and sc.trajectory.dof == 6 and sc.trajectory.seed == 3
    assert torch.equal(sc.trajectory.speed_limit_rad_s, ur10.velocity_rad_s)
    sc = build_scenario(compose_config("train", ["robot=iiwa14", "trajectory=random"]))
    assert sc.trajectory.dof == 7
    sc = build_scenario(compose_config("train", ["trajectory=waypoints", "trajectory.waypoints_deg=[[0,0,0,0,0,0],[10,20,30,40,50,60]]",
                                                 "trajectory.times_s=[0,3]"]))
    assert sc.trajectory.duration_s == 3.0
    with pytest.raises(ValueError, match=r"^trajectory\.speed_fraction must be in \(0, 1\], got 2"):
        build("trajectory", {"name": "random", "speed_fraction": 2.0}, robot=ur10)


# ---- waypoints ---------------------------------------------------------------------------------
W_DEG = [[0, -90, 90, 0, 0, 0], [30, -120, 130, -30, 40, 30], [10, -60, 45, 20, -30, 90], [10, -60, 45, 20, -30, 90]]


def test_waypoints_pass_through_their_points_at_their_times(ur10):
    times = [0.0, 1.5, 4.0, 5.0]  # the last segment holds the pose
    m = Waypoints(W_DEG, times_s=times, robot=ur10)
    q = m.q_rad(torch.tensor(times, dtype=F64))
    assert torch.allclose(q, torch.deg2rad(torch.tensor(W_DEG, dtype=F64)), rtol=0, atol=1e-15)
    assert m.duration_s == 5.0 and m.dof == 6
    _, qs, v, _ = _fine(m)
    for k, tk in enumerate(times[1:-1], 1):  # at rest at each inner waypoint
        i = int(round(tk * HZ))
        assert float(v[i - 1: i + 1].abs().max()) < 1e-4
    w = torch.deg2rad(torch.tensor(W_DEG, dtype=F64))  # between waypoints, never beyond them
    seg = qs[: int(1.5 * HZ)]
    assert bool((seg >= torch.minimum(w[0], w[1]) - 1e-15).all() and (seg <= torch.maximum(w[0], w[1]) + 1e-15).all())
    assert float(m.q_rad(torch.tensor([4.6], dtype=F64)).sub(w[3]).abs().max()) == 0.0  # held


def test_waypoints_timed_by_the_speed_fraction(ur10):
    m = Waypoints(W_DEG[:3], speed_fraction=0.4, robot=ur10)
    _, _, v, _ = _fine(m)
    ratio = v.abs().amax(0) / (0.4 * ur10.velocity_rad_s)
    assert 0.999 < float(ratio.max()) <= 1.0 + 1e-6
    default = make_trajectory("waypoints", robot=ur10)  # the study's path there and back
    assert torch.allclose(default.q_rad(torch.tensor([0.0, default.duration_s], dtype=F64)),
                          torch.deg2rad(torch.tensor([SEED_START_DEG] * 2, dtype=F64)))
    assert torch.allclose(default.q_rad(default.knots_s[1:2])[0], torch.deg2rad(torch.tensor(SEED_END_DEG, dtype=F64)))


def test_waypoints_are_checked_against_the_robot(ur10, iiwa):
    with pytest.raises(ValueError, match=r"^waypoints_deg puts joint 2 \(shoulder_lift_joint\) at 400 deg in waypoint 1"):
        Waypoints([[0] * 6, [0, 400, 0, 0, 0, 0]], robot=ur10)
    with pytest.raises(ValueError, match=r"^times_s gives joint 1 \(shoulder_pan_joint\) a peak speed of 375 deg/s"):
        Waypoints([[0] * 6, [100, 0, 0, 0, 0, 0]], times_s=[0, 0.5], robot=ur10)
    with pytest.raises(ValueError, match=r"^waypoints_deg has 6 joint angles per waypoint but robot 'iiwa14' has 7"):
        Waypoints(W_DEG, robot=iiwa)
    assert Waypoints([[0] * 6, [100, 0, 0, 0, 0, 0]], times_s=[0, 0.5]).duration_s == 0.5  # no robot: no limits
    with pytest.raises(ValueError, match=r"^speed_limit_deg_s must be given .* or times_s"):
        Waypoints(W_DEG)


# ---- file --------------------------------------------------------------------------------------
def _recording(n=40, dof=3, t0=2.0, seed=0):
    g = np.random.default_rng(seed)
    t = t0 + np.cumsum(g.uniform(0.005, 0.02, n))
    q = np.cumsum(g.normal(0, 0.01, (n, dof)), axis=0)
    return t, q


def _write_csv(path, t, q, names, unit_scale=1.0):
    lines = ["t_s," + ",".join(names)] + [",".join(repr(float(x)) for x in (ti, *(qi * unit_scale))) for ti, qi in zip(t, q)]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


@pytest.mark.parametrize("interp", ["linear", "cubic"])
def test_file_csv_round_trip(tmp_path, interp):
    t, q = _recording()
    m = File(_write_csv(tmp_path / "rec.csv", t, q, ["q_0", "q_1", "q_2"]), interp=interp)
    assert m.dof == 3 and m.duration_s == t[-1] - t[0] and m.t0_s == t[0]
    assert torch.equal(m.q_rad(torch.as_tensor(t - t[0])), torch.as_tensor(q))
    mid = torch.as_tensor((t[:-1] + t[1:]) / 2 - t[0])
    if interp == "linear":
        assert torch.allclose(m.q_rad(mid), torch.as_tensor((q[:-1] + q[1:]) / 2), rtol=0, atol=1e-15)
    deg = File(_write_csv(tmp_path / "deg.csv", t, q, ["q_0", "q_1", "q_2"], 180 / math.pi), unit="deg", interp=interp)
    assert torch.allclose(deg.q_rad(torch.as_tensor(t - t[0])), torch.as_tensor(q), rtol=0, atol=1e-15)


def test_file_npz_round_trip_and_cubic(tmp_path):
    t = np.linspace(10.0, 12.0, 41)
    q = np.stack([np.sin(3 * t), np.cos(2 * t)], axis=1)
    np.savez(tmp_path / "rec.npz", t_s=t, q_rad=q)
    lin, cub = File(str(tmp_path / "rec.npz")), File(str(tmp_path / "rec.npz"), interp="cubic")
    for m in (lin, cub):
        assert m.dof == 2 and torch.equal(m.q_rad(torch.as_tensor(t - t[0])), torch.as_tensor(q))
    tm = np.linspace(10.0, 12.0, 1001)
    truth = torch.as_tensor(np.stack([np.sin(3 * tm), np.cos(2 * tm)], axis=1))
    err_lin = float((lin.q_rad(torch.as_tensor(tm - 10.0)) - truth).abs().max())
    err_cub = float((cub.q_rad(torch.as_tensor(tm - 10.0)) - truth).abs().max())
    assert err_cub < err_lin / 5


def test_file_reorders_columns_by_joint_name(ur10, tmp_path):
    m = File(str(STUDY_CSV), robot=ur10)  # the study's path, joints in reverse order, from t = 100 s
    assert m.t0_s == 100.0 and m.dof == 6
    ref = make_trajectory("linear")
    assert torch.allclose(m.q_rad(m.t_s), ref.q_rad(m.t_s), rtol=0, atol=1e-12)
    t, q = _recording(dof=6)
    shuffled = [2, 0, 5, 1, 4, 3]
    path = _write_csv(tmp_path / "q.csv", t, q[:, shuffled], [f"q_{j}" for j in shuffled])
    assert torch.equal(File(path, robot=ur10).q_rad(torch.as_tensor(t - t[0])), torch.as_tensor(q))
    np.savez(tmp_path / "named.npz", t_s=t, q_rad=q[:, shuffled], joint_names=np.array([ur10.joint_names[j] for j in shuffled]))
    assert torch.equal(File(str(tmp_path / "named.npz"), robot=ur10).q_rad(torch.as_tensor(t - t[0])), torch.as_tensor(q))


def test_file_through_the_config():
    from ur10fd.config.build import build_scenario
    from ur10fd.config.compose import compose_config

    sc = build_scenario(compose_config("train", ["trajectory=file", f"trajectory.path={STUDY_CSV}"]))
    assert isinstance(sc.trajectory, File) and sc.trajectory.duration_s == pytest.approx(5.0, abs=1e-12)
    with pytest.raises(ValueError, match=r"^trajectory\.path must be given"):
        build_scenario(compose_config("train", ["trajectory=file"]))


HEAD = "t_s,q_0,q_1\n"
BAD_CSV = [
    ("time,q_0,q_1\n0,0,0\n1,0,0\n", r"line 1: the header has no t_s column"),
    (HEAD + "0,0,0\n0.1,abc,0\n", r"line 3, column 2 \(q_0\): 'abc' is not a number"),
    (HEAD + "0,0,0\n0.1,0,nan\n", r"line 3, column 3 \(q_1\): nan is not finite"),
    (HEAD + "0,0,0\n0.2,0,0\n0.2,0,0\n", r"line 4: t_s=0.2 does not increase after 0.2"),
    (HEAD + "0,0,0\n0.1,0\n", r"line 3: 2 fields, the header has 3"),
    (HEAD + "0,0,0\n", r"needs a header line and at least 2 samples, has 1"),
    ("t_s,q_0,q_0\n0,0,0\n1,0,0\n", r"line 1: the header names column 'q_0' twice"),
]


@pytest.mark.parametrize("text, message", BAD_CSV, ids=[m.split(":")[0][:30] for _, m in BAD_CSV])
def test_bad_csv_files_are_refused_in_one_line(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf"^path '{re.escape(str(path))}'.*{message}") as exc:
        File(str(path))
    assert "\n" not in str(exc.value)


def test_bad_recordings_for_a_robot_and_bad_npz_are_refused_in_one_line(ur10, tmp_path):
    cases = []
    p = tmp_path / "names.csv"
    p.write_text("t_s,shoulder_pan_joint,foo,elbow_joint,wrist_1_joint,wrist_2_joint,wrist_3_joint\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n")
    cases.append((p, "", r"line 1: unknown column 'foo'; expected t_s and one column per joint of robot 'ur10'"))
    p = tmp_path / "limits.csv"
    p.write_text("t_s," + ",".join(f"q_{j}" for j in range(6)) + "\n0,0,0,0,0,0,0\n1,0,0,7,0,0,0\n")
    cases.append((p, "", r"line 3, column 4 \(q_2\): 401.07 deg is outside the limits of joint 3 \(elbow_joint\)"))
    np.savez(tmp_path / "nokey.npz", t=np.arange(3.0), q_rad=np.zeros((3, 6)))
    cases.append((tmp_path / "nokey.npz", "", r"holds no 't_s' array \(it holds: q_rad, t\)"))
    np.savez(tmp_path / "nan.npz", t_s=np.arange(3.0), q_rad=np.array([[0.0] * 6, [0.0] * 5 + [np.nan], [0.0] * 6]))
    cases.append((tmp_path / "nan.npz", "", r"q_rad\[1, 5\] is nan; every value must be finite"))
    np.savez(tmp_path / "back.npz", t_s=np.array([0.0, 1.0, 0.5]), q_rad=np.zeros((3, 6)))
    cases.append((tmp_path / "back.npz", "", r"row 2: t_s=0.5 does not increase after 1.0"))
    np.savez(tmp_path / "dof.npz", t_s=np.arange(3.0), q_rad=np.zeros((3, 5)))
    cases.append((tmp_path / "dof.npz", "", r"q_rad has 5 columns but robot 'ur10' has 6 joints"))
    (tmp_path / "zip.npz").write_bytes(b"PK\x03\x04 not really a zip")
    cases.append((tmp_path / "zip.npz", "", r"not a readable NPZ file"))
    (tmp_path / "bin.csv").write_bytes(b"t_s,q_0\n\xff\xfe\x00\n")
    cases.append((tmp_path / "bin.csv", "", r"not a UTF-8 text CSV or an NPZ file"))
    for path, _, message in cases:
        with pytest.raises(ValueError, match=rf"^path '{re.escape(str(path))}'.*{message}") as exc:
            File(str(path), robot=ur10)
        assert "\n" not in str(exc.value), path


# ---- one-line refusals of bad parameters -------------------------------------------------------
BAD = [
    ("random", {"speed_fraction": 0.0}, r"^speed_fraction must be in \(0, 1\], got 0.0$"),
    ("random", {"speed_fraction": 1.5}, r"^speed_fraction must be in \(0, 1\], got 1.5$"),
    ("random", {"n_waypoints": 1}, r"^n_waypoints must be an integer in \[2, \d+\], got 1$"),
    ("random", {"n_waypoints": 2.5}, r"^n_waypoints must be an integer"),
    ("random", {"seed": -1}, r"^seed must be an integer in \[0, \d+\], got -1$"),
    ("random", {"seed": True}, r"^seed must be an integer"),
    ("random", {"duration_s": -1}, r"^duration_s must be > 0, got -1$"),
    ("random", {"duration_s": 1e300}, r"^duration_s must be at most"),
    ("random", {"n_waypoints": 3, "duration_s": 4.0}, r"^n_waypoints and duration_s are both given"),
    ("random", {"min_segment_s": 0}, r"^min_segment_s must be > 0, got 0$"),
    ("random", {"min_segment_s": 2.0, "max_segment_s": 1.0}, r"^max_segment_s must be >= min_segment_s"),
    ("random", {"range_deg": math.inf}, r"^range_deg must be finite"),
    ("random", {"lower_deg": [0, 0]}, r"^lower_deg must have one value per joint \(6\), got 2$"),
    ("random", {"lower_deg": [10] * 6, "upper_deg": [0] * 6}, r"^lower_deg must not exceed upper_deg: joint 1"),
    ("random", {"lower_deg": [190] * 6}, r"^range_deg 180 leaves joint 1 \(shoulder_pan_joint\) no room"),
    ("random", {"speed_limit_deg_s": [0, 1, 1, 1, 1, 1]}, r"^speed_limit_deg_s must be > 0, got 0 \(at \[0\]\)$"),
    ("random", {"dof": 7}, r"^dof must match robot 'ur10' \(6 joints\), got 7$"),
    ("waypoints", {"waypoints_deg": [[0] * 6]}, r"^waypoints_deg must hold at least 2 waypoints, got 1$"),
    ("waypoints", {"waypoints_deg": [0] * 6}, r"^waypoints_deg must be a list of waypoints"),
    ("waypoints", {"waypoints_deg": [[0] * 6, [0] * 5]}, r"^waypoints_deg must give every waypoint the same"),
    ("waypoints", {"waypoints_deg": [[0] * 6, [0, "x", 0, 0, 0, 0]]}, r"^waypoints_deg must be a number, got 'x' \(in waypoint 1\)$"),
    ("waypoints", {"waypoints_deg": [[0] * 6, [0, True, 0, 0, 0, 0]]}, r"^waypoints_deg must be a number, got True"),
    ("waypoints", {"times_s": [0, 1]}, r"^times_s must give one time per waypoint \(3\), got 2$"),
    ("waypoints", {"times_s": [1, 2, 3]}, r"^times_s must start at 0"),
    ("waypoints", {"times_s": [0, 2, 2]}, r"^times_s must increase strictly: waypoint 2 at 2 s after waypoint 1 at 2 s$"),
    ("waypoints", {"speed_fraction": -0.1}, r"^speed_fraction must be in \(0, 1\]"),
    ("waypoints", {"speed_limit_deg_s": [1, 2]}, r"^speed_limit_deg_s must have one value per joint \(6\), got 2$"),
    ("waypoints", {"waypoints_deg": [[0] * 6, [0] * 6]}, r"^waypoints_deg repeats waypoint 0 as waypoint 1"),
    ("file", {}, r"^path must be given"),
    ("file", {"path": "/no/such/file.csv"}, r"^path '/no/such/file.csv' is not a file$"),
    ("file", {"path": str(STUDY_CSV), "unit": "grad"}, r"^unit must be one of rad, deg; got 'grad'$"),
    ("file", {"path": str(STUDY_CSV), "interp": "spline"}, r"^interp must be one of linear, cubic; got 'spline'$"),
]


@pytest.mark.parametrize("kind, params, message", BAD, ids=[f"{k}-{'-'.join(p) or 'none'}-{i}" for i, (k, p, _) in enumerate(BAD)])
def test_bad_parameters_are_refused_in_one_line(ur10, kind, params, message):
    with pytest.raises(ValueError, match=message) as exc:
        make_trajectory(kind, robot=ur10, **params)
    assert "\n" not in str(exc.value)
    field = message.lstrip("^").split(" ")[0]
    # the config layer names trajectory.<field> when the node holds the field, else the option
    head = rf"trajectory\.{field} " if field in params else rf"trajectory={kind}: {field} "
    with pytest.raises(ValueError, match=f"^{head}"):
        build("trajectory", {"name": kind, **params}, robot=ur10)


def test_linear_is_unchanged():
    t = torch.linspace(0, 5, 11, dtype=F64)
    q = make_trajectory("linear").q_rad(t)
    start = torch.deg2rad(torch.tensor(SEED_START_DEG, dtype=F64))
    end = torch.deg2rad(torch.tensor(SEED_END_DEG, dtype=F64))
    assert torch.equal(q, start + (end - start) * (t / 5.0)[:, None])
