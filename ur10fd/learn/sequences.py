"""Causal window data for the sequence models (:mod:`ur10fd.learn.sequence`).

A *motion* is one run of the plant along a trajectory with one fault held for the whole run (or
from an onset on); a *window* is ``T`` consecutive samples of one motion, (T, F), never spanning
two. A sequence model's output at step k of a window sees samples ``start .. start + k`` of its
motion and nothing after.

- :func:`motion_windows`: every window of a set of motions (``(M, N, F)`` or a list of
  ``(N_m, F)``), with their targets, motion and start;
- :func:`split_motions`: train / validation / test *motion* indices from a seed (optionally
  stratified by each motion's class), so no window of a test motion is seen in training;
- :func:`plant_motions`: a fixed set of motions from a plant (fresh random motions, or one
  trajectory many times), one plant call per motion, balanced classes; :func:`plant_runs`: every
  motion once per class (or faulty-joint subset), :func:`time_blocks`: one long motion's runs cut
  into stretches of time, :func:`group_parts`: their split by motion (stretch);
- :func:`stack_motions`: whole motions as one padded batch (validation / test of a causal model);
- :class:`FixedWindows`: batches of windows of fixed motions, seeded shuffling;
- :class:`OnTheFlyWindows`: fresh windows every batch, each on a fresh motion, through the plant
  and the features and the fitted scaler.

Both sources have the batch sources' interface (:class:`ur10fd.learn.data.BatchSource`):
iterating yields one epoch of ``(X (B, T, F) float32, Y (B, T) or (B, T, ...))``, ``len`` is the
batches per epoch, ``state_dict`` / ``load_state_dict`` resume exactly, at any batch boundary (an
epoch cut short by a checkpoint continues where it stopped; between epochs the state is the
generator's alone, as for the per-sample sources).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Iterator, Optional, Sequence, Union

import torch

from ur10fd import _checks
from ur10fd.learn.data import BatchSource, _fresh_motion, class_names, stratified_split
from ur10fd.learn.features import get_features
from ur10fd.learn.normalisation import Scaler
from ur10fd.sim.faults import label_from_mask
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import Trajectory

MotionsLike = Union[torch.Tensor, Sequence[torch.Tensor]]

#: The longest window (samples), as :func:`ur10fd.learn.windows.check_window`.
MAX_WINDOW = 100_000
#: The most motions :func:`plant_motions` makes in one call.
MAX_MOTIONS = 1_000_000
#: The most samples (batch_size x window) one batch of :class:`OnTheFlyWindows` may hold.
MAX_BATCH_SAMPLES = 2 ** 22


# --------------------------------------------------------------------------------------------
# Motions and their windows
# --------------------------------------------------------------------------------------------
def as_motions(X: MotionsLike, what: str = "X", trailing: Optional[int] = None) -> list[torch.Tensor]:
    """``(M, N, ...)`` or a list of ``(N_m, ...)`` -> a list of M tensors, one per motion. With
    ``trailing``: each motion must be ``(N_m, trailing)`` (features)."""
    if isinstance(X, torch.Tensor):
        if X.ndim < 2:
            raise ValueError(f"{what} must be (motions, samples, ...) or a list of (samples, ...) per motion, "
                             f"got shape {tuple(X.shape)}")
        items = list(X.unbind(0))
    elif isinstance(X, (list, tuple)):
        items = list(X)
        if not items:
            raise ValueError(f"{what} holds no motion")
        if not all(isinstance(x, torch.Tensor) and x.ndim >= 1 for x in items):
            raise ValueError(f"{what} must be a list of tensors (samples, ...), one per motion")
    else:
        raise ValueError(f"{what} must be a tensor (motions, samples, ...) or a list of tensors, "
                         f"got {type(X).__name__}")
    if not items:
        raise ValueError(f"{what} holds no motion")
    tail = items[0].shape[1:]
    for m, x in enumerate(items):
        if x.shape[1:] != tail:
            raise ValueError(f"{what}: motion {m} has samples of shape {tuple(x.shape[1:])} but motion 0 "
                             f"{tuple(tail)}")
    if trailing is not None and (len(tail) != 1 or tail[0] != trailing):
        raise ValueError(f"{what} must hold (samples, {trailing}) per motion, got samples of shape {tuple(tail)}")
    return items


def _window(window) -> int:
    return _checks.integer("window", window, 1, MAX_WINDOW)


def window_starts(lengths: Sequence[int], window: int, stride: int = 1,
                  motions: Optional[Sequence[int]] = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Every window of ``window`` samples, ``stride`` apart, inside each motion of ``lengths``
    (only ``motions``, if given, in that order): ``(motion (B,), start (B,))`` int64. A motion
    shorter than the window gives none."""
    window = _window(window)
    stride = _checks.integer("stride", stride, 1, MAX_WINDOW)
    lengths = [int(n) for n in lengths]
    idx = range(len(lengths)) if motions is None else _motion_indices(motions, len(lengths))
    ms, ss = [], []
    for m in idx:
        starts = torch.arange(0, max(lengths[m] - window + 1, 0), stride, dtype=torch.int64)
        ms.append(torch.full_like(starts, m))
        ss.append(starts)
    if not ms:
        return torch.empty(0, dtype=torch.int64), torch.empty(0, dtype=torch.int64)
    return torch.cat(ms), torch.cat(ss)


