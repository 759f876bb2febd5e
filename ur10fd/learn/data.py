"""Data sets and batch sources: the plant's samples -> features, with labels and masks.

- :func:`scenario_dataset` / :func:`seed_dataset`: the study's protocol, every class the whole
  sampled trajectory once, in class then time order.
- :func:`stratified_split`: the study's stratified, shuffled 70 / 15 / 15 split.
- :class:`FixedBatches` serves one fixed (scaled) data set; :class:`OnTheFlyBatches` generates
  fresh faulted poses every batch through the same stages. The trainer sees only the common
  interface (``__iter__`` per epoch, ``state_dict`` for exact resume).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator, Optional, Sequence

import torch

from ur10fd import _checks
from ur10fd.learn.features import get_features
from ur10fd.learn.normalisation import Scaler
from ur10fd.sim.faults import Fault, Offset, class_masks, subset_masks
from ur10fd.sim.kinematics import Robot, load_robot
from ur10fd.sim.measurement import Measurement
from ur10fd.sim.plant import Plant, PlantSamples
from ur10fd.sim.trajectory import Trajectory, make_trajectory, matlab_round

_DEFAULT_ROBOT: Optional[Robot] = None


def default_robot() -> Robot:
    """The repository's UR10, parsed once per process."""
    global _DEFAULT_ROBOT
    if _DEFAULT_ROBOT is None:
        _DEFAULT_ROBOT = load_robot()
    return _DEFAULT_ROBOT


def class_names(dof: int) -> list[str]:
    return ["no_fault"] + [f"joint{j}" for j in range(1, dof + 1)]


@dataclass
class DataSet:
    """Raw (unscaled) features with labels. X: (M, F) float64 in feature units; y: (M,) int64
    scenario class (0 = no fault, j = joint j; what the split stratifies on); mask: (M, dof) bool
    faulty joints (what a task turns into its targets); t_s: (M,) sample time; q_cmd_rad:
    (M, dof) commanded joints (for residual features and model-based baselines); offset_deg:
    (M, dof) float64 each joint's offset, true minus commanded angle, deg (what the size tasks
    learn; ``task.targets_from(ds)`` reads ``mask`` and ``offset_deg``). With a multi-joint fault
    kind (``multi``) ``y`` is the row's faulty-joint subset (an index into :func:`fault_subsets`)."""

    X: torch.Tensor
    y: torch.Tensor
    t_s: torch.Tensor
    q_cmd_rad: torch.Tensor
    feature_names: tuple[str, ...]
    class_names: list[str] = field(default_factory=list)
    mask: Optional[torch.Tensor] = None
    offset_deg: Optional[torch.Tensor] = None

    def __len__(self) -> int:
        return self.X.shape[0]

    def subset(self, idx: torch.Tensor) -> "DataSet":
        return DataSet(self.X[idx], self.y[idx], self.t_s[idx], self.q_cmd_rad[idx], self.feature_names,
                       self.class_names, None if self.mask is None else self.mask[idx],
                       None if self.offset_deg is None else self.offset_deg[idx])


def fault_subsets(fault: Fault, dof: int) -> torch.Tensor:
    """(S, dof) bool: the faulty-joint subsets a multi-joint fault kind can draw, every subset of
    a count k with ``n_faulty_probs[k] > 0`` (:func:`ur10fd.sim.faults.subset_masks` order: by
    count, none first); what a fixed data set for ``fault=multi`` runs along the motion."""
    masks = subset_masks(dof, fault.max_joints)
    probs = fault.n_faulty_probs
    keep = torch.tensor([probs[int(c)] > 0 for c in masks.sum(1)], dtype=torch.bool)
    return masks[keep]


def subset_names(masks: torch.Tensor) -> list[str]:
    """``no_fault``, ``joint2``, ``joint1+joint3`` ...: one name per faulty-joint subset (S, dof)."""
    return ["+".join(f"joint{j + 1}" for j in m.nonzero().flatten().tolist()) or "no_fault" for m in masks]


