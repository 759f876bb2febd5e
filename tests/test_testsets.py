"""Named test sets (ur10fd.sim.testsets) and causal windows over posteriors (ur10fd.learn.windows)."""

import pytest
import torch

from ur10fd.learn import windows
from ur10fd.sim.motions import Random
from ur10fd.sim.robot import load_robot
from ur10fd.sim.testsets import HELDOUT_SEED_BASE, TEST_SETS, make_test_set
from ur10fd.sim.trajectory import SEED_END_DEG, SEED_START_DEG


def test_heldout_random_motions_are_distinct_reproducible_and_not_training_seeds(ur10):
    a = make_test_set("heldout_random", ur10, 4)
    b = make_test_set("heldout_random", ur10, 4)
    t = torch.linspace(0, 1, 5, dtype=torch.float64)
    for x, y in zip(a, b):
        assert torch.equal(x.q_rad(t), y.q_rad(t))
    starts = torch.stack([m.q_rad(torch.zeros(1, dtype=torch.float64))[0] for m in a])
    assert torch.cdist(starts, starts).fill_diagonal_(1.0).min() > 1e-3  # four different motions
    # the seeds sit below the on-the-fly training stream [2**32, 2**62) and above user-sized seeds
    assert 2 ** 31 < HELDOUT_SEED_BASE and HELDOUT_SEED_BASE + 9999 * 100_000 + 1000 < 2 ** 32
    other = make_test_set("heldout_random", ur10, 1, seed=1)[0]
    assert not torch.equal(other.q_rad(t), a[0].q_rad(t))
    default = Random(seed=0, robot=ur10)
    assert not torch.equal(default.q_rad(t), a[0].q_rad(t))


def test_study_path_and_shifted_paths(ur10):
    (study,) = make_test_set("study_path", ur10)
    q0 = torch.rad2deg(study.q_rad(torch.tensor([0.0, study.duration_s], dtype=torch.float64)))
    assert torch.allclose(q0[0], torch.tensor(SEED_START_DEG, dtype=torch.float64))
    assert torch.allclose(q0[1], torch.tensor(SEED_END_DEG, dtype=torch.float64))
    shifted = make_test_set("shifted_study", ur10, 5)
    assert len(shifted) == 5
    for path in shifted:
        q = torch.rad2deg(path.q_rad(torch.tensor([0.0, path.duration_s], dtype=torch.float64)))
        d_start = q[0] - torch.tensor(SEED_START_DEG, dtype=torch.float64)
        d_end = q[1] - torch.tensor(SEED_END_DEG, dtype=torch.float64)
        assert torch.allclose(d_start, d_end)  # start and end moved together
        assert 0 < d_start.abs().max() <= 20.0


@pytest.mark.parametrize("call, message", [
    (lambda r: make_test_set("nope", r), "test_set='nope' is not allowed"),
    (lambda r: make_test_set("heldout_random", r, 0), "test_motions must be an integer in [1, 1000]"),
    (lambda r: make_test_set("heldout_random", r, 2, seed=-1), "test_seed must be an integer in [0, 9999]"),
    (lambda r: make_test_set("study_path", load_robot("iiwa14")), "robot has 7 joints"),
])
def test_test_set_refusals(ur10, call, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(".", r"\.").replace("[", r"\[")):
        call(ur10)
    assert sorted(TEST_SETS.names()) == ["heldout_random", "shifted_study", "study_path"]


def test_causal_window_is_the_sum_of_the_last_w_log_posteriors():
    g = torch.Generator().manual_seed(0)
    p = torch.softmax(torch.randn(50, 7, generator=g, dtype=torch.float64), -1)
    logp = windows.log_posteriors(p)
    out = windows.causal_window(logp, 10)
    for k in (0, 3, 9, 10, 49):
        ref = logp[max(0, k - 9):k + 1].sum(0)
        assert torch.allclose(out[k], ref - torch.logsumexp(ref, 0), atol=1e-12)
    # causal: changing a later sample leaves every earlier row alone
    logp2 = logp.clone()
    logp2[30] = torch.log(torch.full((7,), 1 / 7, dtype=torch.float64))
    out2 = windows.causal_window(logp2, 10)
    assert torch.equal(out2[:30], out[:30]) and not torch.equal(out2[30], out[30])
    assert torch.allclose(windows.causal_window(logp, 1).exp(), p, atol=1e-12)
    assert windows.full_windows(12, 10).tolist() == [False] * 9 + [True] * 3


def test_window_refusal_and_floor():
    with pytest.raises(ValueError, match="window must be an integer in 1..100000"):
        windows.causal_window(torch.zeros(3, 2), 0)
    p = torch.tensor([[1.0, 0.0]], dtype=torch.float64)
    assert torch.isfinite(windows.log_posteriors(p)).all()
