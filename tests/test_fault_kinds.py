"""The fault kinds beyond the study's offset: ``range`` (size, sign and disturbance drawn per
sample or per motion) and ``drift`` (a ramp); the generator through the plant; labels; the
config knobs that cannot reach them; Nyquist on a range of frequencies."""

import math
import subprocess
import sys

import pytest
import torch
from omegaconf import OmegaConf

from ur10fd.config.build import build_scenario, sync_fault_knobs
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import validate
from ur10fd.jobs.entry import check_overrides
from ur10fd.sim.faults import FAULT_KINDS, Drift, Offset, Range, inject, joint_mask, label_from_mask, make_fault
from ur10fd.sim.measurement import Noisy
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

N = 100_000


def deltas(fault, t, seed=0):
    return fault.delta_deg(t, torch.Generator().manual_seed(seed))


def test_offset_draws_nothing_and_is_unchanged_by_a_generator():
    t = torch.linspace(0, 5, 1001, dtype=torch.float64)
    for f in (Offset(0.5), Offset(0.3, amplitude_deg=0.2, disturbance_hz=3.0, onset_s=1.0)):
        g = torch.Generator().manual_seed(0)
        before = g.get_state()
        assert torch.equal(f.delta_deg(t, g), f.delta_deg(t)) and torch.equal(g.get_state(), before)
    g = torch.Generator().manual_seed(0)
    before = g.get_state()
    Drift(0.1, 0.2).delta_deg(t, g)
    assert torch.equal(g.get_state(), before)


def test_log_uniform_sizes_are_inside_the_range_with_the_geometric_median():
    t = torch.zeros(N, dtype=torch.float64)
    d = deltas(Range(size_deg=[0.1, 1.0]), t)
    size = d.abs()
    assert size.min() >= 0.1 and size.max() <= 1.0 and size.max() > 0.99 and size.min() < 0.101
    assert abs(float(size.median()) / math.sqrt(0.1 * 1.0) - 1) < 0.02  # the geometric mean
    # log-uniform: each decade's half holds half the draws
    assert abs(float((size.log10() < -0.75).double().mean()) - 0.25) < 0.01
    uni = deltas(Range(size_deg=[0.1, 1.0], distribution="uniform"), t).abs()
    assert uni.min() >= 0.1 and uni.max() <= 1.0 and abs(float(uni.median()) - 0.55) < 0.01
    zero_based = deltas(Range(size_deg=[0.0, 0.4], distribution="uniform"), t).abs()
    assert zero_based.min() >= 0 and abs(float(zero_based.mean()) - 0.2) < 0.005


def test_signs_are_balanced_or_fixed():
    t = torch.zeros(N, dtype=torch.float64)
    both = deltas(Range(size_deg=[0.2, 0.2]), t)  # a fixed size with a random sign
    assert set(both.abs().unique().tolist()) == {0.2}
    assert abs(float((both > 0).double().mean()) - 0.5) < 0.01  # 6 standard errors
    assert (deltas(Range(sign="positive"), t) > 0).all() and (deltas(Range(sign="negative"), t) < 0).all()


def test_per_motion_is_one_draw_per_call():
    t = torch.linspace(0, 5, 2001, dtype=torch.float64)
    f = Range(size_deg=[0.1, 1.0], per="motion")
    d = deltas(f, t)
    assert (d == d[0]).all() and 0.1 <= abs(float(d[0])) <= 1.0
    g = torch.Generator().manual_seed(0)
    calls = torch.stack([f.delta_deg(t, g)[0] for _ in range(50)])
    assert len(calls.unique()) == 50 and (calls > 0).any() and (calls < 0).any()
    # with a drawn disturbance: one A and one f per call, the sine over the whole call
    dist = Range(size_deg=[0.5, 0.5], sign="positive", per="motion", amplitude_deg=[0.1, 0.3], disturbance_hz=[1, 4])
    peaks = []
    for seed in range(40):
        d = deltas(dist, t, seed) - 0.5
        A = float(d.abs().max())
        f_hz = float(((d[:-1] < 0) & (d[1:] >= 0)).sum()) / 5  # upward zero crossings per second
        assert 0.1 - 1e-6 <= A <= 0.3 + 1e-12 and 1 - 0.2 - 1e-9 <= f_hz <= 4 + 0.2
        peaks.append(A)
    assert min(peaks) < 0.15 and max(peaks) > 0.25  # A spans its range across motions