def _motion_indices(motions, n: int) -> list[int]:
    if isinstance(motions, torch.Tensor):
        motions = motions.flatten().tolist()
    out = []
    for m in motions:
        if isinstance(m, bool) or not isinstance(m, int) or not 0 <= m < n:
            raise ValueError(f"motions must be indices in [0, {n}), got {m!r}")
        out.append(m)
    return out


@dataclass
class Windows:
    """Windows cut from motions: X (B, T, F); Y (B, T, ...) or None; the motion (B,) and start
    sample (B,) of each (int64): ``X[b] == motions[motion[b]][start[b] : start[b] + T]``."""

    X: torch.Tensor
    Y: Optional[torch.Tensor]
    motion: torch.Tensor
    start: torch.Tensor

    def __len__(self) -> int:
        return self.X.shape[0]


def _paired(X: MotionsLike, Y: Optional[MotionsLike]) -> tuple[list[torch.Tensor], Optional[list[torch.Tensor]]]:
    """The motions of X (each (N_m, F)) and of Y (each (N_m, ...), as many samples), checked."""
    xs = as_motions(X, "X")
    if xs[0].ndim != 2:
        raise ValueError(f"X must hold (samples, features) per motion, got samples of shape {tuple(xs[0].shape[1:])}")
    if Y is None:
        return xs, None
    ys = as_motions(Y, "Y")
    if len(ys) != len(xs):
        raise ValueError(f"Y has {len(ys)} motions but X has {len(xs)}")
    for m, (x, y) in enumerate(zip(xs, ys)):
        if y.shape[0] != x.shape[0]:
            raise ValueError(f"Y: motion {m} has {y.shape[0]} samples but X {x.shape[0]}")
    return xs, ys


