"""Fault-injection stage: commanded joint angles -> actual (faulted) joint angles.

A fault kind is a registered :class:`Fault` whose ``delta_deg(t_s, generator)`` is the angle
error in degrees added to every faulty joint at times ``t_s``. ``offset`` is the study's fault: a
constant offset plus an optional ``A sin(2 pi f t)`` disturbance, from ``onset_s`` on (it draws
nothing). ``range`` draws its size, sign and disturbance from ranges, per sample or per motion,
from the generator the plant passes in; ``drift`` is a slow ramp. ``multi`` is several faulty
joints at once, each with its own size (a *multi-joint* kind: it draws which joints are faulty
and one error per joint, :meth:`Fault.joint_delta_deg`).

A *motion* is one call of the plant (:meth:`ur10fd.sim.plant.Plant.run`, ``along`` or ``draw``,
hence one ``delta_deg`` call): ``range`` with ``per: motion`` draws once per call, the same fault
for every row of it (every class of ``along``, every sample of one on-the-fly chunk).

Labels: 0 = no fault, j = joint j (1-based) faulty. Several faulty joints at once are a boolean
mask (..., dof); a single-label class exists only where at most one joint is faulty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence, Union

import torch

from ur10fd import _checks
from ur10fd.registry import Registry

FAULT_KINDS: Registry = Registry("fault kind")


def _onset(onset_s: float) -> str:
    return f", from {onset_s:g} s" if onset_s > 0 else ""


def _span(lo_hi, unit: str) -> str:
    lo, hi = lo_hi
    return f"{lo:g} {unit}" if lo == hi else f"{lo:g}..{hi:g} {unit}"


class Fault:
    """Base of a fault kind: ``delta_deg(t_s, generator)`` is the angle error (degrees, t_s's
    shape, float64) added to every faulty joint; it is zero before ``onset_s``. A kind that draws
    random numbers draws them from ``generator`` (None: torch's global generator).

    A *multi-joint* kind (``multi_joint = True``, e.g. ``multi``) gives each faulty joint its own
    error instead: ``joint_delta_deg(t_s, mask, generator)`` (..., dof), and it draws which joints
    are faulty itself (``draw_masks``) where the plant draws samples (:meth:`Plant.draw`)."""

    onset_s: float = 0.0
    #: True for a kind with one error per joint (``joint_delta_deg``, ``draw_masks``).
    multi_joint = False

    def check_dof(self, dof: int) -> None:
        """Refuse (one line) an arm this fault cannot act on; the plant calls it. Default: any arm."""

    def delta_deg(self, t_s: torch.Tensor, generator: Optional[torch.Generator] = None) -> torch.Tensor:
        raise NotImplementedError

    def active(self, t_s: torch.Tensor) -> torch.Tensor:
        """(...) bool: the fault acts at t_s (t >= onset)."""
        return t_s >= self.onset_s

    @property
    def is_null(self) -> bool:
        """True if the fault never moves a joint (a faulty class would equal no fault)."""
        return False

    @property
    def highest_hz(self) -> float:
        """The highest frequency in the fault's signal, Hz (must stay below the sampling Nyquist rate)."""
        return 0.0

    def describe(self) -> str:
        """One short phrase for closing lines and tables."""
        return type(self).__name__.lower()


@FAULT_KINDS.register("offset")
@dataclass(frozen=True)
class Offset(Fault):
    """The study's fault: a constant ``offset_deg`` plus an optional ``amplitude_deg``
    ``sin(2 pi disturbance_hz t)``, from ``onset_s`` on."""

    offset_deg: float = 0.5
    amplitude_deg: float = 0.0
    disturbance_hz: float = 1.0
    onset_s: float = 0.0

    def __post_init__(self):
        _checks.finite("offset_deg", self.offset_deg)
        _checks.non_negative("amplitude_deg", self.amplitude_deg)
        _checks.non_negative("disturbance_hz", self.disturbance_hz)
        _checks.non_negative("onset_s", self.onset_s)

    @property
    def kind(self) -> str:
        return "offset"

    @property
    def is_null(self) -> bool:
        return self.offset_deg == 0.0 and self.amplitude_deg == 0.0

    @property
    def highest_hz(self) -> float:
        return self.disturbance_hz if self.amplitude_deg > 0 else 0.0

    def describe(self) -> str:
        dist = f" + {self.amplitude_deg:g} deg sin(2 pi {self.disturbance_hz:g} Hz t)" if self.amplitude_deg > 0 else ""
        return f"{self.offset_deg:g} deg{dist}{_onset(self.onset_s)}"

    def delta_deg(self, t_s: torch.Tensor, generator: Optional[torch.Generator] = None) -> torch.Tensor:
        t = t_s.to(torch.float64)  # draws nothing: the generator is untouched
        if self.amplitude_deg == 0.0:  # the common case, on the on-the-fly generator's hot path
            delta = torch.full_like(t, self.offset_deg)
        else:
            delta = self.offset_deg + self.amplitude_deg * torch.sin(2 * math.pi * self.disturbance_hz * t)
        return delta if self.onset_s <= 0.0 else torch.where(t >= self.onset_s, delta, torch.zeros_like(delta))


def _bounds(name: str, value, maximum: float = math.inf) -> tuple[float, float]:
    """A ``[lo, hi]`` range of finite numbers in [0, maximum] with lo <= hi (one line naming ``name``)."""
    if (isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 2
            or any(isinstance(v, bool) for v in value)):
        raise ValueError(f"{name} must be a range [lo, hi] of two numbers, got {value!r}")
    lo, hi = (_checks.finite(name, v) for v in value)
    if lo < 0:
        raise ValueError(f"{name} must be >= 0 at both ends, got {list(value)!r}")
    if hi > maximum:
        raise ValueError(f"{name} must be <= {maximum:g} at both ends, got {list(value)!r}")
    if lo > hi:
        raise ValueError(f"{name} must have lo <= hi, got {list(value)!r}")
    return lo, hi


def _uniform(lo: float, hi: float, shape, generator) -> Union[float, torch.Tensor]:
    """``lo`` itself if the range is one value (nothing drawn), else uniform draws in [lo, hi)."""
    if lo == hi:
        return lo
    return lo + (hi - lo) * torch.rand(shape, generator=generator, dtype=torch.float64)


@FAULT_KINDS.register("range")
@dataclass(frozen=True)
class Range(Fault):
    """A fault whose size and sign are drawn: per sample (``per: sample``, one draw per element of
    ``t_s``) or per motion (``per: motion``, one draw per ``delta_deg`` call, i.e. per plant call).

    ``delta = sign * size + A sin(2 pi f t)`` from ``onset_s`` on, with ``size`` in
    ``size_deg = [lo, hi]`` (``distribution``: ``log_uniform``, needs lo > 0, or ``uniform``; lo ==
    hi is a fixed size), ``sign``: ``both`` (+ or - with probability 1/2 each), ``positive`` or
    ``negative``, ``A`` uniform in ``amplitude_deg = [lo, hi]`` and ``f`` uniform in
    ``disturbance_hz = [lo, hi]``. Sizes and amplitudes are at most 90 deg (as ``fault_deg``). A
    range of one value draws nothing. Draw order: size, sign, amplitude, frequency (each only if
    it is random), in float64.

    Labels are the faulty joints, whatever the draw: with ``size_deg`` lo = 0 (``uniform``) a
    sample may carry a fault of (nearly) zero size and still be labelled faulty, as the study's
    disturbance is at its zero crossings; such samples cannot be told from healthy ones.
    """

    size_deg: Sequence[float] = (0.1, 1.0)
    distribution: str = "log_uniform"  # log_uniform | uniform (of the size; A and f are uniform)
    sign: str = "both"  # both | positive | negative
    per: str = "sample"  # sample | motion (one draw per plant call)
    amplitude_deg: Sequence[float] = (0.0, 0.0)
    disturbance_hz: Sequence[float] = (1.0, 1.0)
    onset_s: float = 0.0

    def __post_init__(self):
        _checks.one_of("distribution", self.distribution, ("log_uniform", "uniform"))
        _checks.one_of("sign", self.sign, ("both", "positive", "negative"))
        _checks.one_of("per", self.per, ("sample", "motion"))
        size = _bounds("size_deg", self.size_deg, 90.0)
        if self.distribution == "log_uniform" and size[0] <= 0:
            raise ValueError(f"size_deg must be > 0 at both ends for distribution=log_uniform, got {list(size)!r} "
                             "(use distribution=uniform for a range from 0)")
        object.__setattr__(self, "size_deg", size)
        object.__setattr__(self, "amplitude_deg", _bounds("amplitude_deg", self.amplitude_deg, 90.0))
        object.__setattr__(self, "disturbance_hz", _bounds("disturbance_hz", self.disturbance_hz))
        object.__setattr__(self, "onset_s", _checks.non_negative("onset_s", self.onset_s))

    @property
    def kind(self) -> str:
        return "range"

    @property
    def _moves_by_disturbance(self) -> bool:
        return self.amplitude_deg[1] > 0 and self.disturbance_hz[1] > 0

    @property
    def is_null(self) -> bool:
        return self.size_deg[1] == 0.0 and not self._moves_by_disturbance

    @property
    def highest_hz(self) -> float:
        return self.disturbance_hz[1] if self.amplitude_deg[1] > 0 else 0.0

    def describe(self) -> str:
        sign = {"both": "+-", "positive": "+", "negative": "-"}[self.sign]
        size = _span(self.size_deg, "deg") + ("" if self.size_deg[0] == self.size_deg[1] else f" {self.distribution}")
        dist = (f" + A sin(2 pi f t), A {_span(self.amplitude_deg, 'deg')}, f {_span(self.disturbance_hz, 'Hz')}"
                if self.amplitude_deg[1] > 0 else "")
        return f"{sign}{size} per {self.per}{dist}{_onset(self.onset_s)}"

    def delta_deg(self, t_s: torch.Tensor, generator: Optional[torch.Generator] = None) -> torch.Tensor:
        t = t_s.to(torch.float64)
        shape = t.shape if self.per == "sample" else ()
        lo, hi = self.size_deg
        if self.distribution == "log_uniform" and lo != hi:
            size = torch.exp(_uniform(math.log(lo), math.log(hi), shape, generator)).clamp(lo, hi)
        else:
            size = _uniform(lo, hi, shape, generator)
        if self.sign == "both":
            size = size * (torch.randint(0, 2, shape, generator=generator, dtype=torch.float64) * 2 - 1)
        elif self.sign == "negative":
            size = -size
        delta = torch.zeros_like(t) + size
        if self.amplitude_deg[1] > 0:
            amp = _uniform(*self.amplitude_deg, shape, generator)
            hz = _uniform(*self.disturbance_hz, shape, generator)
            delta = delta + amp * torch.sin(2 * math.pi * hz * t)
        return delta if self.onset_s <= 0.0 else torch.where(t >= self.onset_s, delta, torch.zeros_like(delta))


@FAULT_KINDS.register("drift")
@dataclass(frozen=True)
class Drift(Fault):
    """A slow ramp from ``onset_s`` on: ``delta = offset_deg + rate_deg_s * (t - onset_s)``, its
    magnitude capped at ``|max_deg|`` (0: no cap). Each of the three at most 90 (deg, deg/s) in
    magnitude. Draws nothing."""

    offset_deg: float = 0.0
    rate_deg_s: float = 0.1
    max_deg: float = 0.0
    onset_s: float = 0.0

    def __post_init__(self):
        for name in ("offset_deg", "rate_deg_s", "max_deg"):
            v = _checks.finite(name, getattr(self, name))
            if abs(v) > 90:
                raise ValueError(f"{name} must be at most 90 in magnitude, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "onset_s", _checks.non_negative("onset_s", self.onset_s))

    @property
    def kind(self) -> str:
        return "drift"

    @property
    def is_null(self) -> bool:
        return self.offset_deg == 0.0 and self.rate_deg_s == 0.0

    def describe(self) -> str:
        cap = f", capped at {abs(self.max_deg):g} deg" if self.max_deg else ""
        return f"{self.offset_deg:g} deg + {self.rate_deg_s:g} deg/s ramp{cap}{_onset(self.onset_s)}"

    def delta_deg(self, t_s: torch.Tensor, generator: Optional[torch.Generator] = None) -> torch.Tensor:
        t = t_s.to(torch.float64)
        delta = self.offset_deg + self.rate_deg_s * (t - self.onset_s)
        if self.max_deg != 0.0:
            cap = abs(self.max_deg)
            delta = delta.clamp(-cap, cap)
        return torch.where(t >= self.onset_s, delta, torch.zeros_like(delta))


_probabilities = _checks.probabilities  # the one probability-list check (ur10fd._checks)


#: The most faulty joints ``multi`` may draw at once (the length of ``n_faulty_probs`` minus one).
MAX_FAULTY_JOINTS = 64


@FAULT_KINDS.register("multi")
@dataclass(frozen=True)
class Multi(Fault):
    """Several faulty joints at once, each with its own size: ``n_faulty_probs = [p0, p1, ...,
    pK]`` is the distribution of the number of faulty joints (0..K, K <= the arm's dof), the
    joints themselves uniform among the subsets of that size; each faulty joint's error is
    ``sign * size`` with ``size_deg``, ``distribution`` and ``sign`` as :class:`Range`'s, drawn
    per sample (``per: sample``: every sample and joint its own) or per motion (``per: motion``:
    one size per joint per plant call, shared by every row of it), from ``onset_s`` on.

    Draw order: the masks (:meth:`draw_masks`, only where the plant draws samples: a uniform
    number per sample for the count, then a uniform number per joint for the subset), then the
    sizes (:meth:`joint_delta_deg`: one :class:`Range` draw, size then sign, over (N, dof) or
    (dof,), every joint drawn whether faulty or not). :meth:`Plant.along` and :meth:`Plant.run`
    take the masks given (several True entries each, e.g. :func:`subset_masks`), so a caller
    with one fault per motion draws ``draw_masks(1, dof, g)`` per motion.
    """

    n_faulty_probs: Sequence[float] = (0.25, 0.25, 0.25, 0.25)
    size_deg: Sequence[float] = (0.1, 1.0)
    distribution: str = "log_uniform"  # log_uniform | uniform
    sign: str = "both"  # both | positive | negative
    per: str = "sample"  # sample | motion (one size per joint per plant call)
    onset_s: float = 0.0

    multi_joint = True

    def __post_init__(self):
        object.__setattr__(self, "n_faulty_probs",
                           _probabilities("n_faulty_probs", self.n_faulty_probs, MAX_FAULTY_JOINTS + 1))
        _checks.one_of("per", self.per, ("sample", "motion"))
        sizes = Range(size_deg=self.size_deg, distribution=self.distribution, sign=self.sign)  # its checks
        object.__setattr__(self, "size_deg", sizes.size_deg)
        object.__setattr__(self, "onset_s", _checks.non_negative("onset_s", self.onset_s))

    @property
    def kind(self) -> str:
        return "multi"

    @property
    def max_joints(self) -> int:
        """The most joints faulty at once (K)."""
        return len(self.n_faulty_probs) - 1

    @property
    def is_null(self) -> bool:
        return self.n_faulty_probs[0] >= 1.0 - 1e-12 or self.size_deg[1] == 0.0

    def describe(self) -> str:
        sign = {"both": "+-", "positive": "+", "negative": "-"}[self.sign]
        size = _span(self.size_deg, "deg") + ("" if self.size_deg[0] == self.size_deg[1] else f" {self.distribution}")
        counts = "/".join(f"{p:g}" for p in self.n_faulty_probs)
        return (f"0..{self.max_joints} faulty joints (p {counts}), each {sign}{size} per {self.per}"
                f"{_onset(self.onset_s)}")

    def check_dof(self, dof: int) -> None:
        if self.max_joints > dof:
            raise ValueError(f"fault.n_faulty_probs gives up to {self.max_joints} faulty joints but the arm has {dof} "
                             f"joints: give at most {dof + 1} probabilities")

    def draw_masks(self, n: int, dof: int, generator: Optional[torch.Generator] = None) -> torch.Tensor:
        """(n, dof) bool: n faulty-joint subsets, the count drawn from ``n_faulty_probs`` (inverse
        CDF of one uniform number per row), the joints uniformly among the subsets of that count
        (the count lowest of dof uniform numbers per row)."""
        self.check_dof(dof)
        p = torch.tensor(self.n_faulty_probs, dtype=torch.float64)
        cdf = torch.cumsum(p / p.sum(), 0)
        u = torch.rand(n, generator=generator, dtype=torch.float64)
        count = torch.searchsorted(cdf, u, right=True).clamp(max=self.max_joints)  # p_k = 0: never k
        order = torch.rand(n, dof, generator=generator, dtype=torch.float64).argsort(dim=1)
        chosen = torch.arange(dof).expand(n, dof) < count[:, None]  # rank r < count: faulty
        return torch.zeros(n, dof, dtype=torch.bool).scatter_(1, order, chosen)

    def joint_delta_deg(self, t_s: torch.Tensor, mask: torch.Tensor,
                        generator: Optional[torch.Generator] = None) -> torch.Tensor:
        """(..., dof) float64: each joint's angle error at ``t_s`` (...), zero on the joints
        ``mask`` (broadcastable to (..., dof)) says are healthy and before the onset."""
        t = t_s.to(torch.float64)
        dof = mask.shape[-1]
        shape = (*t.shape, dof) if self.per == "sample" else (dof,)
        sizes = Range(size_deg=self.size_deg, distribution=self.distribution, sign=self.sign, per="sample")
        delta = sizes.delta_deg(torch.zeros(shape, dtype=torch.float64), generator).expand(*t.shape, dof)
        acts = mask if self.onset_s <= 0.0 else mask & (t >= self.onset_s)[..., None]
        return torch.where(acts, delta, torch.zeros((), dtype=torch.float64))

    def delta_deg(self, t_s: torch.Tensor, generator: Optional[torch.Generator] = None) -> torch.Tensor:
        raise ValueError("fault kind multi gives every faulty joint its own size: use joint_delta_deg(t_s, mask, "
                         "generator) (ur10fd.sim.faults.inject does)")


#: The study's fault under the name the first releases used.
FaultSpec = Offset


def make_fault(kind: str = "offset", **params) -> Fault:
    """A registered fault kind by name with its parameters (one-line ``ValueError`` otherwise)."""
    return FAULT_KINDS.build(kind, **params)


JointsLike = Union[int, Sequence[int], torch.Tensor]


def joint_mask(joints: JointsLike, dof: int) -> torch.Tensor:
    """Faulty joints -> bool mask (dof,). ``joints``: 0 for no fault, a 1-based joint number, or a
    list of them (several faulty joints at once)."""
    if isinstance(joints, torch.Tensor):
        joints = joints.tolist()
    items = list(joints) if isinstance(joints, (list, tuple)) else [joints]
    mask = torch.zeros(dof, dtype=torch.bool)
    for j in items:
        if isinstance(j, bool) or not isinstance(j, int) or not 0 <= j <= dof or (j == 0 and len(items) > 1):
            raise ValueError(f"joint must be in 1..{dof} (or 0 alone for no fault), got {j!r}")
        if j:
            mask[j - 1] = True
    return mask


def class_masks(dof: int, classes: Optional[Sequence[int]] = None) -> torch.Tensor:
    """(C, dof) bool: the faulty-joint mask of each single-fault class (default: 0 = no fault,
    then joints 1..dof)."""
    return torch.stack([joint_mask(int(c), dof) for c in (range(dof + 1) if classes is None else classes)])


def subset_masks(dof: int, max_faulty: int) -> torch.Tensor:
    """(S, dof) bool: every subset of at most ``max_faulty`` faulty joints, by size (none first),
    then in lexicographic order of the joints (``itertools.combinations``): for max_faulty = 1 the
    single-fault classes of :func:`class_masks`."""
    from itertools import combinations

    max_faulty = _checks.integer("max_faulty", max_faulty, 0, dof)
    rows = [torch.zeros(dof, dtype=torch.bool)]
    for k in range(1, max_faulty + 1):
        for joints in combinations(range(dof), k):
            m = torch.zeros(dof, dtype=torch.bool)
            m[list(joints)] = True
            rows.append(m)
    return torch.stack(rows)


def label_from_mask(mask: torch.Tensor) -> torch.Tensor:
    """Single-label class of a (..., dof) mask: 0 if no joint is faulty, else the 1-based joint.
    Raises if any row has several faulty joints (that task is multi-label)."""
    count = mask.sum(-1)
    if (count > 1).any():
        raise ValueError("several faulty joints in one sample: use a multi-label task")
    return torch.where(count == 0, 0, mask.to(torch.int64).argmax(-1) + 1).to(torch.int64)


def inject(q_rad: torch.Tensor, t_s: torch.Tensor, mask: torch.Tensor, fault: Fault,
           generator: Optional[torch.Generator] = None) -> torch.Tensor:
    """Add the fault to the faulty joints, elementwise over any leading dimensions.

    q_rad: (..., dof) commanded angles, radians; t_s: seconds, broadcastable to q_rad.shape[:-1];
    mask: bool, broadcastable to q_rad.shape, True on faulty joints; ``generator``: the fault's
    random draws (one ``delta_deg`` call: one motion). Returns the actual angles.
    """
    if q_rad.shape[-1] != mask.shape[-1]:
        raise ValueError(f"mask has {mask.shape[-1]} joints but q_rad has {q_rad.shape[-1]}")
    if fault.multi_joint:  # each joint its own error
        return q_rad + torch.deg2rad(fault.joint_delta_deg(t_s, mask, generator)).to(q_rad.dtype) * mask.to(q_rad.dtype)
    delta_rad = torch.deg2rad(fault.delta_deg(t_s, generator)).to(q_rad.dtype)
    return q_rad + delta_rad[..., None] * mask.to(q_rad.dtype)

