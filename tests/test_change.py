"""Sequential change detection (issue 22 item 2): ur10fd.online.change.

Page's CUSUM and the discretised GLR on per-sample LLRs, batched (the cumulative-sum identity)
and streamed (bit-exact to it), the onset estimate, exact false-alarm counts with renewal, the
threshold fitted to an operator's rate (measured and extrapolated), Siegmund's approximation,
the ``change`` config node, and every one-line refusal.

Every tolerance is derived from the statistics it bounds (float64 summation, Poisson counting, a
Monte Carlo standard error, a random walk's tail); none is a number copied from a run."""

import json
import math

import numpy as np
import pytest
import torch

from ur10fd.online import change
from ur10fd.online.change import (
    ChangeParams,
    Cusum,
    CusumStream,
    GlrCusum,
    GlrCusumStream,
    ThresholdFit,
    arl0_siegmund,
    cusum_batch,
    gaussian_shift_moments,
    glr_batch,
    joint_evidence,
    renewal_alarm_counts,
    siegmund_threshold,
    threshold_for_rate,
)

F64 = torch.float64
#: float64's unit roundoff
U = np.finfo(np.float64).eps / 2


def gen(seed):
    return torch.Generator().manual_seed(seed)


def healthy(B, T, dof, d, seed):
    """Gaussian-shift LLRs without a fault: N(-d/2, d) per sample and joint."""
    return torch.randn(B, T, dof, dtype=F64, generator=gen(seed)) * math.sqrt(d) - d / 2