def test_per_sample_disturbances_stay_in_their_bounds():
    t = torch.rand(N, generator=torch.Generator().manual_seed(9), dtype=torch.float64) * 10
    f = Range(size_deg=[0.0, 0.0], distribution="uniform", amplitude_deg=[0.1, 0.3], disturbance_hz=[2, 5])
    d = deltas(f, t, 3)
    assert d.abs().max() <= 0.3 and d.abs().max() > 0.29
    # reproduce the documented draws (no size or sign draw: fixed size 0, sign both draws a sign)
    g = torch.Generator().manual_seed(3)
    torch.randint(0, 2, t.shape, generator=g, dtype=torch.float64)
    A = 0.1 + 0.2 * torch.rand(t.shape, generator=g, dtype=torch.float64)
    hz = 2 + 3 * torch.rand(t.shape, generator=g, dtype=torch.float64)
    assert torch.allclose(d, A * torch.sin(2 * math.pi * hz * t), atol=1e-12)


def test_onset_zeroes_the_fault_before_it_acts():
    t = torch.linspace(0, 4, 401, dtype=torch.float64)
    for f in (Range(onset_s=2.0), Range(onset_s=2.0, per="motion"), Drift(0.3, 0.1, onset_s=2.0)):
        d = deltas(f, t)
        assert (d[t < 2.0] == 0).all() and (d[t >= 2.0] != 0).all(), f


def test_drift_values():
    t = torch.tensor([0.0, 0.5, 1.0, 2.0, 3.0, 10.0], dtype=torch.float64)
    assert torch.allclose(Drift(0.2, 0.5, onset_s=1.0).delta_deg(t),
                          torch.tensor([0, 0, 0.2, 0.7, 1.2, 4.7], dtype=torch.float64))
    assert torch.allclose(Drift(0.2, 0.5, max_deg=1.0, onset_s=1.0).delta_deg(t),
                          torch.tensor([0, 0, 0.2, 0.7, 1.0, 1.0], dtype=torch.float64))
    assert torch.allclose(Drift(0.0, -0.5, max_deg=-2.0).delta_deg(t),  # the cap is a magnitude
                          torch.tensor([0, -0.25, -0.5, -1.0, -1.5, -2.0], dtype=torch.float64))


@pytest.mark.parametrize("fault, null, top_hz", [
    (Offset(0.5), False, 0.0),
    (Range(), False, 0.0),
    (Range(size_deg=[0, 0], distribution="uniform"), True, 0.0),
    (Range(size_deg=[0, 0], distribution="uniform", amplitude_deg=[0, 0.2], disturbance_hz=[1, 7]), False, 7.0),
    (Range(size_deg=[0, 0], distribution="uniform", amplitude_deg=[0.2, 0.2], disturbance_hz=[0, 0]), True, 0.0),
    (Range(amplitude_deg=[0, 0], disturbance_hz=[1, 700]), False, 0.0),  # no amplitude: no frequency
    (Drift(0, 0), True, 0.0),
    (Drift(0, 0.01), False, 0.0),
    (Drift(-0.1, 0), False, 0.0),
])
def test_is_null_and_highest_hz(fault, null, top_hz):
    assert fault.is_null is null and fault.highest_hz == top_hz


def test_same_seed_same_faults_through_the_plant(robot):
    traj = make_trajectory("linear")
    plant = Plant(robot, Range(), Noisy(position_mm=[0.05, 0.1]), pose_dtype=torch.float32)
    a = plant.draw(traj, 2000, torch.Generator().manual_seed(3))
    b = plant.draw(traj, 2000, torch.Generator().manual_seed(3))
    c = plant.draw(traj, 2000, torch.Generator().manual_seed(4))
    assert torch.equal(a.q_true_rad, b.q_true_rad) and torch.equal(a.pose, b.pose)
    assert not torch.equal(a.q_true_rad, c.q_true_rad)
    # every drawn fault acts: the drawn class is the label, and the mask says the same
    assert torch.equal(a.label, label_from_mask(a.mask)) and set(a.label.tolist()) == set(range(7))
    moved = (a.q_true_rad - a.q_cmd_rad).abs() > 0
    assert torch.equal(moved, a.mask)  # size >= 0.1 deg: every faulty joint moved, no other did
    size = torch.rad2deg((a.q_true_rad - a.q_cmd_rad)[a.mask]).abs()
    assert size.min() >= 0.1 - 1e-9 and size.max() <= 1.0 + 1e-9 and len(size.unique()) > 100  # per sample


