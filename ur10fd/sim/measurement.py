"""Measurement stage: what the diagnoser is given of the arm, from what the arm did.

A measurement kind is a registered callable ``(q_cmd_rad (N, dof), pose (N, 4, 4) m, generator)
-> (q_cmd_rad, pose)``: the commanded joints as the controller reports them and the end-effector
pose as a sensor measures it, in the robot's base frame. ``exact`` is the study's: both exactly.
``noisy`` adds pose noise, encoder quantisation, a constant pose bias and nominal-model mismatch;
it draws its randomness from the generator the plant passes in, so a seeded scenario stays
reproducible.

Nominal-model mismatch: :meth:`Measurement.true_robot` is the arm the plant actually moves (its
kinematics give the true pose); the diagnoser knows only the nominal one (the plant's ``robot``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Optional, Sequence, Union

import torch

from ur10fd import _checks
from ur10fd.registry import Registry
from ur10fd.sim.rotations import rotvec_to_matrix

MEASUREMENTS: Registry = Registry("measurement kind")


class Measurement:
    """Base of a measurement kind."""

    def describe(self) -> str:
        """One short phrase for closing lines and tables."""
        return type(self).__name__.lower()

    def __call__(self, q_cmd_rad: torch.Tensor, pose: torch.Tensor,
                 generator: Optional[torch.Generator] = None) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError

    def true_robot(self, robot):
        """The arm the plant moves when the diagnoser's model of it is ``robot`` (default: the
        same arm; a kind with model mismatch returns a perturbed copy)."""
        return robot


@MEASUREMENTS.register("exact")
@dataclass(frozen=True)
class Exact(Measurement):
    """The study's measurement: the commanded joints and the pose, exactly (the same tensors)."""

    def __call__(self, q_cmd_rad, pose, generator=None):
        return q_cmd_rad, pose

    def describe(self) -> str:
        return "exact pose"


StdLike = Union[float, Sequence[float]]


#: Bounds of a physically meaningful value (a larger one is a typo, and overflows a float32 pose).
MAX_MM, MAX_DEG = 1000.0, 90.0


def _at_most(name: str, v: float, maximum: float, unit: str) -> float:
    if abs(v) > maximum:
        raise ValueError(f"{name} must be at most {maximum:g} {unit} in magnitude, got {v!r}")
    return v


def _std(name: str, value, maximum: float, unit: str) -> tuple[float, float]:
    """A standard deviation: a number s (-> (s, s)) or a range [lo, hi], finite, in [0, maximum], lo <= hi."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a number >= 0 or a range [lo, hi], got {value!r}")
    if isinstance(value, (int, float)):
        s = _at_most(name, _checks.non_negative(name, value), maximum, unit)
        return s, s
    if (isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 2
            or any(isinstance(v, bool) for v in value)):
        raise ValueError(f"{name} must be a number >= 0 or a range [lo, hi] of two numbers, got {value!r}")
    lo, hi = (_at_most(name, _checks.non_negative(name, v), maximum, unit) for v in value)
    if lo > hi:
        raise ValueError(f"{name} must have lo <= hi, got {list(value)!r}")
    return lo, hi


def _vector3(name: str, value, maximum: float, unit: str) -> tuple[float, float, float]:
    if (isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or len(value) != 3
            or any(isinstance(v, bool) for v in value)):
        raise ValueError(f"{name} must be exactly 3 numbers [x, y, z], got {value!r}")
    return tuple(_at_most(name, _checks.finite(name, v), maximum, unit) for v in value)


def _origin_moves(value) -> tuple[tuple[int, float, float, float], ...]:
    """``true_origin_mm``: rows ``[joint, dx, dy, dz]`` (joint 1-based, each joint at most once)."""
    name = "true_origin_mm"
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ValueError(f"{name} must be a list of [joint, dx, dy, dz] rows (mm), got {value!r}")
    rows, seen = [], set()
    for row in value:
        if (isinstance(row, (str, bytes)) or not isinstance(row, Sequence) or len(row) != 4
                or any(isinstance(v, bool) for v in row)):
            raise ValueError(f"{name} rows must be [joint, dx, dy, dz] (4 numbers), got {row!r}")
        j = row[0]
        if not (isinstance(j, int) or (isinstance(j, float) and j.is_integer())) or j < 1:
            raise ValueError(f"{name}: the joint of a row must be a joint number >= 1 (1-based), got {row!r}")
        j = int(j)
        if j in seen:
            raise ValueError(f"{name}: joint {j} is given twice; give one row per joint")
        seen.add(j)
        rows.append((j, *(_at_most(name, _checks.finite(name, v), MAX_MM, "mm") for v in row[1:])))
    return tuple(rows)


def _stamp(path) -> Optional[tuple]:
    from ur10fd.sim.calibration import file_stamp

    return file_stamp(path) if path else None


@functools.lru_cache(maxsize=8)
def _real_arm(model: str, seed: Optional[int], scale: float, path: Optional[str], stamp: Optional[tuple]):
    """The simulated real arm of the UR model ``model``: drawn (``seed``) or a calibration file's."""
    from ur10fd.sim.calibration import UR_ARMS, CalibrationError, draw_true_arm, load_calibration
    from ur10fd.sim.robot import load_robot

    key = "true_arm_seed" if seed is not None else "true_calibration"
    if model not in UR_ARMS:
        raise ValueError(f"{key} is not allowed for robot {model!r}: a simulated real arm is a UR model's "
                         f"({', '.join(UR_ARMS)})")
    try:
        cal = draw_true_arm(model, seed=seed, scale=scale) if seed is not None else load_calibration(path, model)
    except CalibrationError as exc:
        raise ValueError(f"true_calibration={path!r}: {exc.reason}") from None
    return load_robot(model, calibration=cal)


