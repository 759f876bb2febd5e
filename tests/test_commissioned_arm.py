"""Issue 24, part 4: everything downstream takes ``commissioning=FILE``. A real UR10 (a simulated
one: ``draw_true_arm``, deviations of real factory calibrations' sizes) is commissioned from a
healthy minute with a tracker; then the shipped ``workspace`` model, trained on the nominal UR10
and not retrained, monitors that arm through the tracker, its frame and its clock, as well as it
monitors the exact nominal arm seen by the same tracker with the same noise (the issue's
criterion: within 2 points), while the nominal model of the arm calls nearly every healthy sample
faulty (its mm-size deviations are the size of the faults the model finds)."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from real_arms import overrides, reading_keys, simulate
from ur10fd.config.compose import compose_config
from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.io.commissioning import commission, load_commissioning
from ur10fd.io.robot_log import read_log
from ur10fd.jobs.monitoring import run_monitor
from ur10fd.sim.calibration import draw_true_arm
from ur10fd.sim.robot import load_robot

#: the issue's criterion: a commissioned arm's accuracy within this of the exact nominal arm's
WITHIN = 0.02
RUNS = (("healthy", 0, 0.0), ("j2_0.5deg", 2, 0.5), ("j3_0.1deg", 3, 0.1))


def _monitor(out: Path, ov: list, joint: int) -> dict:
    ov = ["checkpoint=workspace", "scopes=false", f"joint={joint}", "recording.labelled=true", "onset_s=0", *ov]
    return run_monitor(compose_config("monitor", ov), out, ov)


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    """A true arm commissioned from 60 s; three 8 s runs (healthy, 0.5 deg on joint 2, 0.1 deg on
    joint 3) monitored three ways: the true arm through its commissioning, the true arm with the
    nominal model (the tracker's true registration, marker and clock given), and the exact nominal
    arm with the true registration (the reference)."""
    torch.set_num_threads(1)
    d = tmp_path_factory.mktemp("commissioned")
    true = load_robot("ur10", calibration=draw_true_arm("ur10", seed=7))
    sim, _ = simulate(d / "commissioning", true, seed=11, duration_s=60.0)
    run = commission(sim.joints_path, sim.tracker_path, "ur10", recording=reading_keys(sim), out_dir=d / "c")
    path = d / "c" / "commissioning.yaml"
    out = {"dir": d, "path": path, "run": run, "true": true, "runs": {}}
    nominal = load_robot("ur10")
    for name, joint, deg in RUNS:
        s_true, _ = simulate(d / name / "true", true, seed=21, duration_s=8.0, joint=joint, fault_deg=deg)
        s_nom, _ = simulate(d / name / "nominal", nominal, seed=21, duration_s=8.0, joint=joint, fault_deg=deg)
        out["runs"][name] = {
            "sim": s_true,
            "commissioned": _monitor(d / name / "m_commissioned", overrides(s_true, path), joint),
            "nominal_model": _monitor(d / name / "m_nominal_model", overrides(s_true), joint),
            "reference": _monitor(d / name / "m_reference", overrides(s_nom), joint),
        }
    return out


@pytest.mark.parametrize("name", [r[0] for r in RUNS])
def test_the_commissioned_arm_is_diagnosed_as_the_nominal_arm_is(arm, name):
    r = arm["runs"][name]
    ref, got = r["reference"]["accuracy_predicted"], r["commissioned"]["accuracy_predicted"]
    assert got >= ref - WITHIN, (name, got, ref)
    assert r["commissioned"]["finding"]["faulty_joints"] == r["reference"]["finding"]["faulty_joints"]


def test_the_nominal_model_of_a_real_arm_cries_wolf(arm):
    """Without the commissioning the same healthy run is mostly 'faulty': the gap the commissioning closes."""
    r = arm["runs"]["healthy"]
    assert r["nominal_model"]["accuracy_predicted"] < r["reference"]["accuracy_predicted"] - 0.5
    assert r["commissioned"]["finding"]["decided"] == "no_fault" != r["nominal_model"]["finding"]["decided"]


def test_the_trace_is_at_the_trackers_samples_on_the_robots_clock(arm):
    """trace.csv has one row per tracker sample kept; summary.json names the arm and the
    commissioning, and the streams' clock offset is the commissioning's."""
    r = arm["runs"]["healthy"]
    s = r["commissioned"]
    cf = load_commissioning(arm["path"])
    assert s["arm"] == {"robot": "ur10", "kinematics_hash": cf.kinematics_hash, "calibration": str(arm["path"]),
                        "commissioning": str(arm["path"])}
    assert s["streams"]["time_offset_s"] == cf.time_offset_s
    rows = (arm["dir"] / "healthy" / "m_commissioned" / "trace.csv").read_text().strip().splitlines()
    assert len(rows) - 1 == s["n_samples"] == s["streams"]["kept"]
    # the samples kept: exactly the tracker's stamps whose robot time (stamp - time_offset_s) the joints span
    stamps = np.loadtxt(r["sim"].tracker_path, delimiter=",", skiprows=1, usecols=0)
    t_joints = np.loadtxt(r["sim"].joints_path, delimiter=",", skiprows=1, usecols=0)
    t_robot = stamps - cf.time_offset_s
    inside = (t_robot >= t_joints[0]) & (t_robot <= t_joints[-1])
    assert int(inside.sum()) == s["n_samples"] and s["streams"]["dropped_before"] == int((t_robot < t_joints[0]).sum())
    t_trace = np.array([float(ln.split(",")[0]) for ln in rows[1:]])
    assert np.allclose(t_trace, t_robot[inside] - t_robot[inside][0], atol=1e-6)  # from the first sample kept, robot clock


def test_diagnose_serves_the_commissioned_arm(arm):
    """``load_diagnoser(name, commissioning=FILE)``: the diagnoser's arm is the commissioned one; the
    tracker's poses mapped by ``base_tool0`` and read on the robot's clock give the monitor's answers."""
    cf = load_commissioning(arm["path"])
    d = load_diagnoser("workspace", commissioning=arm["path"])
    assert d.robot.kinematics_hash == cf.kinematics_hash != load_diagnoser("workspace").robot.kinematics_hash
    r = arm["runs"]["healthy"]
    rec = read_log(r["sim"].joints_path, {**reading_keys(r["sim"]), **cf.recording()}, robot=d.robot)
    post = d.diagnose(rec.q_cmd_rad, rec.pose)
    predicted = (post.argmax(1) == 0).double().mean().item()
    assert abs(predicted - r["commissioned"]["accuracy_predicted"]) <= 2 / len(post)  # a near-tie may round either way


def test_evaluate_and_the_baselines_take_a_commissioning(arm, tmp_path):
    """evaluate's scenario runs on the commissioned arm, and the model and a baseline know it."""
    from ur10fd.jobs.evaluation import evaluate

    cf = load_commissioning(arm["path"])
    for ck in ("workspace", "ls"):
        ov = [f"checkpoint={ck}", f"commissioning={arm['path']}", "figures=false", "trajectory.duration_s=4"]
        if ck == "ls":
            ov += ["freq=125", "trajectory=random", "measurement=exact", "features=residual_polar"]
        m = evaluate(compose_config("evaluate", ov), tmp_path / ck, ov)
        assert m["arm"]["kinematics_hash"] == cf.kinematics_hash and m["arm"]["commissioning"] == str(arm["path"])
        if ck == "ls":  # noise-free, the arm known exactly: least squares names every 0.5 deg fault
            assert m["metrics"]["accuracy"] == 1.0


@pytest.mark.parametrize("extra, what", [
    (["recording.base_offset=[0,0,0,0,0,0.1]"], "recording.base_offset= is not allowed with commissioning="),
    (["recording.time_offset_s=0.02"], "recording.time_offset_s= is not allowed with commissioning="),
    (["robot=ur5"], "this is a ur10's commissioning, not a ur5's"),
])
def test_a_commissioning_that_does_not_fit_is_refused_in_one_line(arm, tmp_path, extra, what):
    from ur10fd.config.monitor import validate

    ov = ["checkpoint=workspace", *overrides(arm["runs"]["healthy"]["sim"], arm["path"]), *extra]
    with pytest.raises(ValueError) as e:
        validate(compose_config("monitor", ov))
    assert what in str(e.value) and "\n" not in str(e.value)


def test_another_arms_calibration_with_a_commissioning_is_refused(arm, tmp_path):
    from ur10fd.config.monitor import validate

    other = draw_true_arm("ur10", seed=8).write(tmp_path / "other.yaml")
    ov = ["checkpoint=workspace", *overrides(arm["runs"]["healthy"]["sim"], arm["path"]), f"robot.calibration={other}"]
    with pytest.raises(ValueError, match="another arm's") as e:
        validate(compose_config("monitor", ov))
    assert "\n" not in str(e.value)


def test_training_and_a_missing_file_are_refused(arm, tmp_path):
    from ur10fd.config.schema import validate

    with pytest.raises(ValueError, match="is not allowed for training") as e:
        validate(compose_config("train", [f"commissioning={arm['path']}"]))
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="commissioning=.*readable commissioning.yaml"):
        validate(compose_config("train", [f"commissioning={tmp_path / 'none.yaml'}"]))
    with pytest.raises(ValueError, match="commissioning: .*does not exist"):
        load_diagnoser("workspace", commissioning=tmp_path / "none.yaml")


