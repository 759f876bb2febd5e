"""What the monitor decided and what a log can show, and the chance-level traps of training (issue 21).

The monitor's closing line and summary.json ``finding`` on labelled and unlabelled logs and on
scenarios, the onset fields that no log states (item 2); the warning and ``notes`` of a log whose
pose is the controller's own TCP pose (item 3); the warning before and after training a pose-only
feature kind on motions it cannot tell the classes apart across, and the iiwa14 hint (item 7)."""

import json
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ur10fd.config.build import build_scenario
from ur10fd.config.compose import compose_config
from ur10fd.config.traps import chance_traps
from ur10fd.io.robot_log import simulate_log
from ur10fd.jobs import monitoring
from ur10fd.jobs.monitoring import closing_line, finding, finding_line, run_monitor
from ur10fd.online.decision import DIAGNOSIS_FAILED
from ur10fd.online.stream import Trace
from ur10fd.sim.faults import FaultSpec
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

REPO = Path(__file__).resolve().parent.parent
T0 = 1000.0  # a log's own clock: its first time stamp
HZ = 50


def monitor(ov, out: Path) -> dict:
    return run_monitor(compose_config("monitor", ov), out, ov)


def log_of(tmp_path, robot, joint=3, onset_s=1.5, duration_s=3.0, name="run.csv") -> Path:
    """A UR10 log of the study's path (``actual_TCP_pose`` against ``target_q``): a 0.5 deg fault on
    ``joint`` from ``onset_s`` (joint 0: none), its time stamps from T0."""
    return simulate_log(tmp_path / name, Plant(robot, FaultSpec(offset_deg=0.5, onset_s=onset_s)),
                        make_trajectory("linear", duration_s=duration_s), HZ, joint, t0_s=T0)


# ---- item 2: the closing line says what the monitor decided -------------------------------------------------
def test_an_unlabelled_log_ends_with_the_joint_and_time_found(tmp_path, robot):
    """Item 2: the study's model on an unlabelled log of a joint-3 fault from 1.5 s: the closing
    line starts with the joint (named), the time; summary.json has the finding and no onset."""
    log = log_of(tmp_path, robot)
    s = monitor(["checkpoint=study", f"log={log}", "scopes=false"], tmp_path / "m")
    f = s["finding"]
    assert f["decided"] == "fault" and f["faulty_joints"] == [3] and f["source"] == "log"
    (e,) = f["joints"]
    assert e["name"] == "elbow_joint" and 1.5 <= e["from_s"] <= 1.5 + 0.2  # within 10 samples of the onset
    assert e["log_time_s"] == pytest.approx(T0 + e["from_s"], abs=1e-9) and "offset_deg" not in e  # no offsets answered
    line = closing_line(s, tmp_path / "m")
    assert line.startswith(f"joint 3 (elbow_joint) faulty from {e['from_s']:.3f} s; ")
    assert "latency p50" in line and line.endswith(f"-> {tmp_path / 'm'}")
    on_disk = json.loads((tmp_path / "m" / "summary.json").read_text())
    assert on_disk["finding"] == f
    # no ground truth: no onset, no accuracy, no detection delay is claimed
    assert on_disk["onset_s"] is None and on_disk["truth_class"] is None
    assert "detection_decision" not in on_disk and "accuracy_decision" not in on_disk


def test_an_unlabelled_healthy_log_says_no_fault_and_how_much_was_read(tmp_path, robot):
    """Item 2: a healthy log's closing line: ``no fault in <duration> s of log (<n> samples)``."""
    log = log_of(tmp_path, robot, joint=0)
    s = monitor(["checkpoint=study", f"log={log}", "scopes=false"], tmp_path / "m")
    assert s["finding"]["decided"] == "no_fault" and s["finding"]["faulty_joints"] == [] and s["onset_s"] is None
    assert closing_line(s, tmp_path / "m").startswith(f"no fault in {s['duration_s']:.1f} s of log (150 samples); ")
    assert s["n_samples"] == 150


