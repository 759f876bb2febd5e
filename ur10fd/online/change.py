"""Sequential change detection (issue 22 item 2): Page's CUSUM and a discretised GLR on the
per-sample log-likelihood ratios of a ``fault_class`` model, with thresholds set from an
operator's false-alarm rate.

The stage
---------
The decision stage (:mod:`ur10fd.online.decision`) votes on per-sample posteriors. This stage
sums evidence instead. :meth:`ur10fd.io.checkpoint.Diagnoser.log_likelihood_ratios` gives, per
sample, the log-likelihood ratio (LLR, nats) of "joint j faulty" against "no fault" (its column
0, no fault against itself, is 0: :func:`joint_evidence` drops it). Without a fault each column
has a negative mean (minus a Kullback-Leibler divergence); after a fault on joint j, column j
has a positive mean. Page's CUSUM keeps one statistic per joint,

    S_j(t) = max(0, S_j(t - 1) + llr_j(t)),   S_j(-1) = 0,

and alarms at the first sample where some ``S_j(t) >= h_j``. It is the detector that minimises
the worst-case mean detection delay for a given mean time between false alarms (Lorden 1971,
Moustakides 1986). An alarm reports the joint (1-based: the largest statistic among the joints
that cross), the sample, the statistic, and the estimated onset: the sample after the one where
that statistic was last 0 (the maximum-likelihood change point given the alarm).
:class:`GlrCusum` handles a fault of unknown size: the evidence comes at K candidate sizes,
(..., T, dof, K). Its statistic is the maximum over k of the per-size CUSUMs (a discretised
form of Lai's GLR rule), and the size index that attains it is the estimated size.

Forms, and why they agree exactly
---------------------------------
:func:`cusum_batch` / :func:`glr_batch` (torch, a batch of traces) use the identity

    S(t) = C(t) - min(0, min_{s <= t} C(s)),   C(t) = llr(0) + ... + llr(t),

which holds exactly for the recursion. It needs only a cumulative sum and a running minimum,
with no Python loop over samples, all in float64. The running sum is restarted (rebased) every
:data:`REBASE_SAMPLES` samples at the statistic it has reached: ``C := S`` and the minimum
``:= 0``, which is the same identity started from ``S``. So ``|C|`` never grows with the
length of a run, and its rounding error stays that of a sum of at most ``REBASE_SAMPLES``
terms. The streaming forms (:class:`CusumStream`, :class:`GlrCusumStream`, NumPy, one sample
per :meth:`~CusumStream.step`) perform the same IEEE operations in the same order: ``c = c +
x``, ``m = min(m, c)``, ``s = c - m``, with the rebase at the same samples. torch's CPU
``cumsum`` is a sequential left-to-right float64 sum, and ``min`` rounds nothing. So the
streamed and batched statistics, alarms and onsets are bit for bit the same, and the tests
check them with ``==``. ``S == 0`` exactly when ``C`` is at its running minimum, so zeros,
and with them onsets, are exact too.

Latching. A streaming detector latches at its first alarm. It reports the alarm once (the
:meth:`~CusumStream.step` that fires returns it), keeps it in ``alarm``, freezes its
statistics, and returns None until :meth:`~CusumStream.reset` restarts the statistics from 0.
The sample clock (``index``) keeps counting. With ``ChangeParams.reset_after_alarm`` the monitor
calls ``reset()`` right after each alarm (renewal). That is the convention under which a false
alarm rate is fitted: a latched detector alarms at most once.

Clocks and units. Every index is a sample index on the detector's own clock: 0 is the first
sample of a batched trace, or the first ``step`` since a stream was built. Seconds appear
only in :func:`threshold_for_rate`, through ``sample_hz``. Thresholds and statistics are in
nats, the LLR's units.

Thresholds from a false-alarm rate
----------------------------------
:func:`threshold_for_rate` simulates the detector on healthy evidence with renewal (after an
alarm every statistic restarts from 0). The rate is alarms per hour of healthy motion, and the
fit picks the smallest h whose rate is at most the operator's. Counts are exact: a healthy
CUSUM is 0 most of the time, and between two samples where every statistic is 0 (one
*excursion*) the renewed and un-renewed detectors start from the same state. So only the
excursions whose peak reaches h need simulating (:func:`renewal_alarm_counts`). When the
asked rate is too low for the data to measure (fewer than :data:`MIN_MEASURED_ALARMS` alarms
expected), log(rate) is extrapolated linearly in h from the measured tail. The exact renewal
count is fitted as an exponential tail above a high level (CUSUM's ARL0 grows about
exponentially in h, Siegmund's approximation; for exact LLRs E[exp(llr)] = 1 without a fault,
so the rate falls about as exp(-h)). The fit says that it extrapolated, and gives the slope and
the standard error of the extrapolated log rate. :func:`arl0_siegmund` and
:func:`siegmund_threshold` are the analytic forms for i.i.d. Gaussian evidence (the ``bayes``
model: LLR ~ N(-d/2, d) without a fault).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterator, Optional, Union

import numpy as np
import torch

from ur10fd import _checks

F64 = torch.float64
#: The detectors (``decision.name``): ``cusum`` (a fault of known size) | ``glr`` (K candidate sizes).
KINDS = ("cusum", "glr")
#: The running sum is rebased to the statistic every this many samples (batched and streamed alike).
REBASE_SAMPLES = 4096
#: Siegmund's overshoot correction of a Gaussian random walk: h' = h + OVERSHOOT * sigma
#: (2 x 0.583, 0.583 = -zeta(1/2) / sqrt(2 pi)).
OVERSHOOT = 1.166
#: Below this many alarms expected in the healthy data at the asked rate, the rate is extrapolated.
MIN_MEASURED_ALARMS = 10
#: The tail fit starts at the level of the this-many-th highest excursion peak.
TAIL_EXCURSIONS = 400
#: The tail fit needs at least this many alarms above its start; with fewer, no extrapolation (refused).
MIN_TAIL_EXCURSIONS = 20
#: Thresholds of the tail fit's integral of the renewal count.
TAIL_GRID = 128
#: The measured curve starts at the level of this many highest excursion peaks (or twice the asked count).
CURVE_ALARMS = 1000
#: Thresholds per pass of the curve and of each refinement of the pick.
GRID = 48
#: Refinements of the pick's bracket (each divides it by GRID).
REFINE_ROUNDS = 4
#: The version of :meth:`ThresholdFit.as_dict` this ur10fd writes (it reads <= this one).
FIT_VERSION = 1


# --------------------------------------------------------------------------------------------
# Argument checks
# --------------------------------------------------------------------------------------------
def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return _checks.positive(name, value)


def _thresholds(h: Any, dof: int) -> np.ndarray:
    """(dof,) float64 thresholds (nats) from one value for every joint or one per joint."""
    if isinstance(h, torch.Tensor):
        h = h.detach().cpu().numpy()
    try:
        shape = np.shape(h)
    except ValueError:
        shape = None
    if shape == ():
        return np.full(dof, _positive("h", h))
    if shape != (dof,):
        raise ValueError(f"h must be one threshold or {dof} (one per joint), got {h!r}"[:300])
    return np.array([_positive(f"h[{j}]", v) for j, v in enumerate(np.asarray(h).tolist())], dtype=np.float64)


def _threshold_value(h: Any) -> Union[float, tuple]:
    """A detector's ``h`` checked without its dof: one number > 0, or a sequence of them."""
    if isinstance(h, torch.Tensor):
        h = h.detach().cpu().numpy()
    if np.ndim(h) == 0:
        return _positive("h", h)
    return tuple(float(v) for v in _thresholds(h, len(h)))