def test_per_motion_through_the_plant_is_one_fault_per_call(robot):
    traj, masks = make_trajectory("linear"), torch.stack([joint_mask(c, 6) for c in range(7)])
    plant = Plant(robot, Range(per="motion"))
    g = torch.Generator().manual_seed(0)
    sizes = []
    for _ in range(3):
        s = plant.along(traj, 50, masks, g)
        delta = (s.q_true_rad - s.q_cmd_rad)[s.mask]
        assert (delta - delta[0]).abs().max() < 1e-15  # every class, every time: the same fault in one call
        sizes.append(float(delta[0]))
        assert (s.label == torch.arange(7).repeat_interleave(len(s) // 7)).all()
    assert len(set(sizes)) == 3


def test_inject_passes_the_generator():
    q = torch.zeros(5, 6, dtype=torch.float64)
    t = torch.zeros(5, dtype=torch.float64)
    mask = joint_mask(2, 6).expand(5, 6)
    a = inject(q, t, mask, Range(), torch.Generator().manual_seed(1))
    b = inject(q, t, mask, Range(), torch.Generator().manual_seed(1))
    assert torch.equal(a, b) and (a[:, 1] != 0).all() and (a[:, [0, 2, 3, 4, 5]] == 0).all()


@pytest.mark.parametrize("kind, params, message", [
    ("range", {"size_deg": [0.0, 1.0]}, "size_deg must be > 0 at both ends for distribution=log_uniform"),
    ("range", {"size_deg": [1.0, 0.5]}, "size_deg must have lo <= hi, got [1.0, 0.5]"),
    ("range", {"size_deg": [-0.1, 0.5], "distribution": "uniform"}, "size_deg must be >= 0 at both ends"),
    ("range", {"size_deg": 0.5}, "size_deg must be a range [lo, hi] of two numbers, got 0.5"),
    ("range", {"size_deg": [0.1, float("inf")]}, "size_deg must be finite"),
    ("range", {"distribution": "normal"}, "distribution must be one of log_uniform, uniform; got 'normal'"),
    ("range", {"sign": "+"}, "sign must be one of both, positive, negative"),
    ("range", {"per": "batch"}, "per must be one of sample, motion"),
    ("range", {"amplitude_deg": [0.2, 0.1]}, "amplitude_deg must have lo <= hi"),
    ("range", {"disturbance_hz": [-1, 2]}, "disturbance_hz must be >= 0 at both ends"),
    ("range", {"onset_s": -1}, "onset_s must be >= 0, got -1"),
    ("range", {"size_deg": [1, 1e300]}, "size_deg must be <= 90 at both ends"),
    ("range", {"amplitude_deg": [0, 91]}, "amplitude_deg must be <= 90 at both ends"),
    ("drift", {"rate_deg_s": 1e9}, "rate_deg_s must be at most 90 in magnitude"),
    ("drift", {"rate_deg_s": float("nan")}, "rate_deg_s must be finite"),
    ("drift", {"max_deg": "big"}, "max_deg must be a number, got 'big'"),
    ("drift", {"onset_s": -0.5}, "onset_s must be >= 0"),
    ("drift", {"size_deg": 1}, "fault kind 'drift':"),
])
def test_bad_values_are_refused_in_one_line_naming_the_field(kind, params, message):
    with pytest.raises(ValueError) as err:
        make_fault(kind, **params)
    assert message in str(err.value) and "\n" not in str(err.value)


# ---- config ----------------------------------------------------------------------------------
def test_the_training_config_builds_range_and_drift():
    assert {"offset", "range", "drift"} <= set(FAULT_KINDS)
    sc = build_scenario(compose_config("train", ["fault=range", "onset_s=1.5", "fault.size_deg=[0.2,0.4]",
                                                 "fault.per=motion", "measurement=noisy"]))
    assert sc.fault == Range(size_deg=[0.2, 0.4], per="motion", onset_s=1.5) and isinstance(sc.measurement, Noisy)
    assert build_scenario(compose_config("train", ["fault=range"])).fault == Range()  # YAML = the code's defaults
    sc = build_scenario(compose_config("train", ["fault=drift", "onset_s=2", "fault.rate_deg_s=0.05"]))
    assert sc.fault == Drift(rate_deg_s=0.05, onset_s=2.0)
    for args in (["fault=range", "measurement=noisy"], ["fault=drift"], ["fault=range", "onset_s=1"],
                 ["fault=range", "fault.onset_s=1"], ["fault=range", "fault.amplitude_deg=[0,0.1]",
                                                      "fault.disturbance_hz=[1,99]"]):
        check_overrides(args, "train", validate)


@pytest.mark.parametrize("args, message", [
    (["fault=range", "fault_deg=0.3"], "fault_deg=0.3 does not reach fault=range: it feeds fault=offset only; give "
                                       "fault.size_deg=[lo,hi] instead"),
    (["fault=range", "disturbance.amplitude_deg=0.2"], "give fault.amplitude_deg=[lo,hi] instead"),
    (["fault=range", "disturbance.freq_hz=3"], "give fault.disturbance_hz=[lo,hi] instead"),
    (["fault=drift", "fault_deg=1"], "fault_deg=1.0 does not reach fault=drift: it feeds fault=offset only; give "
                                     "fault.offset_deg"),
    (["fault=range", "fault.onset_s=1", "onset_s=2"], "onset_s=2.0 does not reach the fault: its fault sets "
                                                       "fault.onset_s=1.0 directly; give fault.onset_s= instead"),
    (["fault=range", "fault.amplitude_deg=[0,0.1]", "fault.disturbance_hz=[1,100]"],
     "fault.disturbance_hz=[1.0, 100.0] is not allowed at freq=200: its top 100 Hz must be below the Nyquist rate"),
    (["fault=range", "onset_s=7"], "onset_s=7 is not allowed: must be inside the scenario"),
    (["fault=range", "fault.size_deg=[0,1]"], "fault.size_deg must be > 0 at both ends for distribution=log_uniform"),
    (["fault=range", "fault.sign=up"], "fault.sign must be one of both, positive, negative; got 'up'"),
    (["fault=drift", "fault.max_deg=nan"], "fault.max_deg must be finite"),
])
def test_bad_fault_overrides_are_refused_before_any_work(args, message):
    with pytest.raises(ValueError) as err:
        check_overrides(args, "train", validate)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_evaluate_style_sync_refuses_typed_knobs_and_resets_stale_ones():
    cfg = compose_config("train", ["fault=range", "fault_deg=0.1"])
    with pytest.raises(ValueError, match="fault_deg=0.1 does not reach fault=range"):
        sync_fault_knobs(cfg, given=("fault_deg",))
    stale = compose_config("train", ["fault=range", "fault_deg=0.1"])
    sync_fault_knobs(stale, given=())  # another scenario's knob (a checkpoint trained on offset): reset
    assert stale.fault_deg == 0.5
    build_scenario(stale)
    typed_field = compose_config("train", ["fault=drift", "fault.onset_s=1"])
    sync_fault_knobs(typed_field)  # the knob reports the fault's onset
    assert typed_field.onset_s == 1.0
    # the study's fault: unchanged behaviour (the fault node is the truth, the knob follows it)
    study = compose_config("train", ["fault.offset_deg=0.3", "fault_deg=0.7"])
    sync_fault_knobs(study)
    assert study.fault_deg == 0.3
    with pytest.raises(ValueError, match="fault_deg=0.7 does not reach the fault"):
        sync_fault_knobs(compose_config("train", ["fault.offset_deg=0.3", "fault_deg=0.7"]), given=("fault_deg",))
    assert OmegaConf.to_container(compose_config("train", ["fault=range"]).fault, resolve=False)["onset_s"] == "${onset_s}"


@pytest.mark.slow  # make test-all (CI): a duplicate or long end-to-end check
def test_the_train_command_refuses_a_knob_that_cannot_reach_the_fault(tmp_path):
    r = subprocess.run([sys.executable, "-m", "ur10fd.train", "fault=range", "fault_deg=0.3"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert lines == ["ur10fd.train: error: fault_deg=0.3 does not reach fault=range: it feeds fault=offset only; "
                     "give fault.size_deg=[lo,hi] instead"]