def test_a_scenario_and_a_labelled_log_keep_their_onset_and_name_the_finding(tmp_path, robot):
    """Item 2: the onset is recorded where the config states one (a scenario, a labelled log) and
    only with a fault (joint=0: null); the closing line starts with the finding either way."""
    s = monitor(["checkpoint=study", "freq=50", "onset_s=2", "scopes=false"], tmp_path / "a")
    assert s["onset_s"] == 2.0 and s["finding"]["faulty_joints"] == [3] and s["finding"]["source"] == "scenario"
    line = closing_line(s, tmp_path / "a")
    assert line.startswith("joint 3 (elbow_joint) faulty from 2.") and "detection delay" in line
    s = monitor(["checkpoint=study", "freq=50", "joint=0", "onset_s=2", "scopes=false"], tmp_path / "b")
    assert s["onset_s"] is None and closing_line(s, tmp_path / "b").startswith("no fault in 5.0 s of the scenario (250")
    log = log_of(tmp_path, robot, joint=2, onset_s=1.0)
    s = monitor(["checkpoint=study", f"log={log}", "recording.labelled=true", "joint=2", "onset_s=1.0",
                 "scopes=false"], tmp_path / "c")
    assert s["onset_s"] == 1.0 and s["finding"]["faulty_joints"] == [2]
    assert closing_line(s, tmp_path / "c").startswith("joint 2 (shoulder_lift_joint) faulty from 1.")


def _trace(n=100, hz=10.0, decision=None, joint_decision=None, offset_deg=None, score=None) -> Trace:
    """A hand-made trace of ``n`` samples at ``hz`` (a 2-joint arm), with the decisions given."""
    t = np.arange(n) / hz
    z = np.zeros((n, 2))
    dec = np.zeros(n, dtype=np.int64) if decision is None else np.asarray(decision, dtype=np.int64)
    i = np.zeros(n, dtype=np.int64)
    return Trace(t, z, z, z, np.zeros((n, 3)), dec.copy(), dec, i, i, joint_decision=joint_decision,
                 offset_deg=offset_deg, joint_score=score)


class _Arm:
    joint_names = ["base_joint", "tip_joint"]


def test_the_finding_takes_the_last_declaration_and_counts_the_cleared_ones():
    """Item 2: per-joint decisions: the joints declared at the last sample, each from the start of
    its last declaration with its mean offset over it; earlier declarations are counted as cleared;
    a diagnosis failure at the end holds the decision before it."""
    n = 100
    jd = np.zeros((n, 2), dtype=np.int8)
    jd[10:20, 0] = 1  # joint 1: declared, cleared, declared again from sample 60 to the end
    jd[60:, 0] = 1
    jd[80:, 1] = 1  # joint 2: from sample 80
    jd[-3:] = DIAGNOSIS_FAILED  # the last samples failed: the decision before them holds
    off = np.zeros((n, 2))
    off[60:, 0] = np.linspace(0.4, 0.6, 40)
    off[80:, 1] = -1.2
    off[-1, 1] = np.nan
    f = finding(_trace(jd.shape[0], joint_decision=jd, offset_deg=off, score="joint_prob"), _Arm(), 10.0, "log")
    assert f["faulty_joints"] == [1, 2] and f["decisions_from"] == "joint_prob"
    a, b = f["joints"]
    assert (a["from_s"], a["first_declared_s"], b["from_s"]) == (6.0, 1.0, 8.0)
    assert a["offset_deg"] == pytest.approx(0.5) and b["offset_deg"] == pytest.approx(-1.2)
    assert b["offset_final_deg"] == pytest.approx(-1.2)  # the last finite estimate
    assert f["n_alarms_cleared"] == 1 and f["alarms_cleared"] == [{"t_s": 1.0, "joint": 1}]
    assert finding_line(f) == ("joint 1 (base_joint) faulty from 6.000 s, offset +0.50 deg and joint 2 (tip_joint) "
                               "faulty from 8.000 s, offset -1.20 deg (1 earlier alarm(s) raised and cleared, the first "
                               "on joint 1 at 1.000 s)")


def test_a_class_decision_that_was_cleared_is_no_fault_at_the_end():
    """Item 2: the class decision (a per-sample classifier): an alarm raised and cleared is
    reported as such, not as a fault; no robot: joints by number."""
    dec = np.zeros(50, dtype=np.int64)
    dec[20:30] = 2
    f = finding(_trace(50, decision=dec), None, 5.0, "scenario")
    assert f["decided"] == "no_fault" and f["decisions_from"] == "posteriors"
    assert finding_line(f) == ("no fault at the end of 5.0 s of the scenario (50 samples; 1 alarm(s) raised and "
                               "cleared, the first on joint 2 at 2.000 s)")
    dec[40:] = 1
    f = finding(_trace(50, decision=dec), None, 5.0, "scenario")
    assert finding_line(f).startswith("joint 1 faulty from 4.000 s (1 earlier alarm(s)")