def _as_evidence(llr: Any, ndims: tuple, inner: int, shape: str, name: str = "llr") -> torch.Tensor:
    """``llr`` as a float64 CPU tensor of one of ``ndims`` dimensions whose last ``inner`` sizes
    (joints, sizes) are >= 1, every value finite; one-line refusals naming ``shape``."""
    if isinstance(llr, np.ndarray) and llr.dtype.kind == "f":
        llr = torch.from_numpy(llr)
    if not isinstance(llr, torch.Tensor) or not llr.dtype.is_floating_point or llr.is_complex():
        what = f"{llr.dtype}" if isinstance(llr, (torch.Tensor, np.ndarray)) else type(llr).__name__
        raise ValueError(f"{name} must be a real floating-point tensor {shape}, got {what}")
    if llr.ndim not in ndims or min(llr.shape[-inner:]) < 1:
        raise ValueError(f"{name} must be {shape}, got shape {tuple(llr.shape)}")
    x = llr.detach().to("cpu", F64)
    bad = ~torch.isfinite(x)
    if bool(bad.any()):
        where = tuple(int(i) for i in bad.nonzero()[0])
        raise ValueError(f"{name}{list(where)} is {float(x[where])}: every sample's llr must be finite "
                         "(a sample whose diagnosis failed carries no evidence: leave it out)")
    return x


def joint_evidence(llr: Any) -> torch.Tensor:
    """The joints' columns (..., N, dof) float64 of ``Diagnoser.log_likelihood_ratios``'s
    (..., N, dof + 1): column 0 (no fault against itself) dropped after checking that it is 0."""
    x = _as_evidence(llr, (2, 3), 1, "(N, dof + 1) or (B, N, dof + 1) with dof + 1 >= 2")
    if x.shape[-1] < 2:
        raise ValueError(f"llr must have dof + 1 >= 2 columns (no fault and each joint), got {x.shape[-1]}")
    if bool((x[..., 0] != 0).any()):
        raise ValueError("llr[..., 0] must be 0 (no fault against itself): not log_likelihood_ratios' output")
    return x[..., 1:]


# --------------------------------------------------------------------------------------------
# The statistic: the cumulative-sum identity, a chunk of REBASE_SAMPLES at a time
# --------------------------------------------------------------------------------------------
def _scan(x: torch.Tensor) -> Iterator[tuple[int, torch.Tensor]]:
    """(start, S (B, l, cols)) per chunk of :data:`REBASE_SAMPLES` samples of ``x`` (B, T, cols)
    float64: the CUSUM statistic by ``S = C - min(0, cummin C)``, ``C`` the running sum started
    at each chunk from the statistic carried into it."""
    B, T, cols = x.shape
    L = int(REBASE_SAMPLES)
    s = torch.zeros((B, cols), dtype=F64)
    for start in range(0, T, L):
        c = x[:, start:start + L].clone()
        c[:, 0] += s
        c = torch.cumsum(c, dim=1)
        m = torch.cummin(c, dim=1).values.clamp_(max=0.0)
        S = c.sub_(m)
        s = S[:, -1].clone()
        yield start, S