def run_masks(plant: Plant, classes: Optional[Sequence[int]] = None) -> torch.Tensor:
    """The faulty-joint sets a fixed data set runs along the whole motion, one run each: the
    single-fault classes (:func:`ur10fd.sim.faults.class_masks`, ``classes`` of them), or for a
    multi-joint fault kind every subset it can draw (:func:`fault_subsets`)."""
    if getattr(plant.fault, "multi_joint", False):
        if classes is not None:
            raise ValueError(f"classes={list(classes)!r} is not allowed with fault kind {plant.fault.kind}: the data "
                             "set runs every faulty-joint subset it can draw")
        return fault_subsets(plant.fault, plant.dof)
    return class_masks(plant.dof, None if classes is None else [int(c) for c in classes])


def cat_samples(parts: Sequence[PlantSamples]) -> PlantSamples:
    """Plant batches one after the other as one batch (rows in order)."""
    cat = lambda name: torch.cat([getattr(p, name) for p in parts])  # noqa: E731
    offsets = [p.offset_rad for p in parts]
    return PlantSamples(cat("t_s"), cat("q_cmd_rad"), cat("q_true_rad"), cat("pose"), cat("mask"),
                        offset_rad=None if any(o is None for o in offsets) else torch.cat(offsets))


def plant_samples(plant: Plant, trajectory: Trajectory, sample_hz: float, classes: Optional[Sequence[int]] = None,
                  seed: int = 0) -> tuple[PlantSamples, torch.Tensor]:
    """The plant's samples of a fixed data set and each row's run (class, or subset index): every
    single-fault class over the whole trajectory in one plant call (the study's), rows by class
    then time; with a multi-joint fault kind every subset of :func:`fault_subsets`, one plant
    call per subset (a fault drawn ``per: motion`` is drawn once per subset), in that order.
    ``seed`` seeds one generator for every draw (the measurement's, the fault's)."""
    g = torch.Generator().manual_seed(int(seed))
    if getattr(plant.fault, "multi_joint", False):
        masks = run_masks(plant, classes)
        s = cat_samples([plant.along(trajectory, sample_hz, masks[i:i + 1], g) for i in range(masks.shape[0])])
        runs = torch.arange(masks.shape[0])
    else:
        runs = torch.tensor(list(range(plant.dof + 1)) if classes is None else [int(c) for c in classes],
                            dtype=torch.int64)
        s = plant.along(trajectory, sample_hz, class_masks(plant.dof, runs.tolist()), g)
    T = len(s) // len(runs)
    return s, runs.repeat_interleave(T)


def plant_dataset(plant: Plant, trajectory: Trajectory, sample_hz: float, feature: str = "pose_rpy",
                  classes: Optional[Sequence[int]] = None, seed: int = 0) -> DataSet:
    """Every class (0 = no fault, j = joint j faulty) over the whole trajectory sampled at
    ``sample_hz``, through the plant, then the features; rows ordered by class, then time.
    ``seed`` seeds the measurement's randomness (none for ``exact``). A multi-joint fault kind
    (``multi``): every faulty-joint subset it can draw instead of the classes (a balanced set of
    subsets along the motion, :func:`plant_samples`), ``y`` the subset's index."""
    feats = get_features(feature)
    s, y = plant_samples(plant, trajectory, sample_hz, classes, seed)
    multi = getattr(plant.fault, "multi_joint", False)
    names = subset_names(run_masks(plant)) if multi else class_names(plant.dof)
    return DataSet(feats.compute(s.q_cmd_rad, s.pose, plant.robot), y, s.t_s, s.q_cmd_rad,
                   feats.feature_names(plant.dof), names, s.mask, s.offset_deg)