@pytest.mark.slow
def test_a_model_with_offsets_names_the_offset_in_the_closing_line(tmp_path):
    """Item 2: a fault_heads model (workspace_multi) on a scenario: the closing line gives the
    joint, the time and its offset estimate, summary.json the same numbers."""
    s = monitor(["checkpoint=workspace_multi", "freq=125", "joint=3", "fault_deg=0.5", "onset_s=0.5",
                 "trajectory.duration_s=1.2", "scopes=false"], tmp_path)
    (e,) = s["finding"]["joints"]
    assert e["joint"] == 3 and abs(e["offset_deg"] - 0.5) < 0.05 and 0.5 <= e["from_s"] < 0.7
    assert closing_line(s, tmp_path).startswith(f"joint 3 (elbow_joint) faulty from {e['from_s']:.3f} s, offset "
                                                f"{e['offset_deg']:+.2f} deg; ")


# ---- item 3: what a log of the controller's own TCP pose can show ---------------------------------------------
def _warned_before_the_stream(monkeypatch, caplog):
    """Record how many monitor warnings were logged when the stream started."""
    seen = []
    real = monitoring.run_stream

    def spy(*a, **kw):
        seen.append([r.getMessage() for r in caplog.records if r.name == "ur10fd.monitor"])
        return real(*a, **kw)

    monkeypatch.setattr(monitoring, "run_stream", spy)
    return seen


def test_an_rtde_log_warns_once_at_start_what_target_q_shows(tmp_path, robot, monkeypatch, caplog):
    """Item 3: actual_TCP_pose against target_q (the defaults): one warning line before the
    stream (following error as well as faults), the same line in summary.json ``notes``, the
    closing line points to it."""
    seen = _warned_before_the_stream(monkeypatch, caplog)
    log = log_of(tmp_path, robot)
    with caplog.at_level(logging.WARNING, logger="ur10fd.monitor"):
        s = monitor(["checkpoint=study", f"log={log}", "scopes=false"], tmp_path / "m")
    (note,) = s["notes"]
    assert seen == [[note]] and "\n" not in note  # one line, logged before the first sample
    assert "actual_TCP_pose" in note and "forward kinematics of actual_q" in note and "q_columns=target_q" in note
    assert "following error (servo lag" in note and "calibration offset" in note
    assert json.loads((tmp_path / "m" / "summary.json").read_text())["notes"] == [note]
    assert "the warning at the start (summary.json notes)" in closing_line(s, tmp_path / "m")


def test_an_rtde_log_against_actual_q_says_it_shows_no_fault(tmp_path, robot, caplog):
    """Item 3: actual_TCP_pose against actual_q (recording.q_columns=actual_q): the pose is the
    FK of those very joints, so the warning says the log can show no joint fault."""
    log = log_of(tmp_path, robot)
    with caplog.at_level(logging.WARNING, logger="ur10fd.monitor"):
        s = monitor(["checkpoint=study", f"log={log}", "recording.q_columns=actual_q", "scopes=false"], tmp_path / "m")
    (note,) = s["notes"]
    assert "q_columns=actual_q" in note and "can show no joint fault" in note
    assert [r.getMessage() for r in caplog.records if r.name == "ur10fd.monitor"] == [note]


def test_an_external_pose_and_a_scenario_have_no_note(tmp_path, robot, caplog):
    """Item 3: a tracker's column set (recording.pose_columns) is an external pose: no warning, an
    empty ``notes``; nor on a scenario."""
    log = log_of(tmp_path, robot)
    head, *rows = log.read_text().splitlines()
    (tmp_path / "tracker.csv").write_text("\n".join([head.replace("actual_TCP_pose", "tracker"), *rows]) + "\n")
    with caplog.at_level(logging.WARNING, logger="ur10fd.monitor"):
        s = monitor(["checkpoint=study", f"log={tmp_path / 'tracker.csv'}", "recording.pose_columns=tracker",
                     "scopes=false"], tmp_path / "m")
        assert s["notes"] == [] and s["finding"]["faulty_joints"] == [3]
        s = monitor(["checkpoint=study", "freq=50", "scopes=false"], tmp_path / "s")
    assert s["notes"] == [] and not [r for r in caplog.records if r.name == "ur10fd.monitor"]