def _first_alarms(x: torch.Tensor, h: np.ndarray, path: bool) -> dict:
    """The first alarm of each trace of ``x`` (B, T, dof, K) float64 with thresholds ``h`` (dof,):
    see :func:`glr_batch`."""
    B, T, dof, K = x.shape
    hh = torch.from_numpy(h)
    out = {"alarm": torch.full((B,), -1, dtype=torch.int64), "joint": torch.zeros(B, dtype=torch.int64),
           "onset": torch.full((B,), -1, dtype=torch.int64), "statistic": torch.full((B,), math.nan, dtype=F64),
           "size": torch.full((B,), -1, dtype=torch.int64)}
    if path:
        _checks.check_memory(B * T, dof * 8, "the CUSUM path (B, T, dof)")
        out["path"] = torch.empty((B, T, dof), dtype=F64)
    last = torch.full((B, dof * K), -1, dtype=torch.int64)
    for start, S in _scan(x.reshape(B, T, dof * K)):
        l = S.shape[1]
        t = torch.arange(start, start + l)[None, :, None]
        lz = torch.maximum(torch.where(S == 0, t, -1).cummax(dim=1).values, last[:, None, :])
        last = lz[:, -1].clone()
        S4, lz4 = S.view(B, l, dof, K), lz.view(B, l, dof, K)
        G = S4.amax(-1)
        if path:
            out["path"][:, start:start + l] = G
        _record_alarms(out, start, S4, lz4, G, G >= hh)
        if not path and bool((out["alarm"] >= 0).all()):
            break
    return out


def _record_alarms(out: dict, start: int, S4, lz4, G, cross) -> None:
    """Fill ``out`` for the traces whose first alarm falls in this chunk."""
    hit = cross.any(-1)
    new = (out["alarm"] < 0) & hit.any(1)
    if not bool(new.any()):
        return
    b = new.nonzero()[:, 0]
    ti = hit[b].to(torch.int8).argmax(1)  # the first crossing (argmax: the first maximum)
    j = torch.where(cross[b, ti], G[b, ti], -math.inf).argmax(1)
    k = S4[b, ti, j].argmax(1)
    out["alarm"][b] = start + ti
    out["joint"][b] = j + 1
    out["size"][b] = k
    out["statistic"][b] = S4[b, ti, j, k]
    out["onset"][b] = lz4[b, ti, j, k] + 1


def _unbatch(out: dict, single: bool) -> dict:
    return {k: v[0] for k, v in out.items()} if single else out


def cusum_batch(llr: Any, h: Any, path: bool = False) -> dict:
    """Page's CUSUM on each trace of ``llr`` (B, T, dof) or (T, dof) (per-sample LLRs, nats; a
    trace's statistic starts at 0), thresholds ``h`` (one for every joint or (dof,)).

    Returns per trace (tensors (B,), or 0-d for a (T, dof) input): ``alarm`` the first alarm's
    sample index (-1: none), ``joint`` its joint (1-based, 0: none), ``onset`` the estimated
    change sample (-1: none), ``statistic`` the alarming statistic (nats, NaN: none); with
    ``path`` also ``path`` (B, T, dof) float64, the statistic at every sample (not renewed after
    an alarm). Equal bit for bit to :class:`CusumStream`."""
    x = _as_evidence(llr, (3, 2), 1, "(B, T, dof) or (T, dof)")
    single = x.ndim == 2
    x = x[None] if single else x
    out = _first_alarms(x[..., None], _thresholds(h, x.shape[-1]), path)
    del out["size"]
    return _unbatch(out, single)


def glr_batch(llr: Any, h: Any, path: bool = False) -> dict:
    """The discretised GLR (:class:`GlrCusum`) on each trace of ``llr`` (B, T, dof, K) or
    (T, dof, K), the LLRs at K candidate fault sizes: per (joint, size) a CUSUM, the joint's
    statistic the max over sizes. Returns :func:`cusum_batch`'s keys, plus ``size``, the index
    (0-based) of the candidate size that attains the alarming statistic (-1: none); ``path``
    (B, T, dof) is the max over sizes. Equal bit for bit to :class:`GlrCusumStream`."""
    x = _as_evidence(llr, (4, 3), 2, "(B, T, dof, K) or (T, dof, K)")
    single = x.ndim == 3
    x = x[None] if single else x
    return _unbatch(_first_alarms(x, _thresholds(h, x.shape[2]), path), single)


# --------------------------------------------------------------------------------------------
# Streaming: the same arithmetic one sample at a time
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Alarm:
    """One alarm. ``index``: the sample that alarmed. ``onset``: the estimated change sample (the
    one after the statistic was last 0). Both are on the detector's clock, in samples.
    ``joint``: 1-based. ``statistic``: nats. ``size``: the GLR's candidate-size index, None for
    a CUSUM."""

    index: int
    joint: int
    onset: int
    statistic: float
    size: Optional[int] = None

    @property
    def delay(self) -> int:
        """Samples from the estimated onset to the alarm."""
        return self.index - self.onset

    def as_dict(self) -> dict:
        return {"index": self.index, "joint": self.joint, "onset": self.onset, "statistic": self.statistic,
                "size": self.size}