# ---- issue 24, part 5: simulated real arms in any scenario (measurement=real_arm) ------------------------------
def test_measurement_real_arm_moves_a_drawn_real_arm(tmp_path):
    """``measurement=real_arm``: the plant moves ``draw_true_arm(model, true_arm_seed)``, the
    diagnoser's robot stays the one it is given; ``true_calibration=`` moves a file's arm."""
    from ur10fd.config.build import build_scenario

    sc = build_scenario(compose_config("evaluate", ["checkpoint=workspace", "measurement=real_arm",
                                                    "measurement.true_arm_seed=5"]))
    plant = sc.plant()
    drawn = draw_true_arm("ur10", seed=5)
    assert plant.true_robot.kinematics_hash == drawn.hash != sc.robot.kinematics_hash
    q = torch.rand(64, 6, generator=torch.Generator().manual_seed(1), dtype=torch.float64) * 4 - 2
    moved = torch.linalg.vector_norm(plant.true_robot.fk(q)[:, :3, 3] - sc.robot.fk(q)[:, :3, 3], dim=-1)
    assert 1e-4 < float(moved.median()) < 2e-2  # real arms: 0.65 to 4.3 mm at the tool (the survey)
    assert "a real arm (seed 5)" in sc.measurement.describe()
    path = drawn.write(tmp_path / "arm5.yaml")
    sc2 = build_scenario(compose_config("evaluate", ["checkpoint=workspace", "measurement=real_arm",
                                                     "measurement.true_arm_seed=null",
                                                     f"measurement.true_calibration={path}"]))
    assert torch.allclose(sc2.plant().true_robot.fk(q), plant.true_robot.fk(q), atol=1e-12)