def _first_rows(lengths: list[int], motion: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """(B,) the row of each window's first sample in the motions concatenated."""
    offsets = torch.tensor([0] + lengths[:-1], dtype=torch.int64).cumsum(0)
    return offsets[motion] + start


def motion_windows(X: MotionsLike, Y: Optional[MotionsLike] = None, window: int = 10, stride: int = 1,
                   motions: Optional[Sequence[int]] = None) -> Windows:
    """Every window of ``window`` samples, ``stride`` apart, of each motion of ``X`` ((M, N, F) or
    a list of (N_m, F)), from that motion only; ``Y`` (per-sample targets, (M, N, ...) or a list
    of (N_m, ...)) cut alike. ``motions``: only those motions (e.g. a split's)."""
    xs, ys = _paired(X, Y)
    lengths = [x.shape[0] for x in xs]
    motion, start = window_starts(lengths, window, stride, motions)
    rows = _first_rows(lengths, motion, start)[:, None] + torch.arange(window)
    return Windows(torch.cat(xs)[rows], None if ys is None else torch.cat(ys)[rows], motion, start)


def split_motions(n_motions: int, train: float = 0.70, val: float = 0.15, seed: int = 0,
                  strata: Optional[torch.Tensor] = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Train / validation / test *motion* indices: shuffled with ``seed``, round(train n) train,
    round(val n) validation, the rest test (:func:`ur10fd.learn.data.stratified_split`'s rule,
    per stratum if ``strata`` (n_motions,) gives each motion's class). Disjoint by construction:
    a window belongs to one motion, so no window of a test motion is in the train split."""
    n = _checks.integer("n_motions", n_motions, 1, MAX_MOTIONS)
    if strata is None:
        strata = torch.zeros(n, dtype=torch.int64)
    elif not isinstance(strata, torch.Tensor) or strata.shape != (n,):
        got = tuple(strata.shape) if isinstance(strata, torch.Tensor) else type(strata).__name__
        raise ValueError(f"strata must be a tensor of one class per motion ({n},), got {got}")
    return stratified_split(strata, train, val, seed)


# --------------------------------------------------------------------------------------------
# Motions from the plant
# --------------------------------------------------------------------------------------------
@dataclass
class MotionSet:
    """Motions run through the plant, one list entry per motion: raw features X (N_m, F) in the
    features' units, the faulty-joint masks (N_m, dof) (False before an onset), the sample times
    (N_m,), the commanded joints (N_m, dof) and each joint's offset, true minus commanded angle
    (N_m, dof) deg; ``label`` (M,) int64: the motion's fault class (0 = no fault, j = joint j;
    with a multi-joint fault kind the number of faulty joints), what a split stratifies on;
    ``onset`` (M,) int64: the first sample whose mask has a faulty joint (0: faulty throughout;
    N_m: none, a healthy motion)."""

    X: list[torch.Tensor]
    mask: list[torch.Tensor]
    t_s: list[torch.Tensor]
    q_cmd_rad: list[torch.Tensor]
    offset_deg: list[torch.Tensor]
    label: torch.Tensor
    onset: torch.Tensor
    feature_names: tuple[str, ...]
    class_names: list[str] = field(default_factory=list)
    #: (M,) int64 or None: the group each motion belongs to, the base motion (or time block) it is
    #: one run of (:func:`plant_runs`, :func:`time_blocks`); :func:`group_parts` splits by group.
    group: Optional[torch.Tensor] = None

    def __len__(self) -> int:
        return len(self.X)

    @property
    def lengths(self) -> list[int]:
        return [x.shape[0] for x in self.X]

    def targets(self, task=None) -> list[torch.Tensor]:
        """Per-sample targets of each motion: the task's (:func:`task_targets`), or the class
        labels int64 (N_m,) without one."""
        return [task_targets(task, m, o) for m, o in zip(self.mask, self.offset_deg)]

    def rows(self, motions: Optional[Sequence[int]] = None) -> torch.Tensor:
        """The features of ``motions`` (default: all) as one (sum N_m, F) tensor: what a scaler is
        fitted on (the train motions only)."""
        idx = range(len(self)) if motions is None else _motion_indices(motions, len(self))
        return torch.cat([self.X[m] for m in idx])

    def scaled(self, scaler: Scaler) -> list[torch.Tensor]:
        """Every motion's features through ``scaler``, float32 (what :class:`FixedWindows` takes)."""
        return [scaler(x).to(torch.float32) for x in self.X]


def _classes(plant: Plant, classes) -> list[int]:
    if classes is None:
        return list(range(plant.dof + 1))
    if isinstance(classes, (str, bytes)) or not hasattr(classes, "__iter__"):
        raise ValueError(f"classes must be a list of classes in 0..{plant.dof} (0 = no fault, j = joint j), "
                         f"got {classes!r}")
    out = [_checks.integer("classes", c, 0, plant.dof) for c in classes]
    if not out:
        raise ValueError("classes must hold at least one class (0 = no fault, j = joint j)")
    return out


def task_targets(task, mask: torch.Tensor, offset_deg: Optional[torch.Tensor] = None) -> torch.Tensor:
    """Per-sample targets of faulty-joint masks (N, dof) (and offsets (N, dof) deg): the task's
    (``task.targets_from(batch)`` where the task kind has it, a task that needs the offsets;
    else ``task.targets(mask)``), or the class labels int64 (N,) without a task."""
    if task is None:
        return label_from_mask(mask)
    if hasattr(task, "targets_from"):
        return task.targets_from(SimpleNamespace(mask=mask, offset_deg=offset_deg))
    return task.targets(mask)


def _multi_joint(plant: Plant, classes) -> bool:
    """Whether the plant's fault kind draws each motion's faulty joints itself (``multi``)."""
    multi = bool(getattr(plant.fault, "multi_joint", False))
    if multi and classes is not None:
        raise ValueError(f"classes={list(classes)!r} is not allowed with fault kind {plant.fault.kind}: it draws each "
                         "motion's faulty joints itself (fault.n_faulty_probs)")
    return multi


def _draw_joints(plant: Plant, pool: list[int], multi: bool, n: int, g: torch.Generator) -> torch.Tensor:
    """(n, dof) bool: each motion's faulty joints, a uniform class of ``pool`` (0 = none, j = joint
    j) or, with a multi-joint fault kind, the fault's draw (:meth:`draw_masks`)."""
    if multi:
        return plant.fault.draw_masks(n, plant.dof, g)
    cls = torch.tensor(pool, dtype=torch.int64)[torch.randint(0, len(pool), (n,), generator=g)]
    return torch.nn.functional.one_hot(cls, plant.dof + 1)[:, 1:].bool()


def _onset_prob(p) -> float:
    v = _checks.finite("onset_prob", p)
    if not 0.0 <= v <= 1.0:
        raise ValueError(f"onset_prob must be in [0, 1], got {p!r}")
    return v


def _fresh(trajectory: Trajectory, fresh_motions: Optional[bool]) -> bool:
    can = hasattr(trajectory, "resample")
    if fresh_motions is None:
        return can
    if fresh_motions and not can:
        raise ValueError(f"fresh_motions=true needs a trajectory kind that makes new motions (random); "
                         f"{type(trajectory).__name__} has one motion only")
    return bool(fresh_motions)


def _motion_args(plant: Plant, trajectory: Trajectory, n_motions, sample_hz, onset_prob, fresh_motions):
    """:func:`plant_motions` / :func:`plant_runs`' shared arguments, checked: (n, sample_hz,
    onset_prob, fresh)."""
    if trajectory.dof != plant.dof:
        raise ValueError(f"trajectory has {trajectory.dof} joints but robot {plant.robot.name!r} has {plant.dof}")
    return (_checks.integer("n_motions", n_motions, 1, MAX_MOTIONS), _checks.positive("sample_hz", sample_hz),
            _onset_prob(onset_prob), _fresh(trajectory, fresh_motions))


def plant_motions(plant: Plant, trajectory: Trajectory, sample_hz: float, n_motions: int,
                  feature: str = "residual", classes: Optional[Sequence[int]] = None, seed: int = 0,
                  onset_prob: float = 0.0, fresh_motions: Optional[bool] = None) -> MotionSet:
    """``n_motions`` motions through the plant, each sampled at ``sample_hz`` on the study's clock
    (:meth:`Trajectory.sample`), one plant call each (a fault drawn per motion is drawn once per
    motion), motion m of class ``classes[m % len(classes)]`` (default: 0 = no fault, then joint
    1..dof: balanced); a multi-joint fault kind (``multi``) draws each motion's faulty joints
    instead (:meth:`draw_masks`, once per motion; ``classes`` is then refused).

    ``fresh_motions`` (default: whenever the trajectory kind can): motion m is a new motion of
    the trajectory's family, its seed from the disjoint stream of
    :meth:`ur10fd.learn.data.OnTheFlyBatches.next_motion`; otherwise every motion runs
    ``trajectory`` itself. ``onset_prob``: the chance that a faulty motion's fault starts at a
    uniform random sample 1..N-1 instead of at its start (a fault kind's own ``onset_s`` applies
    on top). Random draws from a generator seeded with ``seed``, per motion in this order: the
    motion's seed, its faulty joints (multi-joint kinds), the onset (if ``onset_prob`` > 0), the
    plant's. (:func:`plant_runs`: every motion in every class instead.)"""
    n, sample_hz, onset_prob, fresh = _motion_args(plant, trajectory, n_motions, sample_hz, onset_prob, fresh_motions)
    multi = _multi_joint(plant, classes)
    pool = _classes(plant, classes)
    feats = get_features(feature)
    g = torch.Generator().manual_seed(int(seed))
    X, masks, ts, qs, offs, labels, onsets = [], [], [], [], [], [], []
    for m in range(n):
        traj = _fresh_motion(trajectory, g) if fresh else trajectory
        t, q = traj.sample(sample_hz)
        if multi:
            joints = plant.fault.draw_masks(1, plant.dof, g)[0]
            labels.append(int(joints.sum()))
        else:
            labels.append(pool[m % len(pool)])
            joints = torch.zeros(plant.dof, dtype=torch.bool)
            if labels[-1]:
                joints[labels[-1] - 1] = True
        s, x = _run_faulted(plant, feats, t, q, joints, onset_prob, g)
        X.append(x)
        masks.append(s.mask)
        ts.append(s.t_s)
        qs.append(s.q_cmd_rad)
        offs.append(torch.rad2deg(s.q_true_rad - q))
        acts = s.mask.any(1).nonzero()  # the first faulty sample (the fault kind's onset_s acts too)
        onsets.append(int(acts[0]) if len(acts) else t.shape[0])
    return MotionSet(X, masks, ts, qs, offs, torch.tensor(labels, dtype=torch.int64),
                     torch.tensor(onsets, dtype=torch.int64), feats.feature_names(plant.dof), class_names(plant.dof))


def plant_runs(plant: Plant, trajectory: Trajectory, sample_hz: float, n_motions: int, masks: torch.Tensor,
               feature: str = "residual", seed: int = 0, onset_prob: float = 0.0,
               fresh_motions: Optional[bool] = None) -> MotionSet:
    """``n_motions`` motions, each run through the plant once per faulty-joint set of ``masks``
    (K, dof) (every class: :func:`ur10fd.sim.faults.class_masks`; every subset of a multi-joint
    fault: :func:`ur10fd.learn.data.fault_subsets`), one plant call per run: run k of motion m is
    motion ``m K + k`` of the set, ``group`` m. Every motion thus appears in every class, so
    nothing about the motion itself (its joint angles, which residual features carry) tells the
    classes apart, and a split by group (:func:`group_parts`) holds out whole motions.
    ``fresh_motions`` (default: whenever the trajectory kind can): motion m is a new motion of the
    family (a seed from the disjoint stream of :meth:`ur10fd.learn.data.OnTheFlyBatches.next_motion`);
    otherwise every motion is ``trajectory``. ``onset_prob``: as :func:`plant_motions`, drawn per
    run. ``label``: the run's class where at most one joint is faulty, the number of faulty joints
    with a multi-joint fault kind. Random draws from one generator seeded with ``seed``: per
    motion its seed, then per run its onset (if ``onset_prob`` > 0) and the plant's."""
    n, sample_hz, onset_prob, fresh = _motion_args(plant, trajectory, n_motions, sample_hz, onset_prob, fresh_motions)
    if not isinstance(masks, torch.Tensor) or masks.dtype != torch.bool or masks.ndim != 2 \
            or masks.shape[1] != plant.dof or masks.shape[0] < 1:
        raise ValueError(f"masks must be a (K, {plant.dof}) bool tensor of faulty-joint sets, K >= 1")
    if n * masks.shape[0] > MAX_MOTIONS:
        raise ValueError(f"n_motions x runs = {n} x {masks.shape[0]} is over MAX_MOTIONS={MAX_MOTIONS}")
    multi = bool(getattr(plant.fault, "multi_joint", False))
    feats = get_features(feature)
    g = torch.Generator().manual_seed(int(seed))
    out: dict[str, list] = {k: [] for k in ("X", "mask", "t_s", "q_cmd_rad", "offset_deg")}
    labels, onsets, groups = [], [], []
    for m in range(n):
        traj = _fresh_motion(trajectory, g) if fresh else trajectory
        t, q = traj.sample(sample_hz)
        for joints in masks:
            s, x = _run_faulted(plant, feats, t, q, joints, onset_prob, g)
            out["X"].append(x)
            out["mask"].append(s.mask)
            out["t_s"].append(s.t_s)
            out["q_cmd_rad"].append(s.q_cmd_rad)
            out["offset_deg"].append(torch.rad2deg(s.q_true_rad - q))
            labels.append(int(joints.sum()) if multi else int(label_from_mask(joints[None])[0]))
            acts = s.mask.any(1).nonzero()
            onsets.append(int(acts[0]) if len(acts) else t.shape[0])
            groups.append(m)
    return MotionSet(out["X"], out["mask"], out["t_s"], out["q_cmd_rad"], out["offset_deg"],
                     torch.tensor(labels, dtype=torch.int64), torch.tensor(onsets, dtype=torch.int64),
                     feats.feature_names(plant.dof), class_names(plant.dof), torch.tensor(groups, dtype=torch.int64))


def time_blocks(ms: MotionSet, n_blocks: int) -> MotionSet:
    """Every motion of ``ms`` cut into ``n_blocks`` consecutive time blocks of ``N_m //
    n_blocks`` samples each (the remainder at the end is dropped), as motions of their own:
    block b of motion m is motion ``m * n_blocks + b`` of group b, with the motion's label and
    the block's own onset (its first faulty sample; its length: none). What one long motion run
    once per class becomes, so that a split by group (:func:`group_parts`) holds out whole
    stretches of time in every class: no window spans two blocks."""
    n_blocks = _checks.integer("n_blocks", n_blocks, 1, MAX_MOTIONS)
    out: dict[str, list] = {k: [] for k in ("X", "mask", "t_s", "q_cmd_rad", "offset_deg")}
    labels, onsets = [], []
    for m in range(len(ms)):
        L = ms.lengths[m] // n_blocks
        if L < 1:
            raise ValueError(f"n_blocks={n_blocks} is more than motion {m}'s {ms.lengths[m]} samples")
        for b in range(n_blocks):
            sl = slice(b * L, (b + 1) * L)
            for k in out:
                out[k].append(getattr(ms, k)[m][sl])
            labels.append(int(ms.label[m]))
            acts = out["mask"][-1].any(1).nonzero()
            onsets.append(int(acts[0]) if len(acts) else L)
    return MotionSet(out["X"], out["mask"], out["t_s"], out["q_cmd_rad"], out["offset_deg"],
                     torch.tensor(labels, dtype=torch.int64), torch.tensor(onsets, dtype=torch.int64),
                     ms.feature_names, ms.class_names,
                     torch.arange(n_blocks, dtype=torch.int64).repeat(len(ms)))


def group_parts(group: torch.Tensor, train: float = 0.70, val: float = 0.15,
                seed: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Train / validation / test motion indices, split by *group* (``MotionSet.group``: the base
    motion or time block each motion is a run of): the groups are split (:func:`split_motions`
    over their number) and every motion goes where its group goes, so every run of a held-out
    motion (stretch of time) is held out, in every class. Each part in ascending order."""
    if not isinstance(group, torch.Tensor) or group.ndim != 1 or group.dtype != torch.int64 or len(group) == 0:
        raise ValueError("group must be a non-empty (M,) int64 tensor (each motion's group)")
    n = int(group.max()) + 1
    parts = split_motions(n, train, val, seed)
    return tuple(torch.isin(group, p).nonzero().flatten() for p in parts)


def stack_motions(X: Sequence[torch.Tensor], Y: Sequence[torch.Tensor],
                  motions: Optional[Sequence[int]] = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Motions (each (N_m, F), their targets (N_m, ...)) as one batch for a causal model: X (M,
    N, F) and Y (M, N, ...) right-padded with zeros to the longest motion N, and ``valid`` (M, N)
    bool, False on the padding. A causal model's output at a valid sample does not see the
    padding (it comes after), so ``model(X)[valid]`` is every sample of every motion run whole."""
    idx = range(len(X)) if motions is None else _motion_indices(motions, len(X))
    xs, ys = [X[m] for m in idx], [Y[m] for m in idx]
    if not xs:
        raise ValueError("no motion to stack")
    N = max(x.shape[0] for x in xs)
    Xp = xs[0].new_zeros((len(xs), N, *xs[0].shape[1:]))
    Yp = ys[0].new_zeros((len(ys), N, *ys[0].shape[1:]))
    valid = torch.zeros(len(xs), N, dtype=torch.bool)
    for i, (x, y) in enumerate(zip(xs, ys)):
        Xp[i, :x.shape[0]], Yp[i, :y.shape[0]] = x, y
        valid[i, :x.shape[0]] = True
    return Xp, Yp, valid


# --------------------------------------------------------------------------------------------
# Batch sources
# --------------------------------------------------------------------------------------------
class _Resumable(BatchSource):
    """An epoch as a sequence of batches with a cursor: ``state_dict`` between two batches is an
    exact resume point (the generator, and mid-epoch the epoch's position)."""

    _pos: int = 0  # batches of the current epoch delivered (0 between epochs)
    _resume: Optional[dict] = None  # a loaded mid-epoch state, consumed by the next __iter__

    def __len__(self) -> int:
        raise NotImplementedError

    def _epoch_state(self) -> dict:
        """What besides the generator a mid-epoch state holds (its epoch's own values)."""
        return {}

    def _check_epoch_state(self, state: dict) -> None:
        """Refuse (one line) a mid-epoch state without the values :meth:`_epoch_state` gives."""

    def state_dict(self) -> dict:
        return {"rng": self._g.get_state(), "pos": int(self._pos), **(self._epoch_state() if self._pos else {})}

    def load_state_dict(self, state: dict) -> None:
        if not isinstance(state, dict) or "rng" not in state:
            raise ValueError("a batch source's state must be a dict with rng (and pos)")
        pos = state.get("pos", 0)
        if isinstance(pos, bool) or not isinstance(pos, int) or not 0 <= pos <= len(self):
            raise ValueError(f"state pos must be an integer in [0, {len(self)}] (batches per epoch), got {pos!r}")
        if pos:
            self._check_epoch_state(state)
        self._g.set_state(state["rng"])
        self._pos = pos
        self._resume = dict(state) if pos else None


class FixedWindows(_Resumable):
    """Batches of windows of fixed motions (the per-sample :class:`ur10fd.learn.data.FixedBatches`
    for sequences): X (scaled features, (M, N, F) or a list of (N_m, F), stored float32), Y (the
    per-sample targets alike: (N_m,) labels or (N_m, ...)), every window of ``window`` samples
    ``stride`` apart (:func:`window_starts`) of the ``motions`` given (default: all; a split's
    train motions), shuffled each epoch with a generator seeded with ``seed`` (``shuffle=False``:
    in motion, then time order). ``batch_size=None`` (or 0): one batch of every window. Windows are
    gathered per batch from the motions (nothing of size windows x T is kept)."""

    def __init__(self, X: MotionsLike, Y: MotionsLike, n_classes: int, window: int, stride: int = 1,
                 batch_size: Optional[int] = 256, shuffle: bool = True, seed: int = 0,
                 motions: Optional[Sequence[int]] = None):
        if Y is None:
            raise ValueError("Y (the per-sample targets of every motion) is required")
        xs, ys = _paired(X, Y)
        self.window = _window(window)
        lengths = [x.shape[0] for x in xs]
        self.motion, self.start = window_starts(lengths, self.window, stride, motions)
        if len(self.motion) == 0:
            given = range(len(xs)) if motions is None else _motion_indices(motions, len(xs))
            raise ValueError(f"window={self.window} is longer than every motion given (the longest has "
                             f"{max((lengths[m] for m in given), default=0)} samples): no window to serve")
        self.stride = int(stride)
        self._rows = torch.cat(xs).to(torch.float32)
        self._targets = torch.cat(ys)
        self._first = _first_rows(lengths, self.motion, self.start)
        self.n_features, self.n_classes = xs[0].shape[1], int(n_classes)
        if batch_size is not None and not (type(batch_size) is int and batch_size == 0):  # 0 / None: one batch
            batch_size = _checks.integer("batch_size", batch_size, 1, 2 ** 62)
        self.batch_size = None if not batch_size or batch_size >= len(self.motion) else batch_size
        self.shuffle = bool(shuffle)
        self._g = torch.Generator().manual_seed(int(seed))
        self._pos, self._resume, self._order = 0, None, torch.arange(len(self.motion))

    @property
    def n_windows(self) -> int:
        return len(self.motion)

    def __len__(self) -> int:
        return 1 if self.batch_size is None else -(-self.n_windows // self.batch_size)

    def window_batch(self, idx: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The windows ``idx`` (indices into this source's windows): (X (b, T, F), Y (b, T, ...))."""
        rows = self._first[idx][:, None] + torch.arange(self.window)
        return self._rows[rows], self._targets[rows]

    def _epoch_state(self) -> dict:
        return {"order": (self._resume["order"] if self._resume is not None else self._order).clone()}

    def _check_epoch_state(self, state: dict) -> None:
        order = state.get("order")
        if (not isinstance(order, torch.Tensor) or order.shape != (self.n_windows,)
                or not torch.equal(order.sort().values, torch.arange(self.n_windows))):
            raise ValueError(f"a mid-epoch state of FixedWindows must hold its epoch's window order (a permutation of "
                             f"its {self.n_windows} windows)")

    def __iter__(self) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
        resume, self._resume = self._resume, None
        if resume is not None:
            order, start = resume["order"], int(resume["pos"])
        else:
            n = self.n_windows
            shuffled = self.shuffle and self.batch_size is not None  # one full batch: its order is moot
            order = torch.randperm(n, generator=self._g) if shuffled else torch.arange(n)
            start = 0
        self._order = order
        B = self.batch_size or self.n_windows
        for i in range(start, len(self)):
            batch = self.window_batch(order[i * B:(i + 1) * B])
            self._pos = i + 1 if i + 1 < len(self) else 0
            yield batch
        self._pos = 0


class OnTheFlyWindows(_Resumable):
    """Fresh windows every batch: each window ``window`` samples at ``sample_hz`` (``t0 + k /
    sample_hz``) on its own motion (a new motion of the trajectory's family if it makes them,
    ``fresh_motions``; else the one trajectory), from a uniform random start ``t0``, of a uniform
    random class (``classes``; 0 = no fault, j = joint j; a multi-joint fault kind, ``multi``,
    draws each window's faulty joints instead), the fault held for the whole window or, with
    probability ``onset_prob``, from a uniform random sample 1..T-1 on (the fault kind's own
    ``onset_s`` acts on top, in the motion's time). Then the features, the fitted ``scaler``; the
    targets per sample are the task's (:func:`task_targets`: from the masks, or the offsets for a
    task that needs them) or the class labels (B, T) int64.

    ``windows_per_call``: how many windows share one plant call. One call is one *motion* to
    the plant: a fault drawn per motion (``range`` with ``per: motion``) draws one size and sign
    per call. 1 (the default) gives every window its own draw (faithful, one plant call a
    window); more windows a call are cheaper (each window keeps its own motion, start, class and
    per-sample draws, but the windows of a call share that per-call draw). Must divide
    ``batch_size``.

    Random draws per batch from the source's generator: the B motions' seeds (fresh motions),
    the classes (or the fault's faulty joints), the start times, the onsets (if ``onset_prob`` >
    0), then the plant calls in order. A batch depends only on the generator's state before it: ``state_dict`` after any
    batch resumes exactly."""

    def __init__(self, plant: Plant, trajectory: Trajectory, scaler: Scaler, feature: str = "residual",
                 window: int = 50, sample_hz: float = 125.0, batch_size: int = 64, batches_per_epoch: int = 10,
                 seed: int = 0, task=None, classes: Optional[Sequence[int]] = None, onset_prob: float = 0.0,
                 fresh_motions: Optional[bool] = None, windows_per_call: int = 1):
        self.plant, self.trajectory, self.scaler, self.task = plant, trajectory, scaler, task
        if trajectory.dof != plant.dof:
            raise ValueError(f"trajectory has {trajectory.dof} joints but robot {plant.robot.name!r} has {plant.dof}")
        self.features = get_features(feature)
        self.window = _window(window)
        self.sample_hz = _checks.positive("sample_hz", sample_hz)
        self.span_s = (self.window - 1) / self.sample_hz
        self.fresh_motions = _fresh(trajectory, fresh_motions)
        if not self.fresh_motions and trajectory.duration_s < self.span_s:
            raise ValueError(f"window={self.window} at sample_hz={sample_hz:g} spans {self.span_s:g} s, longer than "
                             f"the trajectory ({trajectory.duration_s:g} s)")
        self.batch_size = _checks.integer("batch_size", batch_size, 1, 2 ** 20)
        self.batches_per_epoch = _checks.integer("batches_per_epoch", batches_per_epoch, 1, 2 ** 40)
        self.windows_per_call = _checks.integer("windows_per_call", windows_per_call, 1, self.batch_size)
        if self.batch_size * self.window > MAX_BATCH_SAMPLES:
            raise ValueError(f"batch_size x window = {self.batch_size} x {self.window} samples, over "
                             f"MAX_BATCH_SAMPLES={MAX_BATCH_SAMPLES} a batch (ur10fd.learn.sequences)")
        if self.batch_size % self.windows_per_call:
            raise ValueError(f"windows_per_call must divide batch_size={self.batch_size}, got {windows_per_call!r}")
        self.multi_joint = _multi_joint(plant, classes)
        self.classes = _classes(plant, classes)
        self.onset_prob = _onset_prob(onset_prob)
        self.n_features, self.n_classes = self.features.dim_for(plant.dof), plant.dof + 1
        self._g = torch.Generator().manual_seed(int(seed))
        self._pos, self._resume = 0, None
        self._steps = torch.arange(self.window, dtype=torch.float64) / self.sample_hz

    def __len__(self) -> int:
        return self.batches_per_epoch

    def draw(self) -> tuple[torch.Tensor, torch.Tensor]:
        """One batch: (scaled features float32 (B, T, F), targets (B, T, ...))."""
        B, T, g, dof = self.batch_size, self.window, self._g, self.plant.dof
        trajs = [_fresh_motion(self.trajectory, g) for _ in range(B)] if self.fresh_motions else [self.trajectory] * B
        joints = _draw_joints(self.plant, self.classes, self.multi_joint, B, g)  # (B, dof)
        u = torch.rand(B, generator=g, dtype=torch.float64)
        first = torch.zeros(B, dtype=torch.int64)  # the first faulty sample of each window
        if self.onset_prob > 0:
            coin = torch.rand(B, generator=g, dtype=torch.float64)
            k_on = torch.randint(1, max(T, 2), (B,), generator=g).clamp(max=max(T - 1, 0))
            first = torch.where(coin < self.onset_prob, k_on, first)
        ts, qs = [], []
        for b, traj in enumerate(trajs):
            room = traj.duration_s - self.span_s
            if room < 0:
                raise ValueError(f"window={T} at sample_hz={self.sample_hz:g} spans {self.span_s:g} s, longer than a "
                                 f"drawn motion ({traj.duration_s:g} s): shorten the window or lengthen the motions")
            t = float(u[b]) * room + self._steps
            ts.append(t)
            qs.append(traj.q_rad(t))
        faulty = joints[:, None, :] & (torch.arange(T)[None, :] >= first[:, None])[..., None]  # (B, T, dof)
        k = self.windows_per_call
        feats, targets = [], []
        for i in range(0, B, k):
            q = torch.cat(qs[i:i + k])
            s = self.plant.run(torch.cat(ts[i:i + k]), q, faulty[i:i + k].reshape(-1, dof), g)
            feats.append(self.features.compute(s.q_cmd_rad, s.pose, self.plant.robot))
            targets.append(task_targets(self.task, s.mask, torch.rad2deg(s.q_true_rad - q)))
        X = self.scaler(torch.cat(feats)).to(torch.float32).reshape(B, T, -1)
        Y = torch.cat(targets)
        return X, Y.reshape(B, T, *Y.shape[1:])

    def __iter__(self) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
        resume, self._resume = self._resume, None
        start = int(resume["pos"]) if resume is not None else 0
        for i in range(start, self.batches_per_epoch):
            batch = self.draw()
            self._pos = i + 1 if i + 1 < self.batches_per_epoch else 0
            yield batch
        self._pos = 0


def window_count(lengths: Sequence[int], window: int, stride: int = 1) -> int:
    """How many windows :func:`window_starts` cuts from motions of ``lengths``."""
    window, stride = _window(window), _checks.integer("stride", stride, 1, MAX_WINDOW)
    return sum((int(n) - window) // stride + 1 for n in lengths if int(n) >= window)


def _run_faulted(plant, feats, t: torch.Tensor, q: torch.Tensor, joints: torch.Tensor, onset_prob: float,
                 g: torch.Generator):
    """One plant call along a motion with ``joints`` (dof,) faulty from the start or, with
    probability ``onset_prob``, from a random sample on: the samples and their raw features
    (float64). Draws the onset's two numbers only when ``onset_prob > 0``."""
    N, k = t.shape[0], 0
    if onset_prob > 0:
        coin = float(torch.rand((), generator=g, dtype=torch.float64))
        k_on = int(torch.randint(1, max(N, 2), (), generator=g))
        if coin < onset_prob:
            k = min(k_on, N - 1)
    faulty = joints.expand(N, plant.dof) & (torch.arange(N) >= k)[:, None]
    s = plant.run(t, q, faulty, g)
    return s, feats.compute(s.q_cmd_rad, s.pose, plant.robot).to(torch.float64)