class _Stream:
    """The statistics of (dof, K) CUSUMs, one sample per :meth:`_update`; see :class:`CusumStream`."""

    _glr = False

    def __init__(self, h: Any, dof: int, sizes: int):
        self.dof = _checks.integer("dof", dof, 1, 10_000)
        self.sizes = _checks.integer("sizes", sizes, 1, 10_000)
        self.h = _thresholds(h, self.dof)
        shape = (self.dof, self.sizes)
        self._c, self._m, self._s = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self._last = np.full(shape, -1, dtype=np.int64)
        self._ok, self._zero = np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
        self._g, self._cross = np.zeros(self.dof), np.zeros(self.dof, dtype=bool)
        self._rebase = int(REBASE_SAMPLES)
        self.index = 0  # samples stepped (or skipped) since construction: the detector's clock
        self.reset()

    def reset(self) -> None:
        """Restart every statistic from 0 at the next sample and clear the latch (the clock runs on)."""
        for a in (self._c, self._m, self._s, self._g):
            a[:] = 0.0
        self._last[:] = self.index - 1
        self._since = 0
        self.alarm: Optional[Alarm] = None

    def skip(self) -> None:
        """Advance the clock by one sample without evidence (a sample whose diagnosis failed):
        the statistics hold."""
        self.index += 1

    @property
    def statistic(self) -> np.ndarray:
        """(dof,) each joint's statistic after the last sample (max over sizes; a view)."""
        return self._g

    def _update(self, x: np.ndarray, shape: tuple) -> Optional[Alarm]:
        if x.shape != shape:
            raise ValueError(f"llr row must have shape {shape}, got {x.shape}")
        np.isfinite(x, out=self._ok.reshape(shape))
        if not self._ok.all():
            j = int(np.argmin(self._ok.reshape(-1)))
            raise ValueError(f"llr row {self.index} is not finite ({float(x.reshape(-1)[j])} in column {j}): "
                             "every sample's llr must be finite (a failed sample: skip() it)")
        t = self.index
        self.index += 1
        if self.alarm is not None:
            return None
        c, m, s = self._c, self._m, self._s
        np.add(c, x.reshape(c.shape), out=c)
        np.minimum(m, c, out=m)
        np.subtract(c, m, out=s)
        np.equal(s, 0.0, out=self._zero)
        np.copyto(self._last, t, where=self._zero)
        self._since += 1
        if self._since == self._rebase:  # C := S, min := 0 (as the batched form's chunks)
            c[:] = s
            m[:] = 0.0
            self._since = 0
        s.max(axis=1, out=self._g)
        np.greater_equal(self._g, self.h, out=self._cross)
        if not self._cross.any():
            return None
        j = int(np.argmax(np.where(self._cross, self._g, -np.inf)))
        k = int(np.argmax(s[j]))
        self.alarm = Alarm(t, j + 1, int(self._last[j, k]) + 1, float(s[j, k]), k if self._glr else None)
        return self.alarm


class CusumStream(_Stream):
    """Page's CUSUM per joint, one sample at a time (NumPy, no allocation per sample):
    ``step(llr_row (dof,))`` -> the :class:`Alarm` on the sample that alarms, else None. Latches
    at the first alarm until :meth:`reset` (see the module). A non-finite row is refused
    (``ValueError``; nothing changes, a caller may :meth:`skip` the sample and go on).
    Equal bit for bit to :func:`cusum_batch` on the same rows."""

    def __init__(self, h: Any, dof: int):
        super().__init__(h, dof, 1)

    def step(self, llr_row: Any) -> Optional[Alarm]:
        return self._update(np.asarray(llr_row, dtype=np.float64), (self.dof,))


class GlrCusumStream(_Stream):
    """The discretised GLR one sample at a time: ``step(llr_row (dof, K))``, the LLRs of the
    sample at K candidate sizes; the alarm's ``size`` is the candidate index. As
    :class:`CusumStream` otherwise; equal bit for bit to :func:`glr_batch`."""

    _glr = True

    def __init__(self, h: Any, dof: int, sizes: int):
        super().__init__(h, dof, sizes)

    def step(self, llr_row: Any) -> Optional[Alarm]:
        return self._update(np.asarray(llr_row, dtype=np.float64), (self.dof, self.sizes))


@dataclass(frozen=True)
class Cusum:
    """Page's CUSUM with threshold ``h`` (nats; one for every joint or one per joint):
    :meth:`batch` (:func:`cusum_batch`) and :meth:`stream` (:class:`CusumStream`)."""

    h: Union[float, tuple]

    def __post_init__(self):
        object.__setattr__(self, "h", _threshold_value(self.h))

    def batch(self, llr: Any, path: bool = False) -> dict:
        return cusum_batch(llr, self.h, path)

    def stream(self, dof: int) -> CusumStream:
        return CusumStream(self.h, dof)


@dataclass(frozen=True)
class GlrCusum:
    """The discretised GLR on evidence at K candidate sizes: the max over sizes of the per-size
    CUSUMs, threshold ``h`` (nats): :meth:`batch` (:func:`glr_batch`) and :meth:`stream`
    (:class:`GlrCusumStream`)."""

    h: Union[float, tuple]

    def __post_init__(self):
        object.__setattr__(self, "h", _threshold_value(self.h))

    def batch(self, llr: Any, path: bool = False) -> dict:
        return glr_batch(llr, self.h, path)

    def stream(self, dof: int, sizes: int) -> GlrCusumStream:
        return GlrCusumStream(self.h, dof, sizes)