def test_a_bag_of_the_controllers_pose_and_joint_states_says_it_shows_no_fault(tmp_path, robot):
    """Item 3: a ROS 2 bag's tool0_controller pose against its JointState positions (the measured
    joints): the note says the log can show no joint fault and names the keys to set."""
    pytest.importorskip("rosbags")
    from ur10fd.io.rosbag import simulate_bag

    plant = Plant(robot, FaultSpec(offset_deg=0.5, onset_s=0.5))
    bag = simulate_bag(tmp_path / "bag", plant, make_trajectory("linear", duration_s=1.0), 50, 3, t0_s=T0,
                       storage="mcap", pose_type="TFMessage")
    s = monitor(["checkpoint=study", f"log={bag}", "scopes=false"], tmp_path / "m")
    (note,) = s["notes"]
    assert "tool0_controller" in note and "/joint_states" in note and "can show no joint fault" in note
    assert "recording.bag.pose_topic" in note


# ---- item 7: chance-level traps in training ------------------------------------------------------------------
def traps(ov):
    cfg = compose_config("train", ov)
    return chance_traps(cfg, build_scenario(cfg))


@pytest.mark.parametrize("ov, words", [
    (["trajectory=random"], "along a trajectory=random motion"),
    (["trajectory=random", "features=pose_quat", "data.source=on_the_fly", "data.fresh_motions=true"],
     "across the new trajectory=random motions of data.fresh_motions=true"),
    (["trajectory=random", "model=gru", "data.window=8"], "model=gru is validated and tested on motions it never saw"),
])
def test_pose_only_features_on_many_motions_are_a_trap(ov, words):
    """Item 7: a pose-only feature kind with random motions, fresh motions, or a sequence model
    split by motion: one line naming the features, where, the chance level and the fix."""
    (line,) = traps(ov)
    assert words in line and "\n" not in line and "use features=residual" in line
    assert re.match(r"features=pose_(rpy|quat) is the pose alone, which cannot tell the fault classes apart", line)
    if "model=gru" not in ov:
        assert "chance level (7 classes: 14.3 %)" in line


def test_a_recorded_motion_is_a_trap_too(tmp_path):
    """Item 7: pose_rpy on trajectory=file (a recorded motion)."""
    t = np.linspace(0.0, 2.0, 21)
    q = np.outer(t, np.full(6, 0.1))
    np.savez(tmp_path / "motion.npz", t_s=t, q_rad=q)
    (line,) = traps(["trajectory=file", f"trajectory.path={tmp_path / 'motion.npz'}"])
    assert "along a recorded motion (trajectory=file)" in line


@pytest.mark.parametrize("ov", [
    [],  # the study's path: pose_rpy learns it (100 %)
    ["trajectory=random", "features=residual"],
    ["trajectory=random", "features=residual_polar", "data.source=on_the_fly", "data.fresh_motions=true"],
    ["experiment=workspace"],
])
def test_no_trap_where_the_features_work(ov):
    """Item 7: the study's path with pose_rpy, and residual kinds on any motions: no warning."""
    assert traps(ov) == []


def test_joints_the_pose_cannot_show_or_tell_apart_are_a_trap_whatever_the_features():
    """Item 4: an iiwa14 held straight (joints 2, 4, 6 at 0) turns joints 1, 3, 5, 7 about one
    vertical line: every pair of them moves the tool alike, so no feature can tell their faults
    apart; bending joint 2 separates joint 1 from the others, and the UR10's study path has none."""
    straight = ["robot=iiwa14", "features=residual", "trajectory.start_deg=[0,0,0,0,0,0,0]",
                "trajectory.end_deg=[30,0,20,0,10,0,40]"]
    lines = traps(straight)
    pairs = {tuple(int(x) for x in re.match(r"joints (\d) and (\d) ", ln).groups()) for ln in lines}
    assert pairs == {(1, 3), (1, 5), (1, 7), (3, 5), (3, 7), (5, 7)}, lines
    assert all("no feature can tell their faults apart" in ln and "\n" not in ln for ln in lines)
    bent = traps(["robot=iiwa14", "features=residual", "trajectory.start_deg=[0,30,0,0,0,0,0]",
                  "trajectory.end_deg=[30,40,20,0,10,0,40]"])
    assert {tuple(int(x) for x in re.match(r"joints (\d) and (\d) ", ln).groups()) for ln in bent} == {(3, 5), (3, 7), (5, 7)}
    assert traps(["features=residual"]) == []