@MEASUREMENTS.register("noisy")
@dataclass(frozen=True)
class Noisy(Measurement):
    """A pose sensor with noise and bias, encoders with a resolution, an arm unlike its model.

    - ``position_mm``: isotropic Gaussian noise, ``p += N(0, sp^2 I)`` (mm, base frame);
    - ``orientation_deg``: ``R <- exp([w]x) R``, ``w ~ N(0, sr^2 I)`` (deg, base frame, left-
      multiplied: ``log(R_meas R^T) = w`` exactly);
    - each std is a number or a range ``[lo, hi]``: a range draws each sample's std uniformly in
      [lo, hi] (domain randomisation); a range of one value draws nothing;
    - ``quantisation_deg``: encoder resolution, the reported ``q_cmd`` rounded to the nearest
      multiple (0: off);
    - ``bias_mm``, ``bias_deg`` (rotation vector): a constant pose bias ``(exp([b]x) R, p + b_p)``,
      applied before the noise;
    - ``true_origin_mm``: rows ``[joint, dx, dy, dz]``: the true arm's joint origin (1-based
      joint) translated by (dx, dy, dz) mm in its parent frame (:meth:`true_robot`); the plant's
      kinematics run on the true arm, the diagnoser knows the nominal one;
    - a simulated real arm (a UR model's only): ``true_arm_seed`` draws one like real factory
      calibrations (:func:`ur10fd.sim.calibration.draw_true_arm` of the robot's model, the seed,
      ``true_arm_scale``), or ``true_calibration`` names a UR ``kinematics:`` YAML (a calibration
      file, a commissioning): the plant moves that arm (then ``true_origin_mm`` on top); the
      diagnoser knows the robot it is given (the nominal model, ``robot.calibration``, a
      commissioning).

    Lengths are at most ``MAX_MM`` = 1000 mm, angles at most ``MAX_DEG`` = 90 deg in magnitude.

    Random draws, float64, from the plant's generator, in this order: the position std (if a
    range), the position noise, the orientation std (if a range), the orientation noise; nothing
    for a std of 0. The result is in the pose's dtype.
    """

    position_mm: StdLike = 0.1
    orientation_deg: StdLike = 0.01
    quantisation_deg: float = 0.0
    bias_mm: Sequence[float] = (0.0, 0.0, 0.0)
    bias_deg: Sequence[float] = (0.0, 0.0, 0.0)
    true_origin_mm: Sequence[Sequence[float]] = ()
    true_arm_seed: Optional[int] = None
    true_arm_scale: float = 1.0
    true_calibration: Optional[str] = None

    def __post_init__(self):
        object.__setattr__(self, "position_mm", _std("position_mm", self.position_mm, MAX_MM, "mm"))
        object.__setattr__(self, "orientation_deg", _std("orientation_deg", self.orientation_deg, MAX_DEG, "deg"))
        q = _at_most("quantisation_deg", _checks.non_negative("quantisation_deg", self.quantisation_deg), MAX_DEG, "deg")
        object.__setattr__(self, "quantisation_deg", q)
        object.__setattr__(self, "bias_mm", _vector3("bias_mm", self.bias_mm, MAX_MM, "mm"))
        object.__setattr__(self, "bias_deg", _vector3("bias_deg", self.bias_deg, MAX_DEG, "deg"))
        object.__setattr__(self, "true_origin_mm", _origin_moves(self.true_origin_mm))
        seed = self.true_arm_seed
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 32):
            raise ValueError(f"true_arm_seed={seed!r} is not allowed: must be null or an integer in [0, 2^32)")
        scale = self.true_arm_scale
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 <= scale <= 100:
            raise ValueError(f"true_arm_scale={scale!r} is not allowed: must be a factor in [0, 100] on real arms' "
                             "deviations")
        if seed is not None and self.true_calibration:
            raise ValueError(f"true_arm_seed={seed} and true_calibration={self.true_calibration!r} are not allowed "
                             "together: give one true arm (drawn, or a file)")

    @property
    def kind(self) -> str:
        return "noisy"

    def describe(self) -> str:
        def span(lo_hi, unit):
            lo, hi = lo_hi
            return f"{lo:g} {unit}" if lo == hi else f"{lo:g}..{hi:g} {unit}"

        out = [f"noise {span(self.position_mm, 'mm')} / {span(self.orientation_deg, 'deg')}"]
        if self.quantisation_deg:
            out.append(f"encoders {self.quantisation_deg:g} deg")
        if any(self.bias_mm) or any(self.bias_deg):
            out.append("pose bias")
        if self.true_arm_seed is not None:
            out.append(f"a real arm (seed {self.true_arm_seed}"
                       + (f", x{self.true_arm_scale:g})" if self.true_arm_scale != 1 else ")"))
        if self.true_calibration:
            out.append(f"the arm of {self.true_calibration}")
        if self.true_origin_mm:
            out.append("model mismatch")
        return ", ".join(out)

    def true_robot(self, robot):
        if self.true_arm_seed is not None or self.true_calibration:
            robot = _real_arm(robot.name, self.true_arm_seed, float(self.true_arm_scale), self.true_calibration,
                              _stamp(self.true_calibration))
        if not self.true_origin_mm:
            return robot
        for j, *_ in self.true_origin_mm:
            if j > robot.dof:
                raise ValueError(f"true_origin_mm: joint {j} is not a joint of robot {robot.name!r} "
                                 f"(it has {robot.dof}: 1..{robot.dof})")
        return robot.with_joint_origins_moved({j - 1: (dx / 1000, dy / 1000, dz / 1000)
                                               for j, dx, dy, dz in self.true_origin_mm})

    @staticmethod
    def _sigma(lo: float, hi: float, shape, generator) -> Union[float, torch.Tensor]:
        """A std per sample: lo itself if the range is one value, else uniform in [lo, hi), (..., 1)."""
        if lo == hi:
            return lo
        return (lo + (hi - lo) * torch.rand(shape, generator=generator, dtype=torch.float64))[..., None]

    def __call__(self, q_cmd_rad, pose, generator=None):
        if self.quantisation_deg > 0:
            step = math.radians(self.quantisation_deg)
            q_cmd_rad = torch.round(q_cmd_rad / step) * step
        biased = any(self.bias_mm) or any(self.bias_deg)
        if not (biased or self.position_mm[1] > 0 or self.orientation_deg[1] > 0):
            return q_cmd_rad, pose
        dtype, batch = pose.dtype, pose.shape[:-2]
        R, p = pose[..., :3, :3], pose[..., :3, 3]
        if any(self.bias_deg):
            b = torch.tensor([math.radians(v) for v in self.bias_deg], dtype=torch.float64)
            R = rotvec_to_matrix(b).to(dtype) @ R
        if any(self.bias_mm):
            p = p + torch.tensor([v / 1000 for v in self.bias_mm], dtype=dtype)
        if self.position_mm[1] > 0:
            s = self._sigma(*self.position_mm, batch, generator)
            noise = torch.randn((*batch, 3), generator=generator, dtype=torch.float64) * (s / 1000)
            p = p + noise.to(dtype)
        if self.orientation_deg[1] > 0:
            s = self._sigma(*self.orientation_deg, batch, generator)
            w = torch.randn((*batch, 3), generator=generator, dtype=torch.float64) * (s * (math.pi / 180))
            R = rotvec_to_matrix(w).to(dtype) @ R
        out = pose.clone()
        out[..., :3, :3] = R
        out[..., :3, 3] = p
        return q_cmd_rad, out


@MEASUREMENTS.register("real_arm")
@dataclass(frozen=True)
class RealArm(Noisy):
    """A real arm seen by a tracker: :class:`Noisy` moving a simulated real UR arm (``true_arm_seed``,
    default 0: joint-origin deviations of the sizes real factory calibrations show), with a
    tracker's noise (0.05 mm, 0.01 deg). The diagnoser knows the arm it is given (the nominal
    model, ``robot.calibration``, a commissioning)."""

    position_mm: StdLike = 0.05
    orientation_deg: StdLike = 0.01
    true_arm_seed: Optional[int] = 0

    @property
    def kind(self) -> str:
        return "real_arm"



def make_measurement(kind: str = "exact", **params) -> Measurement:
    """A registered measurement kind by name with its parameters (one-line ``ValueError`` otherwise)."""
    return MEASUREMENTS.build(kind, **params)