# --------------------------------------------------------------------------------------------
# False alarms with renewal, exactly: excursion by excursion
# --------------------------------------------------------------------------------------------
def _healthy(llr: Any) -> tuple[torch.Tensor, str]:
    """(B, T, cols) float64 contiguous and the detector kind of healthy evidence (B, T, dof) or (B, T, dof, K)."""
    shape = "(B, T, dof) (cusum) or (B, T, dof, K) (glr)"
    x = _as_evidence(llr, (3, 4), 2 if getattr(llr, "ndim", 0) == 4 else 1, shape)
    if x.shape[0] < 1 or x.shape[1] < 1:
        raise ValueError(f"llr must be {shape} with B >= 1 traces of T >= 1 samples, got shape {tuple(x.shape)}")
    kind = "cusum" if x.ndim == 3 else "glr"
    return x.reshape(x.shape[0], x.shape[1], -1).contiguous(), kind


class _Excursions:
    """The excursions of a batch's un-renewed statistic ``Z(t) = max over columns of S(t)``: the
    maximal runs of samples with ``Z > 0``. At the sample before each one every statistic is 0,
    renewed or not (a renewed statistic never exceeds the un-renewed one), so the alarms with
    renewal at any h > 0 are those of the excursions simulated one by one from 0."""

    def __init__(self, x: torch.Tensor):
        B, T, cols = x.shape
        z = torch.empty((B, T), dtype=F64)
        for start, S in _scan(x):
            z[:, start:start + S.shape[1]] = S.amax(-1)
        pos = torch.zeros((B, T + 2), dtype=torch.int8)
        pos[:, 1:-1] = z > 0
        d = pos[:, 1:] - pos[:, :-1]
        sb, st = (d == 1).nonzero(as_tuple=True)
        _, et = (d == -1).nonzero(as_tuple=True)
        self.x = x.reshape(B * T, cols).numpy()
        self.start = (sb * T + st).numpy()
        self.length = (et - st).numpy()
        zf = z.reshape(-1).numpy()
        self.peak = np.maximum.reduceat(zf, self.start) if self.start.size else np.zeros(0)

    def counts(self, hs: Any) -> np.ndarray:
        """(G,) int64 alarms with renewal at each threshold of ``hs`` (G,) (all > 0)."""
        hs = np.asarray(hs, dtype=np.float64).reshape(-1)
        counts = np.zeros(hs.size, dtype=np.int64)
        sel = np.nonzero(self.peak >= hs.min())[0] if hs.size else np.zeros(0, dtype=np.int64)
        if not sel.size:
            return counts
        order = sel[np.argsort(-self.length[sel], kind="stable")]
        start, neg = self.start[order], -self.length[order]
        S = np.zeros((hs.size, order.size, self.x.shape[1]))
        for t in range(int(-neg[0])):
            n = int(np.searchsorted(neg, -t, side="left"))  # the excursions longer than t
            St = S[:, :n]
            np.add(St, self.x[start[:n] + t], out=St)
            np.maximum(St, 0.0, out=St)
            hit = St.max(axis=-1) >= hs[:, None]
            counts += hit.sum(axis=1)
            St[hit] = 0.0
        return counts


def renewal_alarm_counts(llr: Any, thresholds: Any) -> np.ndarray:
    """(G,) int64: how many alarms the detector gives on ``llr`` (B, T, dof) (CUSUM) or
    (B, T, dof, K) (GLR) at each threshold (nats, > 0; one for every joint) with renewal: after
    an alarm every statistic restarts from 0 at the next sample, and each trace starts from 0.
    Exact (excursion by excursion: see :class:`_Excursions`), equal to a
    :class:`CusumStream` reset after each alarm up to rounding at exact ties."""
    x, _ = _healthy(llr)
    if isinstance(thresholds, torch.Tensor):
        thresholds = thresholds.detach().cpu().numpy()
    hs = [_positive("thresholds", v) for v in np.asarray(thresholds, dtype=object).reshape(-1).tolist()]
    return _Excursions(x).counts(hs)


# --------------------------------------------------------------------------------------------
# A threshold from an operator's false-alarm rate
# --------------------------------------------------------------------------------------------
def _json_float(v: float) -> Optional[float]:
    return float(v) if math.isfinite(v) else None


