"""Data sets and batch sources: trajectory -> fault injection -> kinematics -> features.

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
from ur10fd.learn.features import FeatureKind, get_features
from ur10fd.learn.normalisation import MinMaxScaler
from ur10fd.sim.faults import FaultSpec, inject, joint_mask
from ur10fd.sim.kinematics import Robot, load_robot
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
    (M, dof) commanded joints (for residual features and model-based baselines)."""

    X: torch.Tensor
    y: torch.Tensor
    t_s: torch.Tensor
    q_cmd_rad: torch.Tensor
    feature_names: tuple[str, ...]
    class_names: list[str] = field(default_factory=list)
    mask: Optional[torch.Tensor] = None

    def __len__(self) -> int:
        return self.X.shape[0]

    def subset(self, idx: torch.Tensor) -> "DataSet":
        return DataSet(self.X[idx], self.y[idx], self.t_s[idx], self.q_cmd_rad[idx], self.feature_names,
                       self.class_names, None if self.mask is None else self.mask[idx])


def faulted_features(robot: Robot, features: FeatureKind, q_cmd_rad: torch.Tensor, t_s: torch.Tensor,
                     mask: torch.Tensor, spec: FaultSpec) -> torch.Tensor:
    """The pipeline's core, batched: q_cmd_rad (..., dof), t_s (...), mask (..., dof) -> features
    (..., F) of the faulted pose."""
    lead = q_cmd_rad.shape[:-1]
    q_act = inject(q_cmd_rad, t_s, mask, spec)
    pose = robot.fk(q_act.reshape(-1, robot.dof))
    nominal = robot.fk(q_cmd_rad.reshape(-1, robot.dof)) if features.needs_nominal else None
    return features(pose, nominal).reshape(*lead, features.dim)


def scenario_dataset(trajectory: Trajectory, sample_hz: float, spec: FaultSpec, robot: Optional[Robot] = None,
                     feature: str = "pose_rpy", classes: Optional[Sequence[int]] = None) -> DataSet:
    """Every class (0 = no fault, j = joint j faulty) over the whole trajectory sampled at
    ``sample_hz``; rows ordered by class, then time."""
    robot = robot or default_robot()
    feats = get_features(feature)
    if trajectory.dof != robot.dof:
        raise ValueError(f"trajectory has {trajectory.dof} joints but robot {robot.name!r} has {robot.dof}")
    classes = list(range(robot.dof + 1)) if classes is None else [int(c) for c in classes]
    t, q = trajectory.sample(sample_hz)  # (T,), (T, dof)
    masks = torch.stack([joint_mask(c, robot.dof) for c in classes])  # (C, dof)
    C, T = len(classes), t.shape[0]
    qc = q.expand(C, T, robot.dof)
    tc = t.expand(C, T)
    X = faulted_features(robot, feats, qc, tc, masks[:, None, :].expand(C, T, robot.dof), spec)
    y = torch.tensor(classes, dtype=torch.int64).repeat_interleave(T)
    return DataSet(X.reshape(C * T, -1), y, tc.reshape(-1).clone(), qc.reshape(C * T, -1).clone(), feats.names,
                   class_names(robot.dof), masks.repeat_interleave(T, dim=0))


def seed_dataset(sample_hz: float = 200, offset_deg: float = 0.5, amplitude_deg: float = 0.0,
                 disturbance_hz: float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
    """The study's data set on its path: X float64 (7N, 6) ``[x, y, z mm, roll, pitch, yaw deg]``,
    y int64 (7N,), classes 0..6 in order, each the whole trajectory in time order."""
    spec = FaultSpec("offset", offset_deg, amplitude_deg, disturbance_hz, 0.0)
    ds = scenario_dataset(make_trajectory("linear"), sample_hz, spec)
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
        self.X, self.y = X.to(torch.float32), y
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


class OnTheFlyBatches(BatchSource):
    """Fresh faulted poses every batch: uniform class labels, uniform continuous sample times on
    the trajectory, the same fault / kinematics / feature stages, then the fitted scaler.

    The commanded and faulted joint angles are computed in float64; kinematics and features run
    in ``dtype`` (float32 by default: its FK error, about 1e-3 mm, is a thousandth of what a
    0.1 deg fault moves the tool, and it makes generation a quarter cheaper)."""

    def __init__(self, trajectory: Trajectory, spec: FaultSpec, scaler: MinMaxScaler, robot: Optional[Robot] = None,
                 feature: str = "pose_rpy", batch_size: int = 1024, batches_per_epoch: int = 10, seed: int = 0,
                 dtype: torch.dtype = torch.float32, task=None):
        self.robot = robot or default_robot()
        self.trajectory, self.spec, self.scaler = trajectory, spec, scaler
        self.features = get_features(feature)
        self.batch_size = int(_checks.positive("batch_size", batch_size))
        self.batches_per_epoch = int(_checks.positive("batches_per_epoch", batches_per_epoch))
        self.n_features, self.n_classes = self.features.dim, self.robot.dof + 1
        self.dtype, self.task = dtype, task
        self._g = torch.Generator().manual_seed(int(seed))

    def draw(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """n fresh samples: (scaled features float32 (n, F), targets: the task's, or the class
        labels int64 (n,) without one)."""
        y = torch.randint(0, self.n_classes, (n,), generator=self._g)
        t = torch.rand(n, generator=self._g, dtype=torch.float64) * self.trajectory.duration_s
        mask = torch.nn.functional.one_hot(y, self.n_classes)[:, 1:].bool()  # class j -> joint j
        q_cmd = self.trajectory.q_rad(t)
        q_act = inject(q_cmd, t, mask, self.spec).to(self.dtype)
        nominal = self.robot.fk(q_cmd.to(self.dtype)) if self.features.needs_nominal else None
        X = self.features(self.robot.fk(q_act), nominal)
        return self.scaler(X).to(torch.float32), (y if self.task is None else self.task.targets(mask))

    def __iter__(self):
        for _ in range(self.batches_per_epoch):
            yield self.draw(self.batch_size)