def test_a_trap_warns_before_training_and_again_at_the_end(tmp_path, caplog):
    """Item 7: training pose_rpy on a random motion: a warning before the first epoch, again at the
    end, and metrics.json's ``warnings``; a residual run has an empty list."""
    from ur10fd import jobs
    from ur10fd.learn import trainer

    ov = ["trajectory=random", "trajectory.n_waypoints=3", "freq=10", "trainer.max_epochs=2", "trainer.progress=none",
          "trainer.figures=false", "trainer.tensorboard=false"]
    epochs = []
    real_fit = trainer.Trainer.fit

    def fit(self):  # the warnings logged when training starts
        epochs.append([r.getMessage() for r in caplog.records if "chance-level" in r.getMessage()])
        return real_fit(self)

    with caplog.at_level(logging.WARNING, logger="ur10fd.train"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(trainer.Trainer, "fit", fit)
            result = jobs.train(compose_config("train", ov), tmp_path / "pose", ov)
    said = [r.getMessage() for r in caplog.records if "chance-level" in r.getMessage()]
    assert len(epochs) == 1 and len(epochs[0]) == 1 and epochs[0][0].startswith("chance-level trap: features=pose_rpy")
    assert len(said) == 2 and said[1].startswith("trained into a chance-level trap: features=pose_rpy")
    (w,) = json.loads((tmp_path / "pose" / "metrics.json").read_text())["warnings"]
    assert w == result["warnings"][0] and said[0].endswith(w)
    ok = jobs.train(compose_config("train", ov + ["features=residual"]), tmp_path / "res", ov)
    assert ok["warnings"] == [] and json.loads((tmp_path / "res" / "metrics.json").read_text())["warnings"] == []


def test_the_iiwa14_hint_points_to_a_combination_that_is_no_trap():
    """Item 7: robot=iiwa14 with the UR10's path is refused with a hint; the hint's own overrides
    (trajectory=random features=residual) compose, build and are no chance-level trap."""
    with pytest.raises(ValueError) as exc:
        build_scenario(compose_config("train", ["robot=iiwa14"]))
    msg = str(exc.value)
    assert "\n" not in msg and "robot 'iiwa14' has 7" in msg
    hint = re.search(r"\((trajectory=\S+ features=\S+)\)$", msg)
    assert hint is not None, msg
    suggested = hint.group(1).split()
    assert suggested == ["trajectory=random", "features=residual"]
    assert traps(["robot=iiwa14", *suggested]) == []
    assert traps(["robot=iiwa14", "trajectory=random"]) != []  # the old hint's combination was one


# ---- the entry point, once ------------------------------------------------------------------------------------
@pytest.mark.slow
def test_the_monitor_cli_on_an_unlabelled_log(tmp_path, robot):
    """Items 2 and 3: ``python -m ur10fd.monitor checkpoint=study log=...``: the note is printed
    once before the stream, the last line is the finding with the latency after it."""
    log = log_of(tmp_path, robot)
    env = dict(os.environ, PYTHONPATH=str(REPO))
    run = subprocess.run([sys.executable, "-m", "ur10fd.monitor", "checkpoint=study", f"log={log}", "scopes=false",
                          f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    out = (run.stdout + run.stderr).strip().splitlines()
    warned = [line for line in out if "forward kinematics of actual_q" in line]
    assert len(warned) == 1 and "WARNING" in warned[0]
    last = run.stdout.strip().splitlines()[-1]
    assert re.match(r"ur10fd\.monitor: joint 3 \(elbow_joint\) faulty from 1\.\d{3} s; .*latency p50 .* -> ", last), last