@pytest.mark.parametrize("extra, what", [
    (["measurement.true_arm_seed=-1"], "true_arm_seed=-1 is not allowed"),
    (["measurement.true_arm_scale=-2"], "true_arm_scale=-2"),
    (["measurement.true_calibration=/etc/hostname"], "true_calibration='/etc/hostname'"),
    (["robot=iiwa14", "features=residual", "trajectory=random"], "a simulated real arm is a UR model's"),
])
def test_a_real_arm_it_cannot_simulate_is_refused_in_one_line(extra, what):
    from ur10fd.config.build import build_scenario

    with pytest.raises(ValueError) as e:
        build_scenario(compose_config("train", ["measurement=real_arm", *extra]))
    assert what in str(e.value) and "\n" not in str(e.value)


@pytest.mark.slow  # make test-all (CI): three evaluations; experiments/commissioning.md measures it over 4 arms
def test_the_arms_own_kinematics_bring_back_the_nominal_arms_accuracy(tmp_path):
    """evaluate ``workspace`` on 3 held-out motions of a real arm: knowing only the nominal model it
    is far below its accuracy on the exact nominal arm with the same noise; given the arm's own
    calibration (``robot.calibration=``) within 2 points of it (the issue's criterion)."""
    from ur10fd.jobs.evaluation import evaluate

    path = draw_true_arm("ur10", seed=0).write(tmp_path / "arm0.yaml")
    base = ["checkpoint=workspace", "figures=false", "test_set=heldout_random", "test_motions=3"]
    acc = {}
    for name, extra in (("exact_nominal", ["measurement=real_arm", "measurement.true_arm_seed=null"]),
                        ("nominal_model", ["measurement=real_arm"]),
                        ("own_calibration", ["measurement=real_arm", f"robot.calibration={path}"])):
        ov = base + extra
        acc[name] = evaluate(compose_config("evaluate", ov), tmp_path / name, ov)["metrics"]["accuracy"]
    assert acc["own_calibration"] >= acc["exact_nominal"] - WITHIN, acc
    assert acc["nominal_model"] < acc["exact_nominal"] - 0.3, acc


def test_a_commissioning_with_a_simulated_true_arm_in_base_frame_is_refused(arm):
    """The trap: a commissioned arm is expressed in its tracker's gauge, so scoring it against a true
    arm simulated in the base frame would call gauge offsets faults; refused in one line that says
    how to simulate it instead."""
    from ur10fd.config.build import build_scenario

    with pytest.raises(ValueError) as e:
        build_scenario(compose_config("evaluate", ["checkpoint=workspace", f"commissioning={arm['path']}",
                                                   "measurement=real_arm"]))
    assert "is not allowed: a commissioned arm is its tracker's view" in str(e.value) and "\n" not in str(e.value)