def scenario_dataset(trajectory: Trajectory, sample_hz: float, fault: Fault, robot: Optional[Robot] = None,
                     feature: str = "pose_rpy", classes: Optional[Sequence[int]] = None,
                     measurement: Optional[Measurement] = None, seed: int = 0) -> DataSet:
    """:func:`plant_dataset` of ``Plant(robot, fault, measurement)`` (default robot: the UR10)."""
    plant = Plant(robot or default_robot(), fault, measurement)
    return plant_dataset(plant, trajectory, sample_hz, feature, classes, seed)


def seed_dataset(sample_hz: float = 200, offset_deg: float = 0.5, amplitude_deg: float = 0.0,
                 disturbance_hz: float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
    """The study's data set on its path: X float64 (7N, 6) ``[x, y, z mm, roll, pitch, yaw deg]``,
    y int64 (7N,), classes 0..6 in order, each the whole trajectory in time order."""
    ds = scenario_dataset(make_trajectory("linear"), sample_hz, Offset(offset_deg, amplitude_deg, disturbance_hz))
    return ds.X, ds.y


def stratified_split(y: torch.Tensor, train: float = 0.70, val: float = 0.15, seed: int = 0
                     ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The study's split: per class shuffled, round(train*n) train, round(val*n) validation, the
    rest test. Returns three sorted-by-draw index tensors (train, val, test)."""
    train, val = _checks.non_negative("train", train), _checks.non_negative("val", val)
    if train + val > 1.0 + 1e-12 or train <= 0:
        raise ValueError(f"split fractions must satisfy 0 < train and train + val <= 1, got train={train}, val={val}")
    g = torch.Generator().manual_seed(int(seed))
    parts: tuple[list, list, list] = ([], [], [])
    for c in torch.unique(y):
        idx = torch.nonzero(y == c).flatten()
        idx = idx[torch.randperm(len(idx), generator=g)]
        n_tr, n_va = matlab_round(train * len(idx)), matlab_round(val * len(idx))
        for part, sl in zip(parts, (idx[:n_tr], idx[n_tr:n_tr + n_va], idx[n_tr + n_va:])):
            part.append(sl)
    out = []
    for part in parts:
        cat = torch.cat(part) if part else torch.empty(0, dtype=torch.int64)
        out.append(cat[torch.randperm(len(cat), generator=g)])
    return out[0], out[1], out[2]


# --------------------------------------------------------------------------------------------
# Batch sources for the trainer
# --------------------------------------------------------------------------------------------
class BatchSource:
    """What the trainer consumes: one epoch's batches of (scaled features float32 (B, F), labels
    int64 (B,)). ``state_dict`` captures the RNG so a resumed run draws the same batches."""

    n_features: int
    n_classes: int

    def __iter__(self) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
        raise NotImplementedError

    def state_dict(self) -> dict:
        return {"rng": self._g.get_state()}

    def load_state_dict(self, state: dict) -> None:
        self._g.set_state(state["rng"])


class FixedBatches(BatchSource):
    """One fixed data set: the seed protocol. ``batch_size=None`` is full batch (traingdx)."""

    def __init__(self, X: torch.Tensor, y: torch.Tensor, n_classes: int, batch_size: Optional[int] = None,
                 shuffle: bool = True, seed: int = 0):
        self.X, self.y = (X if X.dtype == torch.float64 else X.to(torch.float32)), y  # float64: trainer.dtype
        self.n_features, self.n_classes = X.shape[1], n_classes
        self.batch_size = None if batch_size in (None, 0) or batch_size >= len(y) else int(batch_size)
        self.shuffle = shuffle
        self._g = torch.Generator().manual_seed(int(seed))

    def __iter__(self):
        if self.batch_size is None:
            yield self.X, self.y
            return
        order = torch.randperm(len(self.y), generator=self._g) if self.shuffle else torch.arange(len(self.y))
        for i in range(0, len(order), self.batch_size):
            sl = order[i:i + self.batch_size]
            yield self.X[sl], self.y[sl]


#: The most samples :meth:`OnTheFlyBatches.__iter__` asks the plant for in one call (one chunk):
#: 32 batches of 1024, a few MB of temporaries, and the size up to which ``Robot.fk`` runs unsliced.
MAX_CHUNK_SAMPLES = 32768
#: The default chunk, in samples: 16 batches of 1024. The per-call overhead is then a few percent
#: of the arithmetic; the cost per sample is flat from about 8k to 24k samples a call and rises on
#: either side (docs/performance.md).
DEFAULT_CHUNK_SAMPLES = 16384


def epoch_chunks(batches_per_epoch: int, chunk_batches: int) -> list[int]:
    """How :class:`OnTheFlyBatches` splits an epoch into plant calls: the fewest chunks of at most
    ``chunk_batches`` batches, as equal as they can be, larger first (20 batches at most 16 a
    chunk -> [10, 10]; 21 -> [11, 10]). A chunk never spans an epoch boundary."""
    k = -(-int(batches_per_epoch) // int(chunk_batches))
    q, r = divmod(int(batches_per_epoch), k)
    return [q + 1] * r + [q] * (k - r)


class OnTheFlyBatches(BatchSource):
    """Fresh faulted poses every batch: :meth:`Plant.draw` (uniform classes, uniform continuous
    times on the trajectory), the features, then the fitted scaler. Give the plant
    ``pose_dtype=torch.float32`` for the cheap generator (see :class:`Plant`).

    An epoch draws its ``batches_per_epoch`` batches in a few chunks (:func:`epoch_chunks`), each
    one call of the plant on ``chunk_batches * batch_size`` samples, then sliced into batches: at
    batch 1024 most of a plant call's cost is the fixed overhead of its torch operations, not
    their arithmetic, and a chunk pays it once for many batches. The samples are
    i.i.d. either way (every row is its own uniform class and time), so a batch of a chunk is
    distributed exactly as a batch of its own. Chunks are aligned to epochs, so between epochs
    the whole state is the generator's: :meth:`state_dict` there is an exact resume point (where
    the trainer checkpoints). The batches depend on the seed, ``batch_size``,
    ``batches_per_epoch`` and ``chunk_batches`` only. ``chunk_batches=None`` gives chunks of
    :data:`DEFAULT_CHUNK_SAMPLES` samples (16 batches of 1024, 64 of 256, at least one batch); an
    explicit value must keep a chunk within :data:`MAX_CHUNK_SAMPLES` samples (or be 1, whatever
    the batch size). ``chunk_batches=1`` is one plant call per batch, as before chunking.
    Everything runs in the caller's thread, on torch's intra-op threads as set by
    ``torch.set_num_threads``: no background thread (see docs/performance.md for why).
    """

    def __init__(self, plant: Plant, trajectory: Trajectory, scaler: Scaler, feature: str = "pose_rpy",
                 batch_size: int = 1024, batches_per_epoch: int = 10, seed: int = 0, task=None,
                 chunk_batches: Optional[int] = None, fresh_motions: bool = False):
        self.plant, self.trajectory, self.scaler = plant, trajectory, scaler
        if fresh_motions and not hasattr(trajectory, "resample"):
            raise ValueError(f"data.fresh_motions=true needs a trajectory kind that makes new motions (random); "
                             f"{type(trajectory).__name__} has one motion only")
        self.fresh_motions = bool(fresh_motions)
        self.features = get_features(feature)
        self.batch_size = int(_checks.positive("batch_size", batch_size))
        self.batches_per_epoch = int(_checks.positive("batches_per_epoch", batches_per_epoch))
        most = max(1, MAX_CHUNK_SAMPLES // self.batch_size)
        if chunk_batches is None:
            chunk_batches = max(1, DEFAULT_CHUNK_SAMPLES // self.batch_size)
        else:
            chunk_batches = int(_checks.positive("chunk_batches", chunk_batches))
            if chunk_batches > most:
                raise ValueError(f"chunk_batches must be <= {most} at batch_size={self.batch_size} (at most "
                                 f"MAX_CHUNK_SAMPLES={MAX_CHUNK_SAMPLES} samples a chunk), got {chunk_batches}")
        self.chunk_batches = chunk_batches
        self.n_features, self.n_classes = self.features.dim_for(plant.dof), plant.dof + 1
        self.task = task
        self._g = torch.Generator().manual_seed(int(seed))

    def draw(self, n: int, trajectory: Optional[Trajectory] = None) -> tuple[torch.Tensor, torch.Tensor]:
        """n fresh samples: (scaled features float32 (n, F), targets: the task's, or the class
        labels int64 (n,) without one); one plant call on the source's generator, on
        ``trajectory`` (default: the source's)."""
        s = self.plant.draw(trajectory if trajectory is not None else self.trajectory, n, self._g)
        X = self.features.compute(s.q_cmd_rad, s.pose, self.plant.robot)
        return self.scaler(X).to(torch.float32), (s.label if self.task is None else self.task.targets_from(s))

    def next_motion(self) -> Trajectory:
        """With ``fresh_motions``: a new motion of the trajectory's family, its seed drawn from the
        source's generator in [2^32, 2^62), a stream disjoint from the seeds a config names
        (below 2^32: the validation and test motions), so training never sees a held-out motion."""
        return _fresh_motion(self.trajectory, self._g)

    def __iter__(self) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
        B = self.batch_size
        for k in epoch_chunks(self.batches_per_epoch, self.chunk_batches):
            # with fresh_motions, one new motion per chunk: chunks stay aligned to epochs, so a resume stays exact
            X, y = self.draw(k * B, self.next_motion() if self.fresh_motions else None)
            for i in range(0, k * B, B):  # contiguous row slices (views of the chunk)
                yield X[i:i + B], y[i:i + B]


def _fresh_motion(trajectory: Trajectory, g: torch.Generator) -> Trajectory:
    seed = int(torch.randint(2 ** 32, 2 ** 62, (1,), generator=g))
    return trajectory.resample(seed)


#: :func:`fit_draw`'s default: samples, and samples per motion (one plant call each).
FIT_DRAW_SAMPLES, FIT_DRAW_CHUNK = 32768, 1024


def fit_draw(plant: Plant, trajectory: Trajectory, feature: str = "pose_rpy", seed: int = 0,
             fresh_motions: bool = False, n: int = FIT_DRAW_SAMPLES, chunk: int = FIT_DRAW_CHUNK) -> torch.Tensor:
    """Raw features (n, F) float64 distributed as :class:`OnTheFlyBatches` serves them (uniform
    classes and times; with ``fresh_motions`` a new motion every ``chunk`` samples, seeds from the
    same disjoint stream), from a generator of its own seeded with ``seed``: deterministic, and
    no other generator is touched (a source's draws and a resume stay exactly as without it).
    What a scaler is fitted on when the fixed data set's one motion does not represent the
    training distribution (``scaler=zscore`` with ``data.fresh_motions``)."""
    n, chunk = int(_checks.positive("n", n)), int(_checks.positive("chunk", chunk))
    feats = get_features(feature)
    if fresh_motions and not hasattr(trajectory, "resample"):
        raise ValueError(f"fresh_motions=true needs a trajectory kind that makes new motions (random); "
                         f"{type(trajectory).__name__} has one motion only")
    g = torch.Generator().manual_seed(int(seed))
    parts = []
    for i in range(0, n, chunk):
        traj = _fresh_motion(trajectory, g) if fresh_motions else trajectory
        s = plant.draw(traj, min(chunk, n - i), g)
        parts.append(feats.compute(s.q_cmd_rad, s.pose, plant.robot).to(torch.float64))
    return torch.cat(parts)