@dataclass(frozen=True)
class ThresholdFit:
    """The threshold ``h`` (nats) fitted for ``false_alarms_per_hour`` on ``hours`` of healthy
    motion at ``sample_hz``, with renewal (:func:`threshold_for_rate`).

    ``alarms``: the alarms ``h`` gives on that data. ``estimated_rate``: the fit's false alarms
    per hour at ``h`` (measured ``alarms / hours``, or extrapolated), ``log_rate_se`` its log's
    standard error (Poisson counting, and the tail slope's when extrapolated). ``extrapolated``:
    the asked rate was below what the data measure. ``slope``: d log(rate) / dh (per nat) of the
    tail above ``tail_start``, fitted on the ``tail_alarms`` alarms above it (NaN / 0: too few).
    ``kind``: ``cusum`` or ``glr``. ``thresholds`` / ``rates``: the measured curve
    (:attr:`curve`)."""

    h: float
    false_alarms_per_hour: float
    sample_hz: float
    hours: float
    alarms: int
    estimated_rate: float
    log_rate_se: float
    extrapolated: bool
    slope: float
    tail_start: float
    tail_alarms: int
    kind: str
    thresholds: tuple
    rates: tuple

    @property
    def curve(self) -> tuple[np.ndarray, np.ndarray]:
        """(thresholds (G,) nats, measured false alarms per hour (G,)): the operating characteristic."""
        return np.asarray(self.thresholds, dtype=np.float64), np.asarray(self.rates, dtype=np.float64)

    def describe(self) -> str:
        """One line: h, the rate, how it was found."""
        how = (f"extrapolated along a tail slope of {self.slope:.3g} /nat" if self.extrapolated else "measured")
        return (f"{self.kind} h = {self.h:.4g} nats for {self.false_alarms_per_hour:g} false alarms/h ({how}; "
                f"{self.alarms} alarms in {self.hours:.3g} h of healthy motion at {self.sample_hz:g} Hz)")

    def as_dict(self) -> dict:
        """Plain JSON-able values (NaN as None), to store with a model; :meth:`from_dict` reads it."""
        out = {"version": FIT_VERSION, "kind": self.kind, "extrapolated": bool(self.extrapolated),
               "alarms": int(self.alarms), "tail_alarms": int(self.tail_alarms)}
        for k in ("h", "false_alarms_per_hour", "sample_hz", "hours", "estimated_rate", "log_rate_se", "slope",
                  "tail_start"):
            out[k] = _json_float(getattr(self, k))
        out["thresholds"] = [float(v) for v in self.thresholds]
        out["rates"] = [float(v) for v in self.rates]
        return out

    @classmethod
    def from_dict(cls, d: Any) -> "ThresholdFit":
        """:meth:`as_dict`'s output read back and checked; one-line ``ValueError`` otherwise."""
        if not isinstance(d, dict):
            raise ValueError(f"a threshold fit must be a dict, got {type(d).__name__}")
        v = d.get("version")
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= FIT_VERSION:
            raise ValueError(f"threshold_fit.version must be an integer in 1..{FIT_VERSION}, got {v!r}"[:300])
        num = {k: _positive(f"threshold_fit.{k}", d.get(k)) for k in ("h", "false_alarms_per_hour", "sample_hz",
                                                                       "hours")}
        opt = {k: _optional_float(f"threshold_fit.{k}", d.get(k)) for k in ("estimated_rate", "log_rate_se", "slope",
                                                                            "tail_start")}
        ints = {k: _checks.integer(f"threshold_fit.{k}", d.get(k), 0, 2 ** 62) for k in ("alarms", "tail_alarms")}
        kind = _checks.one_of("threshold_fit.kind", d.get("kind"), KINDS)
        if not isinstance(d.get("extrapolated"), bool):
            raise ValueError(f"threshold_fit.extrapolated must be true or false, got {d.get('extrapolated')!r}"[:300])
        th, rates = d.get("thresholds"), d.get("rates")
        if not isinstance(th, list) or not isinstance(rates, list) or len(th) != len(rates):
            raise ValueError("threshold_fit.thresholds and .rates must be two lists of the same length")
        th = tuple(_positive("threshold_fit.thresholds", t) for t in th)
        rates = tuple(_checks.non_negative("threshold_fit.rates", r) for r in rates)
        return cls(**num, **opt, **ints, kind=kind, extrapolated=d["extrapolated"], thresholds=th, rates=rates)


def _optional_float(name: str, v: Any) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool):
        raise ValueError(f"{name} must be a number or null, got {v!r}")
    return _checks.finite(name, v)


def _smallest(ex: _Excursions, thresholds: np.ndarray, counts: np.ndarray, target: float) -> float:
    """The smallest h with at most ``target`` alarms: the first of ``thresholds`` (ascending, the
    last giving none) that has, its bracket refined :data:`REFINE_ROUNDS` times (the count is
    non-increasing in h)."""
    for _ in range(REFINE_ROUNDS):
        i = int(np.nonzero(counts <= target)[0][0])
        lo = float(thresholds[i - 1]) if i else 0.0  # at h = 0 every sample alarms
        hi = float(thresholds[i])
        thresholds = lo + (hi - lo) * np.arange(1, GRID + 1) / GRID
        thresholds[-1] = hi
        counts = ex.counts(thresholds)
    return float(thresholds[int(np.nonzero(counts <= target)[0][0])])


def _tail(ex: _Excursions, peaks: np.ndarray, tail: int, top: float) -> Optional[tuple[float, float, int]]:
    """(u, slope, alarms just above u): the exponential tail of the false-alarm rate above the
    level ``u`` of the ``tail``-th highest excursion peak (descending ``peaks``), rate(h) =
    rate(u) exp(slope (h - u)). The slope is the maximum-likelihood one of exponentially
    distributed alarm levels, -1 / their mean exceedance of ``u``, that mean being
    ``integral_u^top N(h) dh / N(u)`` for the exact renewal count N (trapezoid rule on
    :data:`TAIL_GRID` thresholds; N = 0 above ``top``). It uses the renewed counts, not the
    excursion peaks: an excursion alarms more than once at lower levels, which makes N(h) fall
    faster than the peaks do. None with fewer than :data:`MIN_TAIL_EXCURSIONS` alarms above ``u``."""
    k = min(int(tail), peaks.size - 1)
    if k < MIN_TAIL_EXCURSIONS:
        return None
    u = float(peaks[k])
    grid = np.linspace(u, top, TAIL_GRID)
    grid[0] = np.nextafter(u, math.inf)
    n = ex.counts(grid).astype(np.float64)
    area = float(np.sum(0.5 * (n[1:] + n[:-1]) * np.diff(grid)))
    if n[0] < MIN_TAIL_EXCURSIONS or not area > 0:
        return None
    return u, -float(n[0]) / area, int(n[0])


