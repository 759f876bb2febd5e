"""Hostile config values (floats without subnormals: the suite flushes denormals, see conftest): every override a user can type is either accepted or refused with one
line (a ValueError) before any work, never a traceback, and never a job that would not fit in
memory."""


import pytest
from hypothesis import HealthCheck, given, settings

from fuzz import examples
from hypothesis import strategies as st

from ur10fd.config.monitor import validate as validate_monitor
from ur10fd.config.schema import validate
from ur10fd.jobs.entry import check_overrides
from override_text import override_text

KEYS = ["freq", "fault_deg", "disturbance.amplitude_deg", "disturbance.freq_hz", "onset_s", "seed",
        "memory_budget_gb", "trajectory.duration_s", "trajectory.start_deg", "trajectory.end_deg",
        "fault.offset_deg", "fault.onset_s", "robot.urdf", "robot.tip_link", "model.hidden", "model.activation",
        "model.init", "optim.lr", "optim.schedule", "optim.perf", "optim.min_lr_ratio", "data.source",
        "data.batch_size", "data.train_fraction", "data.val_fraction", "data.n_batches", "trainer.max_epochs",
        "trainer.patience", "trainer.threads", "trainer.progress", "features", "task", "model", "optim",
        "robot", "trajectory", "experiment", "tag", "resume", "fredq", "trainer.max_epoch"]

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=False), st.integers(min_value=-10 ** 30, max_value=10 ** 30),
                    st.sampled_from([0, -1, 1e9, 1e-300, 2 ** 70, 1e308]))
atoms = st.one_of(numbers, st.text(alphabet="abc_xyz019.-/ ", max_size=12), st.booleans(), st.none())
values = st.one_of(atoms, st.lists(numbers, max_size=8), st.text(max_size=20))




def _one_line_or_accepted(args, check, entry="train"):
    try:
        check_overrides(args, entry, check)
    except ValueError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg, f"{args}: a multi-line error: {msg!r}"
        return "refused"
    return "accepted"


@settings(max_examples=examples(50), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from(KEYS), value=values)
def test_any_training_override_is_accepted_or_refused_in_one_line(key, value):
    _one_line_or_accepted([f"{key}={override_text(value)}"], validate)


@settings(max_examples=examples(15), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from(["freq", "fault_deg", "onset_s", "joint", "trajectory.duration_s", "decision.n",
                            "decision.enter", "decision.exit", "decision.smoothing", "recording.position_unit",
                            "log", "threads"]), value=values)
def test_any_monitor_override_is_accepted_or_refused_in_one_line(key, value):
    _one_line_or_accepted(["checkpoint=study", f"{key}={override_text(value)}"], validate_monitor, "monitor")


@settings(max_examples=examples(12), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(freq=st.floats(min_value=1.0, max_value=1e12, allow_subnormal=False), duration=st.floats(min_value=0.1, max_value=1e9, allow_subnormal=False))
def test_no_accepted_job_exceeds_the_memory_budget(freq, duration):
    """A sampling rate and duration either fit the budget (1 GB here) or are refused before any work."""
    args = [f"freq={freq!r}", f"trajectory.duration_s={duration!r}", "memory_budget_gb=1"]
    if _one_line_or_accepted(args, validate) == "accepted":
        assert 7 * round(freq * duration) * 1024 <= 2 ** 30


@pytest.mark.parametrize("args, message", [
    (["freq=1e9"], "over the memory budget memory_budget_gb="),
    (["trajectory.duration_s=1e6"], "over the memory budget"),
    (["fault_deg=0"], "fault_deg=0.0 is not allowed for training"),
    (["fault=drift", "fault.rate_deg_s=0", "fault.offset_deg=0"], "fault=drift (0 deg + 0 deg/s ramp) is not allowed for training"),
    (["fault_deg=360"], "|fault_deg| <= 90"),
    (["disturbance.amplitude_deg=0.1", "disturbance.freq_hz=1e6"], "below the Nyquist rate freq / 2 = 100 Hz"),
    (["onset_s=7"], "onset_s=7 is not allowed: must be inside the scenario"),
    (["seed=1180591620717411303424"], "seed=1180591620717411303424 is not allowed"),
    (["model=mlp", "model.hidden=[20000,20000]"], "model.hidden=[20000, 20000]: a layer of 20000 units, over MAX_WIDTH"),
])
def test_meaningless_or_oversized_settings_are_refused(args, message):
    with pytest.raises(ValueError) as err:
        check_overrides(args, "train", validate)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("key", ["freq", "fault_deg", "trajectory.duration_s", "optim.lr", "trainer.max_epochs",
                                 "trainer.threads"])
@pytest.mark.parametrize("value", ["1e308", "nan", "1180591620717411303424"])
def test_extreme_numbers_are_refused_in_one_line(key, value):
    assert _one_line_or_accepted([f"{key}={value}"], validate) == "refused"


@pytest.mark.parametrize("args, message", [
    (["~freq"], "~freq is not allowed"),
    (["robot=ur5,ur3"], "is a sweep: run it with -m"),
    (["-m", "freq=interval(50,800)"], "ur10fd checks sweeps of listed values"),
])
def test_override_syntax_errors_are_one_line(args, message):
    with pytest.raises(ValueError) as err:
        check_overrides(args, "train", validate)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_disturbance_is_a_fault_even_without_an_offset():
    check_overrides(["fault_deg=0", "disturbance.amplitude_deg=0.2", "disturbance.freq_hz=3"], "train", validate)


@pytest.mark.slow
@settings(max_examples=examples(600), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from(KEYS), value=values)
def test_many_training_overrides_are_accepted_or_refused_in_one_line(key, value):
    _one_line_or_accepted([f"{key}={override_text(value)}"], validate)
