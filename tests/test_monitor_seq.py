"""The monitor on sequence models and other tasks: state carried, streamed equal to batched,
per-joint hysteresis, delays, false alarms, offsets.

ur10fd.online.streaming (StreamDiagnoser), ur10fd.online.npstream (the NumPy steps),
JointHysteresis, ur10fd.jobs.monitoring: trace.csv's per-joint columns, summary.json's per-joint
delays and false alarms, the offset estimate, and the one-line refusals."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings

from fuzz import examples
from hypothesis import strategies as st

from ur10fd import jobs
from ur10fd.config.build import build_scenario
from ur10fd.config.compose import compose_config
from ur10fd.config.monitor import validate as validate_monitor
from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.io.robot_log import simulate_log
from ur10fd.jobs.entry import check_overrides
from ur10fd.jobs.monitoring import closing_line, run_monitor
from ur10fd.online import read_trace_csv, run_stream
from ur10fd.online.decision import (
    DIAGNOSIS_FAILED,
    SEVERAL,
    DecisionLogic,
    DecisionParams,
    JointHysteresis,
    JointParams,
)
from ur10fd.online.sources import ScenarioSource
from ur10fd.online.streaming import StreamDiagnoser

QUIET = ["trainer.progress=none", "trainer.figures=false", "trainer.tensorboard=false"]
#: 6 random motions at 20 Hz, residual features (as tests/test_train_sequence.py)
RANDOM = ["trajectory=random", "trajectory.n_waypoints=3", "features=residual", "freq=20", "data.n_motions=6",
          "data.window=16"]
TRAIN = {
    "gru": ["model=gru", "model.hidden_size=12", "trainer.max_epochs=2"] + RANDOM,
    "tcn": ["model=tcn", "model.channels=8", "model.kernel_size=2", "model.dilations=[1,2]", "trainer.max_epochs=2"] + RANDOM,
    "window_mlp": ["model=window_mlp", "model.window=4", "model.hidden=[12]", "model.padding=edge",
                   "trainer.max_epochs=2"] + RANDOM,
    "size": ["model=gru", "model.hidden_size=12", "task=fault_size", "fault=range", "fault.size_deg=[0.5,1.0]",
             "optim.lr=0.01", "trainer.max_epochs=5"] + RANDOM,
    "heads": ["model=tcn", "model.channels=8", "model.kernel_size=2", "model.dilations=[1,2]", "task=fault_heads",
              "fault=range", "fault.size_deg=[0.5,1.0]", "trainer.max_epochs=2"] + RANDOM,
    # per sample, several faulty joints: learns fault=multi on the linear path at 40 Hz to ~99 % exact match
    "multilabel": ["model=mlp", "model.hidden=[64,64]", "task=fault_multilabel", "fault=multi",
                   "fault.n_faulty_probs=[0.2,0.4,0.4]", "fault.size_deg=[0.5,1.0]", "trainer.max_epochs=80",
                   "optim.lr=0.01", "freq=40", "features=residual", "data.batch_size=256"],
}
#: the monitored scenario of the 20 Hz models: a random motion none of them trained on
SCENARIO = ["trajectory=random", "trajectory.seed=11", "trajectory.n_waypoints=3", "features=residual", "freq=20",
            "scopes=false"]
ONSET = ["joint=3", "onset_s=1.0", "fault_deg=0.8"]


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    """Tiny trained checkpoints by name (TRAIN), paths to best.pt."""
    tmp = tmp_path_factory.mktemp("seqmon")
    out = {}
    for name, ov in TRAIN.items():
        ov = QUIET + ov
        jobs.train(compose_config("train", ov), tmp / name, ov)
        out[name] = tmp / name / "checkpoints" / "best.pt"
    return out


def monitor(ov, out: Path) -> dict:
    from ur10fd.config.schema import register_schema

    register_schema()
    return run_monitor(compose_config("monitor", ov), out, ov)


def scenario(extra=()):
    """The monitored scenario (SCENARIO: a random motion at 20 Hz, a 0.8 deg joint-3 fault from 1 s)
    as the monitor builds it."""
    from ur10fd.config.schema import register_schema

    register_schema()
    return build_scenario(compose_config("monitor", ["checkpoint=study", *ONSET, *SCENARIO, *extra]))


def scenario_source(robot):
    sc = scenario()
    assert sc.robot.dof == robot.dof
    return ScenarioSource(sc.plant(), sc.trajectory, sc.sample_hz, 3)


def stream(diag, src, params=DecisionParams(), joint_params=JointParams()):
    logic = DecisionLogic(diag.n_classes, params) if diag.n_classes else None
    score = next((a for a in ("joint_prob", "offset_deg") if a in diag.answers), None)
    joints = JointHysteresis.from_params(src.dof, joint_params, score) if score else None
    return run_stream(src, diag, logic, joints=joints)


# ---- streamed == batched ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["gru", "tcn", "window_mlp", "heads"])
@pytest.mark.parametrize("fast", [True, False])
def test_streamed_answers_equal_the_batched_causal_run(ckpt, robot, name, fast):
    d = load_diagnoser(ckpt[name])
    diag = StreamDiagnoser(d, fast=fast, robot=robot)
    assert diag.sequence and diag.stream == ("numpy" if fast else "torch") and diag.fast == fast
    src = scenario_source(robot)
    assert src.n > 40  # longer than any model's ring (TCN: 7 samples, window: 4)
    tr = stream(diag, src)
    ref = d.diagnose(src._q_cmd, src._pose, src.t_s)  # the whole motion in one causal batched call
    assert set(ref) == set(diag.answers) == set(tr.answers)
    for key, value in ref.items():
        got = getattr(tr, key)
        assert got.shape == tuple(value.shape)
        err = float(np.abs(got - value.numpy()).max())
        assert err <= 1e-6, (key, err)
    again = stream(diag, src)  # a second run starts from a reset state: the same trace
    for key in ref:
        assert np.array_equal(getattr(again, key), getattr(tr, key))


def test_the_state_is_carried_from_sample_to_sample(ckpt, robot):
    d = load_diagnoser(ckpt["gru"])
    diag = StreamDiagnoser(d, robot=robot)
    src = scenario_source(robot)
    tr = stream(diag, src)
    fresh = []
    for k in range(20):  # every sample from a reset state: what a per-sample model would give
        diag.reset()
        _, q, pose, nominal = src.step(k)
        fresh.append(diag(pose, nominal, q)[0]["posteriors"].copy())
    assert float(np.abs(np.array(fresh)[1:] - tr.posteriors[1:20]).max()) > 1e-4
    assert np.abs(fresh[0] - tr.posteriors[0]).max() <= 1e-12  # sample 0 is the same either way


def test_the_monitor_runs_a_gru_end_to_end_like_diagnose(ckpt, robot, tmp_path):
    ov = [f"checkpoint={ckpt['gru']}", *ONSET, *SCENARIO]
    s = monitor(ov, tmp_path)
    tr = read_trace_csv(tmp_path / "trace.csv")
    assert tr["header"][:9] == ["t_s", *[f"p_{c}" for c in range(7)], "predicted"]
    assert "joint_prob_1" not in tr["header"] and "joint_decision_1" not in tr["header"]
    src = scenario_source(robot)  # the same scenario, by hand
    ref = load_diagnoser(ckpt["gru"]).diagnose(src._q_cmd, src._pose, src.t_s)["posteriors"].numpy()
    assert float(np.abs(tr["posteriors"] - ref).max()) <= 1e-6
    assert s["sequence"] and s["task"] == "fault_class" and s["stream"] == "numpy" and s["trained_hz"] == 20.0
    assert s["accuracy_decision"] is not None and s["truth_class"] == 3  # today's fields
    assert s["joint_decisions_from"] == "posteriors" and [e["joint"] for e in s["per_joint"]] == [1, 2, 3, 4, 5, 6]
    assert [e["faulty"] for e in s["per_joint"]] == [False, False, True, False, False, False]
    assert s["per_joint"][2]["detection_decision"] == s["detection_decision"]  # joint 3 declared: decision 3
    healthy_events = sum(int(((tr["decision"] == j + 1) & (np.concatenate(([0], tr["decision"][:-1])) != j + 1)).sum())
                         for j in range(6) if j != 2)
    assert sum(e["false_alarms"]["decision_events"] for e in s["per_joint"] if not e["faulty"]) == healthy_events
    assert s["latency"]["diagnosis"]["p99_us"] > 0 and "false declaration(s)" in closing_line(s, tmp_path)


def test_a_sequence_model_on_a_labelled_log_equals_the_scenario(ckpt, robot, tmp_path):
    sc = scenario()
    log = simulate_log(tmp_path / "rec.csv", sc.plant(), sc.trajectory, sc.sample_hz, 3)
    common = [f"checkpoint={ckpt['tcn']}", *ONSET, *SCENARIO]
    s_scn = monitor(common, tmp_path / "scn")
    s_log = monitor(common + [f"log={log}", "recording.labelled=true"], tmp_path / "log")
    a, b = read_trace_csv(tmp_path / "scn" / "trace.csv"), read_trace_csv(tmp_path / "log" / "trace.csv")
    np.testing.assert_allclose(a["posteriors"], b["posteriors"], atol=1e-6)
    assert s_log["mode"] == "log" and s_log["per_joint"][2]["faulty"] and s_log["truth_joints"] == [3]
    det_log, det_scn = s_log["per_joint"][2]["detection_decision"], s_scn["per_joint"][2]["detection_decision"]
    assert det_log.pop("spans_gap") is None and det_log == det_scn  # a log's detection also says if it spans a gap


# ---- several faulty joints -------------------------------------------------------------------------
def test_multilabel_monitor_gives_per_joint_columns_and_delays(ckpt, tmp_path):
    onset, hz = 2.0, 40.0
    ov = [f"checkpoint={ckpt['multilabel']}", "fault=multi", "joint=[2,5]", "fault.size_deg=[0.8,0.8]",
          "fault.sign=positive", f"onset_s={onset}", f"freq={hz:g}", "features=residual", "scopes=true"]
    s = monitor(ov, tmp_path)
    tr = read_trace_csv(tmp_path / "trace.csv")
    head = tr["header"]
    assert head == (["t_s", "predicted", "decision"] + [f"joint_prob_{j}" for j in range(1, 7)]
                    + [f"joint_decision_{j}" for j in range(1, 7)])  # no posteriors: the model answers none
    jd, t = tr["joint_decision"], tr["t_s"]
    assert set(np.unique(jd)) <= {0, 1}
    assert s["task"] == "fault_multilabel" and not s["sequence"] and s["truth_joints"] == [2, 5]
    assert s["joint_decision_params"] == {"score": "joint_prob", "on": 0.5, "off": 0.3, "on_samples": 5, "off_samples": 10}
    for e in s["per_joint"]:
        j = e["joint"] - 1
        assert e["faulty"] == (e["joint"] in (2, 5))
        events = np.nonzero((jd[:, j] == 1) & (np.concatenate(([0], jd[:-1, j])) == 0))[0]
        if e["faulty"]:  # its delay: the first declared sample at or after the onset
            after = np.nonzero((t >= onset) & (jd[:, j] == 1))[0]
            assert e["detection_decision"]["detected"]
            assert e["detection_decision"]["delay_s"] == pytest.approx(t[after[0]] - onset, abs=1e-12)
            # declared at the 5th consecutive sample at or above 0.5: never before 4 periods after the onset
            assert e["detection_decision"]["delay_s"] >= 4 / hz - 1e-9
            assert e["false_alarms"]["decision_events"] == int((t[events] < onset).sum())
        else:
            assert e["detection_decision"] is None
            assert e["false_alarms"]["decision_events"] == events.size and e["false_alarms"]["window_s"] > 0
    assert s["per_joint"][1]["detection_decision"]["delay_s"] <= 0.3  # a 0.8 deg fault on joints 2 and 5
    assert s["per_joint"][4]["detection_decision"]["delay_s"] <= 0.3
    # the single-label columns: the declared set as one label (several: -1)
    assert tr["decision"][-1] == SEVERAL and (tr["decision"][t < onset] == 0).mean() > 0.9
    truth = np.zeros_like(jd)
    truth[t >= onset] = [0, 1, 0, 0, 1, 0]
    assert s["exact_match_decision"] == pytest.approx(float((jd == truth).all(1).mean()))
    assert s["exact_match_decision"] > 0.9 and s["accuracy_decision"] is None
    assert s["detection_decision"]["detected"] and {a["joint"] for a in s["alarms"]} >= {2, 5}
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["per_joint"] == s["per_joint"]
    assert (tmp_path / "scopes.png").stat().st_size > 10_000
    line = closing_line(s, tmp_path)
    assert "exact match of the faulty joints" in line and "joint 2 declared after" in line


# ---- the offset estimate -----------------------------------------------------------------------------
def test_a_fault_size_model_gives_an_offset_column_per_joint(ckpt, robot, tmp_path):
    ov = [f"checkpoint={ckpt['size']}", *ONSET, *SCENARIO, "scopes=true"]
    s = monitor(ov, tmp_path)
    tr = read_trace_csv(tmp_path / "trace.csv")
    assert [h for h in tr["header"] if h.startswith("offset_deg_")] == [f"offset_deg_{j}" for j in range(1, 7)]
    assert not any(h.startswith(("p_", "joint_prob_")) for h in tr["header"])
    src = scenario_source(robot)
    ref = load_diagnoser(ckpt["size"]).diagnose(src._q_cmd, src._pose, src.t_s)["offset_deg"].numpy()
    assert tr["offset_deg"].shape == (src.n, 6) and float(np.abs(tr["offset_deg"] - ref).max()) <= 1e-6
    assert s["joint_decision_params"]["score"] == "offset_deg" and s["answers"] == ["offset_deg"]
    on, off, n_on = 0.05, 0.025, 5  # the per-joint decisions: |offset_deg| through the default hysteresis
    h = JointHysteresis(6, on, off, n_on, 10, absolute=True)
    expect = np.array([(h.update(row), h.state.copy())[1] for row in tr["offset_deg"]])
    assert np.array_equal(tr["joint_decision"], expect)
    j3 = s["per_joint"][2]["offset"]
    assert j3["truth_final_deg"] == pytest.approx(0.8) and j3["final_deg"] == pytest.approx(tr["offset_deg"][-1, 2])
    t = tr["t_s"]
    assert j3["mae_after_onset_deg"] == pytest.approx(float(np.abs(tr["offset_deg"][t >= 1.0, 2] - 0.8).mean()))
    assert s["per_joint"][0]["offset"]["truth_final_deg"] == 0.0
    assert (tmp_path / "scopes.png").stat().st_size > 10_000


# ---- hysteresis on hand-made probabilities -----------------------------------------------------------
def run_joint(seq, on=0.5, off=0.3, n_on=3, n_off=2, absolute=False):
    h = JointHysteresis(1, on, off, n_on, n_off, absolute)
    out = []
    for v in seq:
        r = h.update(np.array([v], dtype=np.float64))
        out.append(DIAGNOSIS_FAILED if r == DIAGNOSIS_FAILED else int(h.state[0]))
    return out, h


def test_hysteresis_declares_after_n_consecutive_samples_at_or_above_on():
    out, _ = run_joint([0.6, 0.6, 0.2, 0.6, 0.5, 0.7, 0.9])
    assert out == [0, 0, 0, 0, 0, 1, 1]  # a dip resets the count; 0.5 == on counts


def test_hysteresis_clears_after_m_consecutive_samples_below_off_and_holds_between():
    seq = [0.9] * 3 + [0.4, 0.2, 0.4, 0.2, 0.3, 0.2, 0.1, 0.9]
    out, _ = run_joint(seq)
    # 0.4 (between off and on) holds and breaks the count; 0.3 == off is not below it
    assert out == [0, 0, 1, 1, 1, 1, 1, 1, 1, 0, 0]


def test_hysteresis_failures_leave_the_counts_and_the_state():
    out, h = run_joint([0.9, 0.9, math.nan, 0.9, 0.1, math.inf, 0.1, 0.1])
    assert out == [0, 0, DIAGNOSIS_FAILED, 1, 1, DIAGNOSIS_FAILED, 0, 0] and h.failures == 2


def test_hysteresis_is_per_joint_and_on_magnitudes_for_offsets():
    h = JointHysteresis(3, 0.05, 0.025, 2, 2, absolute=True)
    rows = ([-0.1, 0.01, 0.06], [-0.2, 0.0, 0.01], [0.0, 0.0, 0.1], [0.0, 0.0, 0.1])
    counts, states = [], []
    for r in rows:
        counts.append(h.update(np.array(r)))
        states.append(h.state.tolist())
    # joint 1: |-0.1|, |-0.2| declare it, two samples under 0.025 clear it; joint 3: 0.06 then 0.01 breaks the run
    assert states == [[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 0, 1]] and counts == [0, 1, 1, 1]


def _reference(seq, on, off, n_on, n_off):
    """The hysteresis from windows: declared at k if the last n_on samples are all >= on, cleared if
    the last n_off are all < off, else as at k - 1."""
    state, out = 0, []
    for k in range(len(seq)):
        if k + 1 >= n_on and all(v >= on for v in seq[k + 1 - n_on:k + 1]):
            state = 1
        elif k + 1 >= n_off and all(v < off for v in seq[k + 1 - n_off:k + 1]):
            state = 0
        out.append(state)
    return out


@settings(max_examples=examples(60), deadline=None)
@given(seq=st.lists(st.floats(0.0, 1.0, allow_subnormal=False), max_size=60), n_on=st.integers(1, 6),
       n_off=st.integers(1, 6), on=st.floats(0.05, 0.95, allow_subnormal=False),
       gap=st.floats(0.0, 1.0, allow_subnormal=False))
def test_hysteresis_equals_the_window_definition(seq, n_on, n_off, on, gap):
    off = on * gap
    assert run_joint(seq, on, off, n_on, n_off)[0] == _reference(seq, on, off, n_on, n_off)


@pytest.mark.parametrize("kw, match", [
    ({"joint_on": 1.5}, r"^decision.joint_on=1.5 is not allowed: must be in \(0, 1\)$"),
    ({"joint_on": 0.0}, r"^decision.joint_on=0.0 is not allowed"),
    ({"joint_off": 0.6}, r"^decision.joint_off=0.6 is not allowed: must be in \[0, decision.joint_on=0.5\]$"),
    ({"joint_on_samples": 0}, r"^decision.joint_on_samples=0 is not allowed: must be an integer in 1..1000000"),
    ({"joint_off_samples": 2.5}, r"^decision.joint_off_samples=2.5 is not allowed"),
    ({"offset_on_deg": -1.0}, r"^decision.offset_on_deg=-1.0 is not allowed: must be a number of degrees in \(0, 180\]$"),
    ({"offset_off_deg": 0.1}, r"^decision.offset_off_deg=0.1 is not allowed: must be in \[0, decision.offset_on_deg=0.05\]$"),
])
def test_joint_params_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        JointParams(**kw)


# ---- refusals ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("args, message", [
    (["decision.joint_on=1.5"], r"decision.joint_on=1.5 is not allowed: must be in \(0, 1\)"),
    (["decision.joint_off=0.9"], r"decision.joint_off=0.9 is not allowed"),
    (["decision.joint_on_samples=0"], "decision.joint_on_samples=0 is not allowed"),
    (["decision.joint_onn=0.5"], "unknown key 'decision.joint_onn'; allowed under decision: .*joint_on, joint_on_samples"),
    (["decision.offset_on_deg=nan"], "decision.offset_on_deg=nan is not allowed"),
    (["decision.joint_off_samples=many"], "decision.joint_off_samples='many' is not allowed"),
])
def test_bad_decision_keys_are_refused_in_one_line_before_any_work(args, message):
    with pytest.raises(ValueError, match=message) as err:
        check_overrides(["checkpoint=study", *args], "monitor", validate_monitor)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("name, extra, message", [
    ("study", ["decision.joint_on=0.7"], "decision.joint_on=0.7 is not allowed with checkpoint=study: its task=fault_class "
                                         r"model \(posteriors\) does not use it"),
    ("gru", ["decision.joint_off_samples=3"], "decision.joint_off_samples=3 is not allowed with checkpoint=.*: its "
                                              "task=fault_class model"),
    ("multilabel", ["decision.enter=0.9"], r"decision.enter=0.9 is not allowed with .*\(joint_prob\) does not use it; it "
                                           "makes per-joint decisions on its joint probabilities"),
    ("multilabel", ["decision.offset_on_deg=0.1"], "decision.offset_on_deg=0.1 is not allowed"),
    ("size", ["decision.joint_on=0.6"], "decision.joint_on=0.6 is not allowed .* on \\|offset_deg\\|"),
    ("gru", ["freq=40"], "checkpoint=.* is a sequence model trained at 20 Hz but the scenario is sampled at freq=40 Hz: "
                         "it runs at its training rate \\(within 5 %\\); run it with freq=20"),
])
def test_the_monitor_refuses_what_the_model_cannot_use_in_one_line(ckpt, tmp_path, name, extra, message):
    path = "study" if name == "study" else ckpt[name]
    hz = {"study": "200", "multilabel": "40"}.get(name, "20")
    if extra[0].startswith("freq="):
        hz, extra = extra[0].split("=")[1], []
    ov = [f"checkpoint={path}", "joint=3", "onset_s=1.0", f"freq={hz}", "scopes=false"]
    ov += ["features=residual"] if name != "study" else []
    ov += ["trajectory=random", "trajectory.seed=11"] if name in ("gru", "size") else []
    with pytest.raises(ValueError, match=message) as err:
        monitor(ov + extra, tmp_path)
    assert "\n" not in str(err.value) and not (tmp_path / "trace.csv").exists()


def test_the_decision_keys_it_uses_are_accepted(ckpt, tmp_path):
    ov = [f"checkpoint={ckpt['multilabel']}", "joint=2", "onset_s=1.0", "freq=40", "features=residual",
          "scopes=false", "decision.joint_on=0.7", "decision.joint_on_samples=2"]
    s = monitor(ov, tmp_path)
    assert s["joint_decision_params"]["on"] == 0.7 and s["joint_decision_params"]["on_samples"] == 2
    assert s["per_joint"][1]["faulty"] and not s["per_joint"][0]["faulty"]


class _Flaky(StreamDiagnoser):
    """Its answers are NaN at the samples ``bad`` of a run (counted from the reset)."""

    bad: frozenset = frozenset()

    def reset(self):
        super().reset()
        self.k = 0

    def __call__(self, pose, nominal=None, q_cmd=None):
        ans, f, u = super().__call__(pose, nominal, q_cmd)
        if self.k in self.bad:
            for buf in ans.values():
                buf[:] = np.nan
        self.k += 1
        return ans, f, u


def test_non_finite_answers_are_diagnosis_failures_in_every_decision(ckpt, robot):
    from ur10fd.online import summarise

    diag = _Flaky(load_diagnoser(ckpt["heads"]), robot=robot)
    diag.bad = frozenset({3, 30, 31})
    src = scenario_source(robot)
    tr = stream(diag, src)
    failed = set(np.nonzero(tr.decision == DIAGNOSIS_FAILED)[0].tolist())
    assert failed == set(diag.bad) == set(np.nonzero((tr.joint_decision == DIAGNOSIS_FAILED).all(1))[0].tolist())
    assert set(np.nonzero(tr.joint_predicted[:, 0] == DIAGNOSIS_FAILED)[0].tolist()) == set(diag.bad)
    assert summarise(tr, src.truth(), 1.0, 20.0)["diagnosis_failures"] == 3
    h = JointHysteresis.from_params(6, JointParams(), "joint_prob")  # the counts and states hold across a failure
    replay = [np.full(6, DIAGNOSIS_FAILED) if h.update(row) == DIAGNOSIS_FAILED else h.state.copy() for row in tr.joint_prob]
    assert np.array_equal(np.array(replay), tr.joint_decision) and h.failures == 3


def test_a_sequence_models_state_restarts_after_a_log_gap(tmp_path, ckpt, robot):
    """A window model's window never spans a log's gap: the answers after it are those of a fresh
    stream started at the first sample after the gap."""
    from ur10fd.io.robot_log import read_log
    from ur10fd.online.sources import PoseLogSource
    from ur10fd.sim.faults import FaultSpec
    from ur10fd.sim.plant import Plant
    from ur10fd.sim.trajectory import make_trajectory

    path = simulate_log(tmp_path / "run.csv", Plant(robot, FaultSpec(offset_deg=0.8, onset_s=1.0)),
                        make_trajectory("random", seed=11, n_waypoints=3, robot=robot), 20, 3)
    head, *rows = path.read_text().splitlines()
    kept = [r for r in rows if not 1.0 <= float(r.split(",")[0]) - float(rows[0].split(",")[0]) < 2.0]
    path.write_text("\n".join([head, *kept]) + "\n")
    log = read_log(path)
    assert len(log.gaps) == 1
    g = log.gaps[0].index
    diag = StreamDiagnoser(load_diagnoser(ckpt["window_mlp"]), robot=robot)
    whole = stream(diag, PoseLogSource(log, robot))
    after = read_log(path)
    after.t_s, after.q_cmd_rad, after.pose, after.gaps = after.t_s[g:], after.q_cmd_rad[g:], after.pose[g:], []
    fresh = stream(diag, PoseLogSource(after, robot))
    assert np.allclose(whole.posteriors[g:], fresh.posteriors, atol=1e-12)
    spanning = read_log(path)
    spanning.gaps = []  # the same samples, the gap unknown: the window then holds samples from before it
    across = stream(diag, PoseLogSource(spanning, robot))
    assert np.allclose(across.posteriors[:g], whole.posteriors[:g], atol=1e-12)
    assert np.abs(across.posteriors[g:g + 3] - whole.posteriors[g:g + 3]).max() > 1e-6