def threshold_for_rate(healthy_llr: Any, sample_hz: float, false_alarms_per_hour: float,
                       tail: int = TAIL_EXCURSIONS) -> ThresholdFit:
    """The smallest threshold (nats, one for every joint) whose false-alarm rate on the healthy
    evidence ``healthy_llr`` (B, T, dof) (CUSUM) or (B, T, dof, K) (GLR), traces of T samples
    at ``sample_hz`` Hz, is at most ``false_alarms_per_hour``, with renewal (alarms per hour of
    healthy motion, each trace starting from 0).

    Measured: the smallest h with ``alarms <= rate x hours`` (exact counts:
    :func:`renewal_alarm_counts`), found on a grid refined :data:`REFINE_ROUNDS` times. When
    fewer than :data:`MIN_MEASURED_ALARMS` alarms are expected in the data at the asked rate,
    extrapolated: ``log(rate)`` linear in h above the level ``u`` of the ``tail``-th highest
    excursion peak, its slope the maximum-likelihood one of the renewed counts above ``u``
    (:func:`_tail`), solved for the asked rate. Its ``log_rate_se`` counts the Poisson error of
    the counts and the slope's, not a departure of the tail from the exponential form.
    One-line refusals: bad shapes, non-finite values, rates, or data that give no excursion (or
    too few to extrapolate)."""
    x, kind = _healthy(healthy_llr)
    hz = _positive("sample_hz", sample_hz)
    rate = _positive("false_alarms_per_hour", false_alarms_per_hour)
    B, T, _ = x.shape
    hours = B * T / hz / 3600.0
    target = rate * hours  # the alarms the asked rate allows in the data
    if target >= B * T:
        raise ValueError(f"false_alarms_per_hour={rate:g} asks for an alarm every sample or more at {hz:g} Hz")
    ex = _Excursions(x)
    if not ex.peak.size:
        raise ValueError("the healthy llr never make the statistic rise above 0: no false alarm at any threshold, "
                         "nothing to fit (check the evidence)")
    peaks = np.sort(ex.peak)[::-1]
    n_curve = min(peaks.size, max(CURVE_ALARMS, int(math.ceil(2 * target))))
    top = float(peaks[0]) * (1 + 1e-9) + 1e-9  # above every peak, and the simulation's rounding of it
    thresholds = np.linspace(peaks[n_curve - 1], top, GRID)
    counts = ex.counts(thresholds)
    fit = _tail(ex, peaks, tail, top)
    u, slope, n_u = fit if fit is not None else (math.nan, math.nan, 0)
    if target >= MIN_MEASURED_ALARMS:
        h = _smallest(ex, thresholds, counts, target)
        alarms = int(ex.counts([h])[0])
        est, se, extrapolated = alarms / hours, 1.0 / math.sqrt(max(alarms, 1)), False
    elif fit is None:
        raise ValueError(f"false_alarms_per_hour={rate:g} expects {target:.3g} alarms in the {hours:.3g} h of healthy "
                         f"motion (< {MIN_MEASURED_ALARMS}: extrapolation needed), and its statistic has only "
                         f"{peaks.size} excursions (>= {MIN_TAIL_EXCURSIONS + 1} needed): simulate more healthy motion")
    else:
        h = u + math.log(n_u / target) / -slope
        alarms = int(ex.counts([h])[0])
        est, extrapolated = rate, True
        se = math.sqrt((1.0 + ((h - u) * slope) ** 2) / n_u)
    return ThresholdFit(h, rate, hz, hours, alarms, est, se, extrapolated, slope, u, n_u, kind,
                        tuple(float(v) for v in thresholds), tuple(float(c) / hours for c in counts))


# --------------------------------------------------------------------------------------------
# Siegmund's approximation (i.i.d. Gaussian evidence)
# --------------------------------------------------------------------------------------------
def gaussian_shift_moments(d: float, faulty: bool = False) -> tuple[float, float]:
    """(mean, variance) of the per-sample LLR of a Gaussian mean shift whose squared Mahalanobis
    size is ``d`` (the ``bayes`` model): N(-d/2, d) without the fault, N(+d/2, d) with it."""
    d = _positive("d", d)
    return (0.5 * d if faulty else -0.5 * d), d