def mixed(B, T, dof, seed):
    """Random evidence with stretches of positive drift, so that the detectors alarm."""
    x = torch.randn(B, T, dof, dtype=F64, generator=gen(seed)) - 0.4
    g = gen(seed + 1)
    for b in range(B):
        j = int(torch.randint(dof, (1,), generator=g))
        t0 = int(torch.randint(T // 4, T, (1,), generator=g))
        x[b, t0:, j] += 1.2
    return x


def naive(x, h):
    """The recursion S = max(0, S + x) in a Python loop on x (T, dof, K): the path (T, dof, K),
    the last zero (T, dof, K) and the first alarm (index, joint, onset, size) or None."""
    T = x.shape[0]
    S = np.zeros(x.shape[1:])
    last = np.full(x.shape[1:], -1)
    path, lasts, alarm = np.empty(x.shape), np.empty(x.shape, dtype=np.int64), None
    for t in range(T):
        S = np.maximum(0.0, S + x[t])
        last = np.where(S == 0, t, last)
        path[t], lasts[t] = S, last
        G = S.max(-1)
        if alarm is None and (G >= h).any():
            j = max((v, -j) for j, v in enumerate(G) if v >= h[j])
            j = -j[1]
            k = int(np.argmax(S[j]))
            alarm = (t, j + 1, int(last[j, k]) + 1, k)
    return path, lasts, alarm


def one_line(exc):
    text = str(exc.value)
    assert "\n" not in text and text
    return text


# --------------------------------------------------------------------------------------------
# The cumulative-sum identity
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("rebase", [37, change.REBASE_SAMPLES])
def test_identity_matches_the_recursion(monkeypatch, rebase):
    """S = C - min(0, cummin C), rebased every ``rebase`` samples, is the recursion: within the
    float64 bound of both, and the alarms and onsets are the same integers. Bound: a running sum
    of n terms errs by at most n u sum|x| (Higham, Accuracy and Stability, sec. 4.2), the running
    min adds nothing, the subtraction one rounding of at most 2 u sum|x|; the recursion's n
    roundings at most n u sum|x|: together <= 4 n u sum|x| (n u << 1)."""
    monkeypatch.setattr(change, "REBASE_SAMPLES", rebase)
    x = mixed(3, 600, 4, seed=1)
    h = np.array([6.0, 7.0, 8.0, 9.0])
    out = cusum_batch(x, h, path=True)
    for b in range(3):
        xb = x[b].numpy()
        path, lasts, alarm = naive(xb[:, :, None], h)
        n = np.arange(1, xb.shape[0] + 1)[:, None]
        tol = 4 * n * U * np.cumsum(np.abs(xb), axis=0)
        assert np.all(np.abs(out["path"][b].numpy() - path[:, :, 0]) <= tol)
        assert alarm is not None, "the test's evidence must alarm"
        t, j, onset, _ = alarm
        assert (int(out["alarm"][b]), int(out["joint"][b]), int(out["onset"][b])) == (t, j, onset)
        assert abs(float(out["statistic"][b]) - path[t, j - 1, 0]) <= tol[t, j - 1]


def test_glr_matches_the_recursion():
    """The GLR's statistic is the max over sizes of per-size recursions; its size is their argmax."""
    x = torch.randn(2, 500, 3, 4, dtype=F64, generator=gen(2)) - 0.5
    x[:, 250:, 1, 2] += 1.5
    h = np.full(3, 7.0)
    out = glr_batch(x, h, path=True)
    for b in range(2):
        xb = x[b].numpy()
        path, _, alarm = naive(xb, h)
        tol = 4 * np.arange(1, 501)[:, None] * U * np.cumsum(np.abs(xb), axis=0).max(-1)
        assert np.all(np.abs(out["path"][b].numpy() - path.max(-1)) <= tol)
        assert alarm is not None
        assert (int(out["alarm"][b]), int(out["joint"][b]), int(out["onset"][b]), int(out["size"][b])) == alarm


def test_glr_with_one_size_is_the_cusum():
    x = mixed(4, 400, 3, seed=3)
    a, b = cusum_batch(x, 6.0, path=True), glr_batch(x[..., None], 6.0, path=True)
    for k in ("alarm", "joint", "onset", "statistic", "path"):
        assert torch.equal(a[k], b[k]), k
    assert torch.equal(b["size"], torch.where(a["alarm"] >= 0, 0, -1))


def test_a_single_trace_and_the_wrappers():
    x = mixed(1, 300, 2, seed=4)
    one, many = cusum_batch(x[0], 5.0), cusum_batch(x, 5.0)
    assert one["alarm"].shape == () and int(one["alarm"]) == int(many["alarm"][0])
    assert torch.equal(Cusum(5.0).batch(x)["onset"], many["onset"])
    assert Cusum((5.0, 6.0)).h == (5.0, 6.0)
    assert torch.equal(GlrCusum(5.0).batch(x[..., None])["alarm"], many["alarm"])


# --------------------------------------------------------------------------------------------
# Streamed == batched, bit for bit
# --------------------------------------------------------------------------------------------
def _stream_trace(stream, rows):
    """(the statistics after each row until the alarm, inclusive; the alarm or None)."""
    path, alarm = [], None
    for row in rows:
        a = stream.step(row)
        if stream.alarm is None or a is not None:
            path.append(stream.statistic.copy())
        if a is not None:
            alarm = a
        else:
            assert alarm is None or stream.alarm is alarm  # latched: reported once, kept
    return np.array(path), alarm


@pytest.mark.parametrize("rebase", [50, change.REBASE_SAMPLES])
def test_cusum_stream_equals_batch(monkeypatch, rebase):
    """The stream performs the batched form's float64 operations in the same order (sum, min,
    subtraction, rebase at the same samples): the statistics, alarms, onsets are equal with ==.
    After reset() its next alarm is the batched form's on the rows after the alarm."""
    monkeypatch.setattr(change, "REBASE_SAMPLES", rebase)
    x = mixed(8, 700, 4, seed=5)
    x[7] = healthy(1, 700, 4, 2.0, seed=6)[0]  # no change: no alarm at this threshold
    h = np.array([9.0, 10.0, 11.0, 12.0])
    out = cusum_batch(x, h, path=True)
    assert int((out["alarm"] >= 0).sum()) >= 4 and int(out["alarm"][7]) == -1
    for b in range(8):
        s = CusumStream(h, 4)
        path, alarm = _stream_trace(s, x[b].numpy())
        assert np.array_equal(path, out["path"][b, :len(path)].numpy())
        if alarm is None:
            assert int(out["alarm"][b]) == -1 and len(path) == 700
            continue
        assert (alarm.index, alarm.joint, alarm.onset, alarm.statistic, alarm.size) == (
            int(out["alarm"][b]), int(out["joint"][b]), int(out["onset"][b]), float(out["statistic"][b]), None)
        assert alarm.delay == alarm.index - alarm.onset >= 0
        # reset: the statistics restart from 0 at the next sample, the clock runs on
        s2 = CusumStream(h, 4)
        _stream_trace(s2, x[b, :alarm.index + 1].numpy())
        s2.reset()
        assert s2.alarm is None and not s2.statistic.any() and s2.index == alarm.index + 1
        _, again = _stream_trace(s2, x[b, alarm.index + 1:].numpy())
        rest = cusum_batch(x[b, alarm.index + 1:], h)
        if again is None:
            assert int(rest["alarm"]) == -1
        else:
            off = alarm.index + 1
            assert (again.index - off, again.onset - off, again.joint, again.statistic) == (
                int(rest["alarm"]), int(rest["onset"]), int(rest["joint"]), float(rest["statistic"]))


def test_stream_equals_batch_across_the_default_rebase():
    """Over 2.2 x REBASE_SAMPLES healthy samples (no alarm at h = 30): the whole path, with =="""
    T = int(2.2 * change.REBASE_SAMPLES)
    x = healthy(1, T, 2, 1.0, seed=19)[0]
    out = cusum_batch(x, 30.0, path=True)
    path, alarm = _stream_trace(CusumStream(30.0, 2), x.numpy())
    assert alarm is None and int(out["alarm"]) == -1 and np.array_equal(path, out["path"].numpy())


def test_glr_stream_equals_batch(monkeypatch):
    monkeypatch.setattr(change, "REBASE_SAMPLES", 64)
    x = torch.randn(6, 500, 3, 4, dtype=F64, generator=gen(7)) - 0.5
    for b in range(5):
        x[b, 100 + 60 * b:, b % 3, b % 4] += 1.3
    h = np.array([8.0, 9.0, 10.0])
    out = glr_batch(x, h, path=True)
    assert int((out["alarm"] >= 0).sum()) >= 4
    for b in range(6):
        path, alarm = _stream_trace(GlrCusumStream(h, 3, 4), x[b].numpy())
        assert np.array_equal(path, out["path"][b, :len(path)].numpy())
        got = (-1, 0, -1, -1) if alarm is None else (alarm.index, alarm.joint, alarm.onset, alarm.size)
        assert got == tuple(int(out[k][b]) for k in ("alarm", "joint", "onset", "size"))
        if alarm is not None:
            assert alarm.statistic == float(out["statistic"][b])


@pytest.mark.parametrize("rows,h,joint", [
    ([[1.0, 10.0]] * 6, [5.0, 100.0], 1),  # joint 2's statistic is larger but below its threshold
    ([[1.0, 3.0]] * 6, [5.0, 5.0], 2),  # both cross: the larger
    ([[2.5, 2.5, 4.0]] * 3, [5.0, 5.0, 100.0], 1),  # a tie among those crossing: the first
])
def test_the_alarming_joint_is_the_largest_among_those_crossing(rows, h, joint):
    x = torch.tensor(rows, dtype=F64)
    out = cusum_batch(x, h)
    s = CusumStream(h, x.shape[1])
    alarm = next(a for a in map(s.step, x.numpy()) if a is not None)
    assert int(out["joint"]) == alarm.joint == joint
    assert int(out["onset"]) == alarm.onset == 0 and int(out["alarm"]) == alarm.index


def test_stream_refuses_a_nan_row_and_changes_nothing():
    x = mixed(1, 200, 3, seed=8)[0].numpy()
    a, b = CusumStream(6.0, 3), CusumStream(6.0, 3)
    for t in range(200):
        if t == 50:
            with pytest.raises(ValueError, match="llr row 50 is not finite") as e:
                a.step(np.array([0.0, math.nan, 0.0]))
            one_line(e)
            assert a.index == 50
        ra, rb = a.step(x[t]), b.step(x[t])
        assert ra == rb and np.array_equal(a.statistic, b.statistic)
    a.skip()
    assert a.index == b.index + 1
    with pytest.raises(ValueError, match=r"llr row must have shape \(3,\)") as e:
        a.step(np.zeros(4))
    one_line(e)


# --------------------------------------------------------------------------------------------
# The onset estimate
# --------------------------------------------------------------------------------------------
def _phi(z):
    return 0.5 * math.erfc(z / math.sqrt(2))


def test_onset_estimate_near_the_change():
    """A Gaussian-shift fault of squared size d on joint 2 at sample nu: LLR N(-d/2, d) before,
    N(+d/2, d) after. The estimate (the sample after the statistic's last zero) is late by >= k
    only if a sum of >= k post-change LLRs is <= 0, early by >= k only if a sum of >= k pre-change
    ones is > 0, so P(|error| >= k) <= 2 sum_{m >= k} Phi(-sqrt(m d) / 2) =: p(k). Bounds: every
    error below the k with M p(k) <= 1e-3, the mean error below sum_k p(k) + 4 standard errors.
    h = 14 makes a false alarm before nu rare (Siegmund: ARL0 of about 6e6 samples per joint)."""
    d, nu, M, dof, h = 4.0, 60, 200, 3, 14.0
    mu, s2 = gaussian_shift_moments(d)
    x = torch.randn(M, nu + 80, dof, dtype=F64, generator=gen(9)) * math.sqrt(s2) + mu
    x[:, nu:, 1] += d  # mean -d/2 -> +d/2
    out = cusum_batch(x, h)
    assert bool((out["joint"] == 2).all()) and bool((out["alarm"] >= nu).all())
    err = (out["onset"] - nu).abs().numpy()

    def p(k):
        return 2 * sum(_phi(math.sqrt(m * d) / 2) for m in range(k, k + 2000))

    k_max = next(k for k in range(1, 1000) if M * p(k) <= 1e-3)
    assert err.max() < k_max
    mean_bound = sum(p(k) for k in range(1, k_max + 200))
    assert err.mean() <= mean_bound + 4 * err.std() / math.sqrt(M)


# --------------------------------------------------------------------------------------------
# False alarms with renewal, and the threshold for an operator's rate
# --------------------------------------------------------------------------------------------
def naive_renewal(x, h):
    """Alarms of the recursion on x (B, T, cols) restarted from 0 after each alarm, in a loop."""
    n = 0
    for b in range(x.shape[0]):
        S = np.zeros(x.shape[2])
        for row in x[b]:
            S = np.maximum(0.0, S + row)
            if S.max() >= h:
                n += 1
                S[:] = 0.0
    return n


def test_renewal_counts_are_exact():
    """Excursion by excursion == the renewed recursion over whole traces, and == a stream reset
    after each alarm; with thresholds low enough for several alarms in one excursion."""
    x = healthy(3, 1500, 3, 1.0, seed=10)
    x[1, 700:760, 0] += 2.0  # a long excursion, several alarms in it at low thresholds
    hs = [0.7, 2.0, 4.0, 6.0]
    got = renewal_alarm_counts(x, hs)
    assert got.tolist() == [naive_renewal(x.numpy(), h) for h in hs]
    assert got[0] > got[1] > got[2] > 0
    for h, n in zip(hs, got):
        count = 0
        for b in range(3):
            s = CusumStream(h, 3)
            for row in x[b].numpy():
                if s.step(row) is not None:
                    count += 1
                    s.reset()
        assert count == n
    xk = torch.stack([x, x + 0.3, x - 0.3], dim=-1)  # GLR evidence: max over 3 "sizes"
    assert renewal_alarm_counts(xk, [2.0])[0] == naive_renewal(xk.reshape(3, 1500, 9).numpy(), 2.0)


def _log_ratio_bound(*counts):
    """4 standard deviations of the log of a ratio of Poisson counts with these means."""
    return 4 * math.sqrt(sum(1.0 / c for c in counts))


def test_threshold_fit_measured_reproduces_its_rate():
    """On healthy Gaussian-shift evidence, the fitted h gives on an independent set 4x as long
    the asked rate within Poisson error: the training count at h (the asked one) estimates its
    mean with variance ~ 1 / count in the log, the test count adds 1 / its mean."""
    hz, d = 100.0, 1.0
    train, test = healthy(40, 5000, 3, d, seed=11), healthy(160, 5000, 3, d, seed=12)
    hours = 40 * 5000 / hz / 3600
    target = 150.0
    fit = threshold_for_rate(train, hz, target / hours)
    assert not fit.extrapolated and fit.kind == "cusum" and math.isclose(fit.hours, hours)
    assert fit.alarms == math.floor(target + 1e-9)  # the smallest h: every lower h gives more
    assert renewal_alarm_counts(train, [fit.h])[0] == fit.alarms
    # the smallest such h: the pick's bracket is refined to well below 1e-6 nats
    assert renewal_alarm_counts(train, [fit.h - 1e-6])[0] > target
    n_test = renewal_alarm_counts(test, [fit.h])[0]
    expected = fit.false_alarms_per_hour * 4 * hours
    assert abs(math.log(n_test / expected)) <= _log_ratio_bound(target, expected)
    th, rates = fit.curve
    assert th.shape == rates.shape and np.all(np.diff(th) > 0) and np.all(np.diff(rates) <= 0) and rates[-1] == 0


def test_threshold_fit_extrapolated_reproduces_its_rate():
    """Asked for 2 alarms' worth in the training hours (below MIN_MEASURED_ALARMS), the fit
    extrapolates; on an independent set long enough for ~30 alarms the rate holds within 4
    standard deviations (the fit's own log_rate_se and the test count's Poisson error). For
    exact LLRs E[exp(llr)] = 1 under no fault, so the rate falls as exp(-h): the slope is -1 up
    to the pre-asymptotic factor (e^x - 1) / (e^x - 1 - x), x = h', of Siegmund's ARL0, within
    4 of its maximum-likelihood standard errors |slope| / sqrt(alarms above the tail's start)."""
    hz, d = 100.0, 1.0
    train = healthy(40, 5000, 3, d, seed=13)
    hours = 40 * 5000 / hz / 3600
    rate = 2.0 / hours
    fit = threshold_for_rate(train, hz, rate, tail=800)
    assert fit.extrapolated and fit.h > fit.tail_start and fit.tail_alarms >= change.MIN_TAIL_EXCURSIONS
    xp = fit.tail_start + change.OVERSHOOT * math.sqrt(d)
    expected_slope = -math.expm1(xp) / (math.expm1(xp) - xp)
    assert abs(fit.slope - expected_slope) <= 4 * abs(expected_slope) / math.sqrt(fit.tail_alarms)
    expected = 30.0
    test_hours = expected / rate
    test = healthy(int(round(test_hours * 3600 * hz / 5000)), 5000, 3, d, seed=14)
    n_test = renewal_alarm_counts(test, [fit.h])[0]
    bound = 4 * math.sqrt(fit.log_rate_se ** 2 + 1.0 / expected)
    assert abs(math.log(max(n_test, 0.5) / expected)) <= bound


def test_threshold_fit_glr_and_round_trip():
    x = torch.randn(10, 2000, 2, 3, dtype=F64, generator=gen(15)) - 0.5
    fit = threshold_for_rate(x, 50.0, 200.0)
    assert fit.kind == "glr"
    text = json.dumps(fit.as_dict(), allow_nan=False)
    back = ThresholdFit.from_dict(json.loads(text))
    assert json.dumps(back.as_dict(), allow_nan=False) == text
    assert back.h == fit.h and np.array_equal(back.curve[1], fit.curve[1])
    line = fit.describe()
    assert "\n" not in line and line.startswith(f"glr h = {fit.h:.4g} nats") and f"{fit.alarms} alarms" in line
    assert ChangeParams(kind="glr").threshold_from(fit) == fit.h
    assert ChangeParams(kind="glr", threshold=3.0).threshold_from(None) == 3.0


# --------------------------------------------------------------------------------------------
# Siegmund's approximation
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("d,h", [(0.25, 3.0), (1.0, 3.0)])
def test_siegmund_against_monte_carlo(d, h):
    """Mean run length of M independent CUSUMs on N(-d/2, d) from 0 to the first S >= h, vs the
    approximation: within 4 Monte Carlo standard errors plus the approximation's own error on
    Gaussian walks (1 %, stated in arl0_siegmund's docstring for sigma <= 1 nat)."""
    mu, s2 = gaussian_shift_moments(d)
    M = 20000
    rng = np.random.default_rng(16)
    S, rl, alive, t = np.zeros(M), np.zeros(M), np.ones(M, dtype=bool), 0
    while alive.any():
        t += 1
        idx = np.nonzero(alive)[0]
        S[idx] = np.maximum(0.0, S[idx] + rng.normal(mu, math.sqrt(s2), idx.size))
        done = idx[S[idx] >= h]
        rl[done], alive[done] = t, False
    approx = arl0_siegmund(h, mu, s2)
    assert abs(approx - rl.mean()) <= 4 * rl.std() / math.sqrt(M) + 0.01 * approx
    assert math.isclose(siegmund_threshold(approx, mu, s2), h, rel_tol=1e-9)


def test_siegmund_helpers():
    h, s2 = 4.0, 1.0
    hp = h + change.OVERSHOOT
    assert math.isclose(arl0_siegmund(h, 1e-9, s2), hp * hp / s2, rel_tol=1e-6)  # mu -> 0: continuous
    assert arl0_siegmund(h, 0.0, s2) == hp * hp / s2
    mu1, _ = gaussian_shift_moments(2.0, faulty=True)
    assert mu1 == 1.0 and abs(arl0_siegmund(h, mu1, 2.0) - (h + change.OVERSHOOT * math.sqrt(2)) / mu1) < 1.0
    assert arl0_siegmund(h + 1, -0.5, 1.0) > arl0_siegmund(h, -0.5, 1.0)
    assert math.isinf(arl0_siegmund(1000.0, -1.0, 1.0))


# --------------------------------------------------------------------------------------------
# Config and refusals
# --------------------------------------------------------------------------------------------
def test_change_params_from_config():
    from omegaconf import OmegaConf

    assert ChangeParams() == ChangeParams.from_config(None) == ChangeParams.from_config({})
    p = ChangeParams.from_config(OmegaConf.create({"kind": "glr", "false_alarms_per_hour": 1, "threshold": None,
                                                   "reset_after_alarm": False}))
    assert (p.kind, p.false_alarms_per_hour, p.threshold, p.reset_after_alarm) == ("glr", 1.0, None, False)
    assert ChangeParams.from_config({"threshold": 7}).threshold == 7.0


@pytest.mark.parametrize("node,match", [
    ({"kind": "page"}, "decision.name must be one of cusum, glr; got 'page'"),
    ({"kind": 3}, "decision.name must be one of cusum, glr"),
    ({"false_alarms_per_hour": 0}, r"decision.false_alarms_per_hour must be > 0"),
    ({"false_alarms_per_hour": -1.0}, r"decision.false_alarms_per_hour must be > 0"),
    ({"false_alarms_per_hour": math.nan}, "decision.false_alarms_per_hour must be finite"),
    ({"false_alarms_per_hour": math.inf}, "decision.false_alarms_per_hour must be finite"),
    ({"false_alarms_per_hour": True}, "decision.false_alarms_per_hour must be a number"),
    ({"threshold": 0.0}, r"decision.threshold must be > 0"),
    ({"threshold": math.inf}, "decision.threshold must be finite"),
    ({"threshold": "high"}, "decision.threshold must be a number"),
    ({"reset_after_alarm": 1}, "decision.reset_after_alarm must be true or false"),
    ({"rate": 1.0}, "change.rate is not a key of change"),
])
def test_change_params_refusals(node, match):
    with pytest.raises(ValueError, match=match) as e:
        ChangeParams.from_config(node)
    one_line(e)


def test_threshold_from_refusals():
    with pytest.raises(ValueError, match="no threshold fit is stored") as e:
        ChangeParams().threshold_from(None)
    one_line(e)


def _nan_at(shape, where):
    x = torch.zeros(shape, dtype=F64) - 1.0
    x[where] = math.nan
    return x


@pytest.mark.parametrize("call,match", [
    (lambda: cusum_batch(_nan_at((2, 30, 3), (1, 17, 2)), 5.0), r"llr\[1, 17, 2\] is nan"),
    (lambda: cusum_batch(_nan_at((30, 3), (4, 0)), 5.0), r"llr\[4, 0\] is nan"),
    (lambda: glr_batch(_nan_at((2, 30, 3, 2), (0, 3, 1, 1)), 5.0), r"llr\[0, 3, 1, 1\] is nan"),
    (lambda: cusum_batch(torch.full((1, 5, 2), math.inf, dtype=F64), 5.0), r"llr\[0, 0, 0\] is inf"),
    (lambda: cusum_batch(torch.zeros(10, dtype=F64), 5.0),
     r"llr must be \(B, T, dof\) or \(T, dof\), got shape \(10,\)"),
    (lambda: cusum_batch(torch.zeros(1, 2, 3, 4, dtype=F64), 5.0), r"got shape \(1, 2, 3, 4\)"),
    (lambda: cusum_batch(torch.zeros(5, 0, dtype=F64), 5.0), r"got shape \(5, 0\)"),
    (lambda: glr_batch(torch.zeros(5, 3, dtype=F64), 5.0), r"llr must be \(B, T, dof, K\) or \(T, dof, K\)"),
    (lambda: cusum_batch(torch.zeros(5, 3, dtype=torch.int64), 5.0), "llr must be a real floating-point tensor"),
    (lambda: cusum_batch([[0.0]], 5.0), "llr must be a real floating-point tensor"),
    (lambda: cusum_batch(torch.zeros(5, 3, dtype=F64), [1.0, 2.0]), r"h must be one threshold or 3 \(one per joint\)"),
    (lambda: cusum_batch(torch.zeros(5, 3, dtype=F64), 0.0), "h must be > 0"),
    (lambda: cusum_batch(torch.zeros(5, 3, dtype=F64), [1.0, math.nan, 1.0]), r"h\[1\] must be finite"),
    (lambda: Cusum(-1.0), "h must be > 0"),
    (lambda: CusumStream(5.0, 0), r"dof must be an integer in \[1, 10000\]"),
    (lambda: GlrCusumStream(5.0, 3, 2).step(np.zeros(3)), r"llr row must have shape \(3, 2\), got \(3,\)"),
    (lambda: threshold_for_rate(torch.zeros(30, 3, dtype=F64), 100.0, 1.0), r"llr must be \(B, T, dof\) \(cusum\)"),
    (lambda: threshold_for_rate(_nan_at((2, 30, 3), (0, 5, 0)), 100.0, 1.0), r"llr\[0, 5, 0\] is nan"),
    (lambda: threshold_for_rate(torch.zeros(0, 30, 3, dtype=F64), 100.0, 1.0), "B >= 1 traces"),
    (lambda: threshold_for_rate(healthy(2, 100, 2, 1.0, 0), 0.0, 1.0), "sample_hz must be > 0"),
    (lambda: threshold_for_rate(healthy(2, 100, 2, 1.0, 0), 100.0, 0.0), "false_alarms_per_hour must be > 0"),
    (lambda: threshold_for_rate(healthy(2, 100, 2, 1.0, 0), 100.0, -2.0), "false_alarms_per_hour must be > 0"),
    (lambda: threshold_for_rate(healthy(2, 100, 2, 1.0, 0), 100.0, math.nan), "false_alarms_per_hour must be finite"),
    (lambda: threshold_for_rate(healthy(2, 100, 2, 1.0, 0), 100.0, 1e9), "an alarm every sample"),
    (lambda: threshold_for_rate(torch.full((2, 100, 2), -1.0, dtype=F64), 100.0, 1.0), "never make the statistic rise"),
    (lambda: threshold_for_rate(healthy(1, 20, 1, 1.0, 0), 100.0, 1.0), "simulate more healthy motion"),
    (lambda: renewal_alarm_counts(healthy(2, 100, 2, 1.0, 0), [1.0, 0.0]), "thresholds must be > 0"),
    (lambda: ThresholdFit.from_dict([1]), "a threshold fit must be a dict"),
    (lambda: ThresholdFit.from_dict({"version": 2}), r"threshold_fit.version must be an integer in 1..1"),
    (lambda: arl0_siegmund(-1.0, -0.5, 1.0), "h must be >= 0"),
    (lambda: arl0_siegmund(1.0, -0.5, 0.0), "sigma2 must be > 0"),
    (lambda: siegmund_threshold(1.0, -0.5, 1.0), "no threshold gives it"),
    (lambda: gaussian_shift_moments(0.0), "d must be > 0"),
    (lambda: joint_evidence(torch.ones(5, 4, dtype=F64)), r"llr\[\.\.\., 0\] must be 0"),
])
def test_refusals(call, match):
    with pytest.raises(ValueError, match=match) as e:
        call()
    one_line(e)


def test_threshold_fit_from_dict_refusals():
    fit = threshold_for_rate(healthy(10, 1000, 2, 1.0, seed=17), 100.0, 500.0)
    good = fit.as_dict()
    for key, value, match in [("h", -1.0, "threshold_fit.h must be > 0"), ("kind", "x", "threshold_fit.kind"),
                              ("extrapolated", 1, "threshold_fit.extrapolated"),
                              ("alarms", 1.5, "threshold_fit.alarms"),
                              ("rates", [1.0], "same length"), ("slope", "steep", "threshold_fit.slope")]:
        with pytest.raises(ValueError, match=match) as e:
            ThresholdFit.from_dict(good | {key: value})
        one_line(e)


def test_joint_evidence_drops_the_no_fault_column():
    llr = torch.randn(2, 7, 4, dtype=F64, generator=gen(18))
    llr[..., 0] = 0.0
    assert torch.equal(joint_evidence(llr), llr[..., 1:])