def arl0_siegmund(h: float, mu: float, sigma2: float) -> float:
    """Siegmund's approximation of the average run length (samples) of a CUSUM
    ``S = max(0, S + X)``, threshold ``h`` (nats), on i.i.d. Gaussian increments X of mean
    ``mu`` and variance ``sigma2``:

        ARL ~= (exp(x) - 1 - x) / (2 mu^2 / sigma2),  x = -2 mu h' / sigma2,  h' = h + 1.166 sigma

    (``h'^2 / sigma2`` at mu = 0), the overshoot over each boundary corrected by 0.583 sigma
    (D. Siegmund, *Sequential Analysis: Tests and Confidence Intervals*, Springer 1985, its
    corrected diffusion approximations; M. Basseville & I. Nikiforov, *Detection of Abrupt
    Changes: Theory and Application*, Prentice Hall 1993, ch. 5).
    With the no-fault mean (mu < 0) it is ARL0, the mean samples between false alarms of one
    statistic (``dof`` independent joints alarm about ``dof`` times as often); with the faulty
    mean (mu > 0), the mean delay. On Gaussian walks it is within about 1 % of a simulation for
    sigma <= 1 nat and h of a few nats, a few % for sigma ~ 1.5."""
    h = _checks.non_negative("h", h)
    mu = _checks.finite("mu", mu)
    s2 = _positive("sigma2", sigma2)
    hp = h + OVERSHOOT * math.sqrt(s2)
    if mu == 0.0:
        return hp * hp / s2
    x = -2.0 * mu * hp / s2
    if x > 700.0:
        return math.inf
    g = x * x * (0.5 + x / 6.0) if abs(x) < 1e-5 else math.expm1(x) - x
    return g / (2.0 * mu * mu / s2)


def siegmund_threshold(arl0_samples: float, mu: float, sigma2: float) -> float:
    """The threshold h >= 0 (nats) whose :func:`arl0_siegmund` is ``arl0_samples`` (the ARL
    increases with h: bisection to rounding). An operator's rate r per hour at f Hz is
    ``arl0_samples = 3600 f / r`` for the whole detector."""
    target = _positive("arl0_samples", arl0_samples)
    mu, s2 = _checks.finite("mu", mu), _positive("sigma2", sigma2)
    low = arl0_siegmund(0.0, mu, s2)
    if target <= low:
        raise ValueError(f"arl0_samples={target:g} is at or below the approximation's {low:.4g} samples at h = 0: "
                         "no threshold gives it")
    lo, hi = 0.0, 1.0
    while arl0_siegmund(hi, mu, s2) < target:
        lo, hi = hi, 2.0 * hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        lo, hi = (mid, hi) if arl0_siegmund(mid, mu, s2) < target else (lo, mid)
    return hi


# --------------------------------------------------------------------------------------------
# Config
# --------------------------------------------------------------------------------------------
@dataclass
class ChangeParams:
    """The change-detection stage's parameters (the config's ``change`` node).

    ``kind``: ``cusum`` (evidence at one fault size) or ``glr`` (at K candidate sizes).
    ``false_alarms_per_hour``: the operator's rate the threshold is fitted for
    (:func:`threshold_for_rate`; 0.125: one false alarm per 8 h shift). ``threshold``: a fixed h
    (nats) instead, or None to fit it. ``reset_after_alarm``: True, the detector restarts from 0
    after each alarm (renewal, the convention of the fitted rate); False, it latches until an
    operator resets it."""

    kind: str = "cusum"  # cusum | glr
    false_alarms_per_hour: float = 0.125  # the fitted threshold's false alarms per hour of healthy motion
    threshold: Optional[float] = None  # a fixed threshold (nats) > 0; null: fitted from the rate
    reset_after_alarm: bool = True  # restart after each alarm (renewal) | latch until reset

    KEYS = ("kind", "false_alarms_per_hour", "threshold", "reset_after_alarm")

    @classmethod
    def from_config(cls, node: Any) -> "ChangeParams":
        """From the ``change`` node (a mapping; missing keys: the defaults); checks every value."""
        if node is None:
            return cls()
        if not hasattr(node, "keys"):
            raise ValueError(f"change must be a mapping of {', '.join(cls.KEYS)}, got {type(node).__name__}")
        unknown = [str(k) for k in node.keys() if k not in cls.KEYS]
        if unknown:
            raise ValueError(f"change.{unknown[0]} is not a key of change: allowed {', '.join(cls.KEYS)}")
        return cls(**{k: node[k] for k in node.keys()})

    def __post_init__(self):
        if not isinstance(self.kind, str):
            raise ValueError(f"decision.name must be one of {', '.join(KINDS)}; got {self.kind!r}"[:300])
        _checks.one_of("decision.name", self.kind, KINDS)
        self.false_alarms_per_hour = _positive("decision.false_alarms_per_hour", self.false_alarms_per_hour)
        if self.threshold is not None:
            self.threshold = _positive("decision.threshold", self.threshold)
        if not isinstance(self.reset_after_alarm, bool):
            raise ValueError(f"decision.reset_after_alarm must be true or false, got {self.reset_after_alarm!r}"[:300])

    def threshold_from(self, fit: Optional[ThresholdFit]) -> float:
        """The threshold in force: ``threshold`` if set, else the fit's h (one-line refusal without
        one, or with a fit of another kind)."""
        if self.threshold is not None:
            return self.threshold
        if fit is None:
            raise ValueError("decision.threshold is null and no threshold fit is stored: fit one (threshold_for_rate) "
                             "or give decision.threshold")
        if fit.kind != self.kind:
            raise ValueError(f"the stored threshold fit is for decision.name={fit.kind}, not {self.kind}")
        return fit.h
