"""Honest baselines: what known kinematics alone can do, to measure a learned diagnoser against.

Both diagnose one faulty joint with a constant offset of unknown sign (classes 0 = no fault,
j = joint j, 1-based) from the commanded joints ``q_cmd_rad`` (N, dof) and the measured tool
pose ``pose`` (N, 4, 4) metres, base frame, and return posteriors (N, dof + 1) float64. They
assume the measurement model of ``measurement=noisy``: ``p_meas = p_true + N(0, sp^2 I)`` (sp =
``position_mm``) and ``R_meas = exp([w]x) R_true``, ``w ~ N(0, sr^2 I)`` (sr =
``orientation_deg``), the rotation noise LEFT-multiplied (base frame). A hypothesis pose
``(p_c, R_c)`` then has the log-likelihood ``-0.5 (|e_p|^2 / sp^2 + |e_r|^2 / sr^2) + const`` with
``e_p = p_meas - p_c`` (mm) and ``e_r = rotvec(R_meas R_c^T)`` (deg).

- ``bayes`` (:class:`Bayes`): the Bayes-optimal classifier when the kinematics, the noise and the
  fault size ``fault_deg`` are known and the sign is not: hypotheses no fault and joint j at
  ``+-fault_deg``, each pose the exact FK (``robot.fk``, float64); a class's likelihood is the
  equal-weight mixture of its two signs; the class prior is uniform unless ``no_fault_prior``.
- ``ls`` (:class:`LeastSquares`): weighted least squares on the pose Jacobian of the commanded
  joints (:func:`ur10fd.sim.jacobian.pose_jacobian`): for each joint alone the offset that best
  explains the residual between the measured and the nominal pose; the best-fitting joint is
  chosen, and "no fault" if its offset is under ``threshold_deg``. Optional Gauss-Newton
  refinement with the true FK (``gauss_newton_iters``).

Several faulty joints at once: ``bayes`` with ``max_faulty`` = K > 1 weighs every subset of at
most K faulty joints (each at ``+-fault_deg``, all sign combinations mixed) and returns each
joint's marginal probability ``joint_prob`` and the most probable subset (:meth:`Bayes.results`);
``ls`` with ``joints="all"`` fits every joint's offset together (Gauss-Newton on the full pose
residual) and calls a joint faulty where its offset reaches ``threshold_deg``
(:meth:`LeastSquares.fit_all`). Both then return a mapping from ``diagnose`` (the defaults,
``max_faulty=1`` and ``joints="one"``, return the posteriors as before, bit for bit), and every
baseline's ``results`` names its answers as the tasks' ``decode`` does: ``posteriors``,
``joint_prob``, ``offset_deg``.

Windows (``window`` = w > 1): the posterior at sample k combines the causal window of samples
``max(0, k - w + 1) .. k``, the class, the sign (bayes) and the offset (ls) held constant over it.
Given ``t_s``, a window never reaches back over a row where time goes backwards (``t_s[k] <
t_s[k - 1]``: a new record, e.g. the next class block of :meth:`ur10fd.sim.plant.Plant.along`);
rows are otherwise taken in the order given. The first rows of a record have shorter windows.

Noise-free (a sigma of 0): the sigma is floored at :data:`NOISE_FLOOR_MM` / :data:`NOISE_FLOOR_DEG`
(1e-6 mm, 1e-6 deg: far below any sensor, far above float64 FK rounding, ~1e-10 mm), so the
decision is the nearest class (both zero: in the metric ``|e_p mm|^2 + |e_r deg|^2``) and the
posteriors are practically one-hot.

Both objects have ``diagnose(q_cmd_rad, pose, t_s=None)``, ``class_names``, ``robot_dof``,
``kind = 'baseline'`` and a readable ``source``, as a loaded :class:`ur10fd.io.checkpoint.Diagnoser`
does. Build them with :func:`make_baseline` (``BASELINES`` registry).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product
from typing import Optional, Sequence

import numpy as np
import torch

from ur10fd import _checks
from ur10fd.learn.features import pose_residual
from ur10fd.learn.windows import causal_window_sum, record_starts
from ur10fd.registry import Registry
from ur10fd.sim.faults import subset_masks
from ur10fd.sim.jacobian import MM_PER_DEG_PER_M_PER_RAD, pose_jacobian, split_frames
from ur10fd.sim.robot import Robot
from ur10fd.sim.rotations import matrix_to_rotvec

BASELINES: Registry = Registry("baseline")

#: The sigma a zero ``position_mm`` stands for (mm): the noise-free limit, nearest class.
NOISE_FLOOR_MM = 1e-6
#: The sigma a zero ``orientation_deg`` stands for (deg).
NOISE_FLOOR_DEG = 1e-6
#: Largest window and Gauss-Newton iteration count accepted.
MAX_WINDOW = 100_000
MAX_GN_ITERS = 100
#: Tolerance on ``R^T R = I`` of a measured pose's rotation (a float32 pose is ~1e-7 off).
ORTHONORMAL_TOL = 1e-5
#: The least log-odds between no fault and the chosen joint in ``ls``'s posteriors, so that their
#: argmax is the threshold decision even where ``|delta| == threshold`` to rounding.
_LS_TIE = 1e-9
_F64 = torch.float64
#: Samples per chunk of the batched computations (bounds the working set).
_CHUNK = 8192


def make_baseline(name: str, robot: Robot, **params) -> "Baseline":
    """A registered baseline (``bayes``, ``ls``) for ``robot`` with its parameters (one-line
    ``ValueError`` for an unknown name or parameter)."""
    return BASELINES.build(name, robot, **params)


# --------------------------------------------------------------------------------------------
# Parameter and input checks
# --------------------------------------------------------------------------------------------


_probabilities = _checks.probabilities  # the one probability-list check (ur10fd._checks)


def _g(x: float) -> str:
    return format(x, ".12g")


def _as_f64(name: str, x, shape_text: str) -> torch.Tensor:
    if isinstance(x, np.ndarray):
        if not (np.issubdtype(x.dtype, np.floating) or np.issubdtype(x.dtype, np.integer)) or np.issubdtype(x.dtype, np.bool_):
            raise ValueError(f"{name} must hold real numbers, got a numpy array of {x.dtype}")
        x = torch.from_numpy(np.ascontiguousarray(x))
    elif not isinstance(x, torch.Tensor):
        raise ValueError(f"{name} must be a numpy array or torch tensor of shape {shape_text}, got {type(x).__name__}")
    if x.is_complex() or x.dtype == torch.bool:
        raise ValueError(f"{name} must hold real numbers, got {x.dtype}")
    return x.detach().to("cpu", _F64)


def _antisym(M: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 3): the axial vector of M's antisymmetric part (``sin(angle) axis`` of a rotation)."""
    return 0.5 * torch.stack((M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]), -1)


# --------------------------------------------------------------------------------------------
# The common part
# --------------------------------------------------------------------------------------------
class Baseline:
    """A diagnoser from the kinematics alone (no training): ``diagnose(q_cmd_rad, pose, t_s)``."""

    kind = "baseline"
    name = "baseline"

    def __init__(self, robot: Robot, position_mm: float, orientation_deg: float, window: int):
        if not isinstance(robot, Robot):
            raise ValueError(f"robot must be a ur10fd Robot (ur10fd.sim.robot.load_robot), got {type(robot).__name__}")
        self.robot = robot
        self.position_mm = _checks.non_negative("position_mm", _checks.finite("position_mm", position_mm))
        self.orientation_deg = _checks.non_negative("orientation_deg", _checks.finite("orientation_deg", orientation_deg))
        self.window = _checks.integer("window", window, 1, MAX_WINDOW)
        self.sigma_mm = max(self.position_mm, NOISE_FLOOR_MM)
        self.sigma_deg = max(self.orientation_deg, NOISE_FLOOR_DEG)
        self.class_names = ["no_fault"] + [f"joint{j}" for j in range(1, robot.dof + 1)]

    @property
    def robot_dof(self) -> int:
        return self.robot.dof

    @property
    def n_classes(self) -> int:
        return self.robot.dof + 1

    @property
    def returns_posteriors(self) -> bool:
        """Whether :meth:`diagnose` gives the single-fault posteriors (N, dof + 1), as a per-sample
        classifier does; otherwise it gives the mapping of named results."""
        return True

    def _inputs(self, q_cmd_rad, pose, t_s) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(q (N, dof), pose (N, 4, 4), record starts (N,)) float64 / int64, or a one-line ValueError."""
        dof = self.robot.dof
        q = _as_f64("q_cmd_rad", q_cmd_rad, f"(N, {dof})")
        if q.ndim != 2 or q.shape[1] != dof:
            raise ValueError(f"q_cmd_rad must have shape (N, {dof}) for robot {self.robot.name!r}, got {tuple(q.shape)}")
        T = _as_f64("pose", pose, "(N, 4, 4)")
        if T.ndim != 3 or T.shape[1:] != (4, 4) or T.shape[0] != q.shape[0]:
            raise ValueError(f"pose must have shape ({q.shape[0]}, 4, 4) (one per row of q_cmd_rad), got {tuple(T.shape)}")
        for name, x in (("q_cmd_rad", q), ("pose", T)):
            if x.numel() and not bool(torch.isfinite(x).all()):
                raise ValueError(f"{name} contains NaN or infinite values; all must be finite")
        if q.shape[0]:
            R = T[:, :3, :3]
            err = (R.transpose(1, 2) @ R - torch.eye(3, dtype=_F64)).abs().amax(dim=(1, 2))
            bad = torch.nonzero(err > ORTHONORMAL_TOL).flatten()
            if len(bad):
                raise ValueError(f"pose[{int(bad[0])}] has no rotation in its upper-left 3x3 (|R^T R - I| = "
                                 f"{float(err[bad[0]]):.3g} > {ORTHONORMAL_TOL:g})")
            if bool((torch.linalg.det(R) <= 0).any()):
                bad = int(torch.nonzero(torch.linalg.det(R) <= 0).flatten()[0])
                raise ValueError(f"pose[{bad}] has a reflection, not a rotation, in its upper-left 3x3 (det <= 0)")
        t = None
        if t_s is not None:
            t = _as_f64("t_s", t_s, f"({q.shape[0]},)")
            if t.shape != (q.shape[0],):
                raise ValueError(f"t_s must have shape ({q.shape[0]},) (one time per row of q_cmd_rad), got {tuple(t.shape)}")
            if t.numel() and not bool(torch.isfinite(t).all()):
                raise ValueError("t_s contains NaN or infinite times; all must be finite")
        return q, T, record_starts(t, q.shape[0])

    def diagnose(self, q_cmd_rad, pose, t_s=None) -> torch.Tensor:
        """Posteriors (N, dof + 1) float64 of the classes ``class_names``; inputs numpy or torch:
        ``q_cmd_rad`` (N, dof) rad, ``pose`` (N, 4, 4) metres base frame, ``t_s`` (N,) s or None."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return self.source


# --------------------------------------------------------------------------------------------
# bayes
# --------------------------------------------------------------------------------------------
@BASELINES.register("bayes")
class Bayes(Baseline):
    """The Bayes-optimal classifier for known kinematics, noise and fault size, unknown sign.

    Hypotheses: no fault, and joint j offset by ``+fault_deg`` or ``-fault_deg``; each hypothesis
    pose is ``robot.fk(q_cmd + offset)`` (float64). Per (joint, sign) the log-likelihoods (module
    docstring) are summed over the window, then the two signs are mixed with equal weights
    (``logsumexp - log 2``), the class log-prior added (uniform over the dof + 1 classes, or
    ``no_fault_prior`` for class 0 and the rest shared equally by the joints) and normalised;
    all in log space. ``position_mm`` / ``orientation_deg``: the noise sigmas (0: noise-free).

    ``max_faulty`` = K > 1: the hypotheses are every subset of at most K joints
    (:attr:`subset_masks`, :func:`ur10fd.sim.faults.subset_masks`), each faulty joint at ``+-fault_deg``
    with every sign combination (2^k for k joints, mixed with equal weights), 1 + sum_k C(dof, k) 2^k
    FK poses per sample (233 for 6 joints and K = 3); the prior is uniform over the subsets,
    ``no_fault_prior`` for the empty one and the rest shared equally, or ``n_faulty_prior`` =
    [P(0), ..., P(K)] shared equally among the subsets of each size. :meth:`results` gives the
    subset posteriors, each joint's marginal ``joint_prob`` and the MAP subset; K = 1 is the
    single-fault classifier above, the same numbers bit for bit."""

    name = "bayes"

    def __init__(self, robot: Robot, fault_deg: float = 0.5, position_mm: float = 0.0, orientation_deg: float = 0.0,
                 window: int = 1, no_fault_prior: Optional[float] = None, max_faulty: int = 1,
                 n_faulty_prior: Optional[Sequence[float]] = None):
        super().__init__(robot, position_mm, orientation_deg, window)
        self.fault_deg = _checks.positive("fault_deg", _checks.finite("fault_deg", fault_deg))
        if no_fault_prior is not None:
            p = _checks.finite("no_fault_prior", no_fault_prior)
            if not 0 < p < 1:
                raise ValueError(f"no_fault_prior must be in (0, 1) (or null: uniform over the classes), got {no_fault_prior!r}")
            no_fault_prior = p
        self.no_fault_prior = no_fault_prior
        dof = robot.dof
        self.max_faulty = _checks.integer("max_faulty", max_faulty, 1, dof)
        if n_faulty_prior is not None:
            if no_fault_prior is not None:
                raise ValueError("no_fault_prior and n_faulty_prior are not allowed together: give one prior")
            n_faulty_prior = _probabilities("n_faulty_prior", n_faulty_prior, self.max_faulty + 1)
            if len(n_faulty_prior) != self.max_faulty + 1:
                raise ValueError(f"n_faulty_prior must have max_faulty + 1 = {self.max_faulty + 1} entries "
                                 f"(P(0), ..., P({self.max_faulty}) faulty joints), got {list(n_faulty_prior)!r}")
        self.n_faulty_prior = n_faulty_prior
        # hypotheses: per subset (by size, then joints in order) every sign combination, + before -
        s = math.radians(self.fault_deg)
        self.subset_masks = subset_masks(dof, self.max_faulty)  # (S, dof)
        sizes = self.subset_masks.sum(1)
        self._groups = [(k, int((sizes == k).sum())) for k in range(self.max_faulty + 1)]  # (k, subsets of k)
        rows = []
        for m in self.subset_masks:
            joints = torch.nonzero(m).flatten().tolist()
            for signs in product((s, -s), repeat=len(joints)):
                off = torch.zeros(dof, dtype=_F64)
                off[joints] = torch.tensor(signs, dtype=_F64)
                rows.append(off)
        self.offsets_rad = torch.stack(rows)  # (H, dof); max_faulty = 1: 0, then joint j at +s and -s
        S = self.subset_masks.shape[0]
        if n_faulty_prior is not None:
            prior = torch.tensor([n_faulty_prior[int(k)] / math.comb(dof, int(k)) for k in sizes], dtype=_F64)
        elif no_fault_prior is None:
            prior = torch.full((S,), 1.0 / S, dtype=_F64)
        else:
            prior = torch.cat((torch.tensor([no_fault_prior], dtype=_F64),
                               torch.full((S - 1,), (1.0 - no_fault_prior) / (S - 1), dtype=_F64)))
        self.log_prior = torch.log(prior)
        extra = (f", window={self.window}" if self.window != 1 else "") + \
                (f", no_fault_prior={_g(no_fault_prior)}" if no_fault_prior is not None else "") + \
                (f", max_faulty={self.max_faulty}" if self.max_faulty != 1 else "") + \
                (f", n_faulty_prior=[{', '.join(_g(p) for p in n_faulty_prior)}]" if n_faulty_prior is not None else "")
        self.source = (f"bayes(fault_deg={_g(self.fault_deg)}, position_mm={_g(self.position_mm)}, "
                       f"orientation_deg={_g(self.orientation_deg)}{extra})")

    def hypothesis_loglik(self, q: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        """(N, 2 dof + 1) per-sample log-likelihoods (constant dropped) of the hypotheses no fault,
        joint 1 +, joint 1 -, joint 2 +, ...; q (N, dof), pose (N, 4, 4), float64."""
        n, H = q.shape[0], self.offsets_rad.shape[0]
        out = torch.empty(n, H, dtype=_F64)
        wp, wr = 0.5 / self.sigma_mm ** 2, 0.5 / self.sigma_deg ** 2
        chunk = _CHUNK if self.max_faulty == 1 else max(1, _CHUNK * (2 * q.shape[1] + 1) // H)  # the same working set
        for a in range(0, n, chunk):
            qc, Tm = q[a:a + chunk], pose[a:a + chunk]
            m = qc.shape[0]
            Tc = self.robot.fk((qc[:, None, :] + self.offsets_rad).reshape(m * H, -1)).view(m, H, 4, 4)
            ep = (Tm[:, None, :3, 3] - Tc[..., :3, 3]) * 1000.0  # mm
            M = Tm[:, None, :3, :3] @ Tc[..., :3, :3].transpose(-1, -2)  # R_meas R_c^T
            v = torch.stack((M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]), -1)
            tr = M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2]
            # |rotvec| = angle = atan2(2 sin, 2 cos): exact at every angle in [0, pi], no rotvec needed
            ang = torch.rad2deg(torch.atan2(torch.linalg.vector_norm(v, dim=-1), tr - 1.0))
            out[a:a + m] = -(wp * (ep * ep).sum(-1) + wr * ang * ang)
        return out

    @property
    def returns_posteriors(self) -> bool:
        return self.max_faulty == 1

    def subset_log_posteriors(self, q_cmd_rad, pose, t_s=None) -> torch.Tensor:
        """(N, S) log posteriors of the faulty-joint subsets :attr:`subset_masks` (S, dof): per
        (subset, sign combination) the window's log-likelihoods, the 2^k sign combinations of a
        subset of k joints mixed with equal weights (``logsumexp - k log 2``), the log-prior
        added, normalised. For ``max_faulty=1`` the subsets are the classes (:meth:`log_posteriors`)."""
        q, T, starts = self._inputs(q_cmd_rad, pose, t_s)
        ll = causal_window_sum(self.hypothesis_loglik(q, T), self.window, starts)
        n, parts, h = q.shape[0], [], 0
        for k, m in self._groups:
            width = 2 ** k
            block = ll[:, h:h + m * width]
            parts.append(block if k == 0 else torch.logsumexp(block.reshape(n, m, width), dim=-1) - k * math.log(2.0))
            h += m * width
        return torch.log_softmax(torch.cat(parts, dim=1) + self.log_prior, dim=1)

    def log_posteriors(self, q_cmd_rad, pose, t_s=None) -> torch.Tensor:
        """(N, dof + 1) log posteriors of the single-fault classes (see :meth:`diagnose`); with
        ``max_faulty`` > 1 there are no such classes: use :meth:`subset_log_posteriors`."""
        if self.max_faulty != 1:
            raise ValueError(f"bayes with max_faulty={self.max_faulty} has no single-fault classes: use "
                             "subset_log_posteriors or results (joint_prob, map_subset)")
        return self.subset_log_posteriors(q_cmd_rad, pose, t_s)

    def results(self, q_cmd_rad, pose, t_s=None) -> dict:
        """Named results: ``subset_posteriors`` (N, S) over :attr:`subset_masks`, ``joint_prob``
        (N, dof) each joint's marginal probability of being faulty (the sum over the subsets that
        hold it), ``map_subset`` (N, dof) bool the most probable subset; with ``max_faulty=1``
        also ``posteriors`` (N, dof + 1), the classes (the same numbers as the subsets)."""
        P = torch.exp(self.subset_log_posteriors(q_cmd_rad, pose, t_s))
        out = {"subset_posteriors": P, "joint_prob": P @ self.subset_masks.to(_F64),
               "map_subset": self.subset_masks[P.argmax(1)] if P.shape[0] else self.subset_masks[:0]}
        if self.max_faulty == 1:
            out["posteriors"] = P
        return out

    def diagnose(self, q_cmd_rad, pose, t_s=None):
        """``max_faulty=1``: the posteriors (N, dof + 1) of the classes. ``max_faulty`` > 1: the
        mapping :meth:`results` (``joint_prob``, ``map_subset``, ``subset_posteriors``)."""
        if self.max_faulty == 1:
            return torch.exp(self.log_posteriors(q_cmd_rad, pose, t_s))
        return self.results(q_cmd_rad, pose, t_s)


# --------------------------------------------------------------------------------------------
# ls
# --------------------------------------------------------------------------------------------
@dataclass
class LsFit:
    """What :meth:`LeastSquares.fit` found, per sample (window): ``offset_deg`` (N, dof) each
    joint's single-joint offset estimate; ``cost`` (N, dof) its weighted residual cost;
    ``information`` (N, dof) ``sum J_j^T W J_j`` (1 / variance of the estimate, 1/deg^2);
    ``chosen`` (N,) the best-fitting joint (1-based); ``decision`` (N,) 0 where ``|offset|`` of
    the chosen joint is under the threshold, else ``chosen``; ``posterior`` (N, dof + 1)."""

    offset_deg: torch.Tensor
    cost: torch.Tensor
    information: torch.Tensor
    chosen: torch.Tensor
    decision: torch.Tensor
    posterior: torch.Tensor


@dataclass
class LsJointFit:
    """What :meth:`LeastSquares.fit_all` found, per sample (window), every joint's offset fitted
    at once: ``offset_deg`` (N, dof); ``std_deg`` (N, dof) each estimate's standard deviation
    (the square root of the diagonal of ``(sum J^T W J + I / offset_prior_deg^2)^-1``, under the
    stated noise); ``cost`` (N,) the weighted residual cost there; ``faulty`` (N, dof) bool
    ``|offset| >= threshold_deg``; ``joint_prob`` (N, dof) ``sigmoid(0.5 (offset^2 -
    threshold^2) / std^2)``, >= 0.5 exactly where ``faulty``."""

    offset_deg: torch.Tensor
    std_deg: torch.Tensor
    cost: torch.Tensor
    faulty: torch.Tensor
    joint_prob: torch.Tensor


@BASELINES.register("ls")
class LeastSquares(Baseline):
    """Weighted least squares on the pose Jacobian of the commanded joints.

    Residual ``r = [p_meas - p(q_cmd) mm, rotvec(R_meas R(q_cmd)^T) deg]`` (6,), weights ``W =
    diag(1/sp^2 x3, 1/sr^2 x3)`` (floored sigmas: noise-free is the identity in mm / deg, up to a
    common scale), ``J`` the 6 x dof base-frame Jacobian (mm/deg, deg/deg). For each joint j
    alone ``delta_j = argmin sum_window |W^1/2 (r - J_j delta)|^2 = sum J_j^T W r / sum J_j^T W J_j``
    with cost ``c_j`` the minimum. The chosen joint is ``argmin c_j``; the decision is no fault if
    ``|delta_chosen| < threshold_deg`` (default ``fault_deg / 2``, halfway between no fault and the
    expected offset), else the chosen joint.

    Posteriors: the softmax of the logits ``s_j = -0.5 (c_j - c_min)`` (the joints' profile
    log-likelihoods) and ``s_0 = 0.5 (threshold^2 - delta_chosen^2) I_chosen`` (``I = sum J^T W J``
    the estimate's information; with the linear fit ``s_0 - s_chosen`` is the log-likelihood
    ratio of no fault against the best fit, ``-0.5 (c_0 - c_chosen)``, plus a penalty ``0.5
    threshold^2 I`` for the fitted offset), so that ``s_0 > s_chosen = max s_j`` exactly when
    ``|delta_chosen| < threshold``: probabilities that sum to 1 and whose argmax is the decision.

    ``gauss_newton_iters`` = n > 0: each ``delta_j`` refined n times with the true FK (``r`` and
    ``J_j`` recomputed at ``q_cmd + delta_j e_j`` on every sample of the window, ``delta_j +=
    sum J_j^T W r / sum J_j^T W J_j``), then ``c_j`` evaluated exactly there.

    ``joints="all"``: several faulty joints at once (:meth:`fit_all`): every joint's offset
    fitted together, ``delta = argmin sum_window |W^1/2 r(q_i + delta)|^2 + |delta|^2 /
    offset_prior_deg^2`` (a zero-mean Gaussian prior of ``offset_prior_deg`` per joint, which keeps
    the fit defined where the window does not pin every joint down: one pose of a 7-joint arm, a
    singular configuration); linear at ``q_cmd`` (``(A + P) delta = b``, ``A = sum J^T W J``, ``b =
    sum J^T W r``), then ``gauss_newton_iters`` steps ``delta += (A + P)^-1 (b - P delta)`` with
    ``A``, ``b`` recomputed at ``q_i + delta`` (true FK and Jacobian) on every sample of the
    window. A joint is called faulty where ``|delta_j| >= threshold_deg``. :meth:`diagnose` then
    returns the mapping :meth:`results` (``joint_prob``, ``offset_deg``, ``faulty``).
    """

    name = "ls"

    def __init__(self, robot: Robot, fault_deg: float = 0.5, threshold_deg: Optional[float] = None,
                 position_mm: float = 0.0, orientation_deg: float = 0.0, window: int = 1,
                 gauss_newton_iters: int = 0, joints: str = "one", offset_prior_deg: float = 10.0):
        super().__init__(robot, position_mm, orientation_deg, window)
        self.fault_deg = _checks.positive("fault_deg", _checks.finite("fault_deg", fault_deg))
        self.threshold_deg = (self.fault_deg / 2 if threshold_deg is None else
                              _checks.positive("threshold_deg", _checks.finite("threshold_deg", threshold_deg)))
        self.gauss_newton_iters = _checks.integer("gauss_newton_iters", gauss_newton_iters, 0, MAX_GN_ITERS)
        self.joints = _checks.one_of("joints", joints, ("one", "all"))
        self.offset_prior_deg = _checks.positive("offset_prior_deg", _checks.finite("offset_prior_deg", offset_prior_deg))
        self.weights = torch.tensor([1 / self.sigma_mm ** 2] * 3 + [1 / self.sigma_deg ** 2] * 3, dtype=_F64)
        extra = (f", window={self.window}" if self.window != 1 else "") + \
                (f", gauss_newton_iters={self.gauss_newton_iters}" if self.gauss_newton_iters else "") + \
                (f", joints=all, offset_prior_deg={_g(self.offset_prior_deg)}" if self.joints == "all" else "")
        self.source = (f"ls(threshold_deg={_g(self.threshold_deg)}, position_mm={_g(self.position_mm)}, "
                       f"orientation_deg={_g(self.orientation_deg)}{extra})")

    @property
    def returns_posteriors(self) -> bool:
        return self.joints == "one"

    # ---- pieces ------------------------------------------------------------------------------
    @staticmethod
    def residual(T_model: torch.Tensor, T_meas: torch.Tensor) -> torch.Tensor:
        """(..., 6) ``[p_meas - p mm, rotvec(R_meas R^T) deg]`` of poses (..., 4, 4)
        (:func:`ur10fd.learn.features.pose_residual`)."""
        return pose_residual(T_meas, T_model)

    def _linear_sums(self, q: torch.Tensor, T: torch.Tensor):
        """Per sample: (J^T W r (N, dof), diag J^T W J (N, dof), r^T W r (N,)) at q_cmd."""
        n, dof, w = q.shape[0], self.robot.dof, self.weights
        aWr, aWa, rWr = (torch.empty(n, dof, dtype=_F64), torch.empty(n, dof, dtype=_F64), torch.empty(n, dtype=_F64))
        for a in range(0, n, _CHUNK):
            J, Tn = pose_jacobian(self.robot, q[a:a + _CHUNK], with_pose=True)
            r = self.residual(Tn, T[a:a + _CHUNK])
            WJ = J * w[:, None]
            aWr[a:a + _CHUNK] = torch.einsum("nij,ni->nj", WJ, r)
            aWa[a:a + _CHUNK] = (WJ * J).sum(1)
            rWr[a:a + _CHUNK] = (r * r * w).sum(1)
        return aWr, aWa, rWr

    def _at_offsets(self, q: torch.Tensor, T: torch.Tensor, starts: torch.Tensor, delta_deg: torch.Tensor):
        """Window sums, for each window end k and joint j, at ``q_i + delta_deg[k, j] e_j`` for the
        samples i of k's window: (J_j^T W r, J_j^T W J_j, r^T W r), each (N, dof), exact.

        The chain split at joint j (:func:`ur10fd.sim.jacobian.split_frames`: ``T = P S``, and
        with joint j offset ``T(delta) = P Rz(delta) S``) makes everything a function of ``(cos delta, sin delta)``
        with per-sample coefficients: the position ``K + c A + s B`` (``A = x s_x + y s_y``, ``B =
        y s_x - x s_y``, ``K = o + z s_z``, x, y, z, o P's columns, s S's translation), the
        rotation residual ``R_meas R(delta)^T = c M_c + s M_s + M_z`` (``G = R_meas S_R^T``: ``M_c
        = g_x x^T + g_y y^T``, ``M_s = g_x y^T - g_y x^T``, ``M_z = g_z z^T``), and the Jacobian
        column ``[z x (c A + s B), z]``; so each evaluation is a few elementwise passes."""
        n, dof, win = q.shape[0], self.robot.dof, self.window
        wp, wr = float(self.weights[0]), float(self.weights[3])
        sums = torch.zeros(3, n, dof, dtype=_F64)
        for a in range(0, n, _CHUNK):
            b = min(n, a + _CHUNK)
            lo = max(0, a - win + 1)  # the earliest sample a window ending in [a, b) may hold
            P, S = split_frames(self.robot, q[lo:b])  # (L, dof, 3, 4), (L, dof, 4, 4)
            x, y, z, o = P.unbind(-1)
            sx, sy, sz = S[..., 0, 3, None], S[..., 1, 3, None], S[..., 2, 3, None]
            A, B = x * sx + y * sy, y * sx - x * sy
            D = (T[lo:b, None, :3, 3] - (o + z * sz)) * 1000.0  # p_meas - K, mm
            zA = torch.linalg.cross(z, A, dim=-1) * MM_PER_DEG_PER_M_PER_RAD  # mm/deg
            zB = torch.linalg.cross(z, B, dim=-1) * MM_PER_DEG_PER_M_PER_RAD
            G = T[lo:b, None, :3, :3] @ S[..., :3, :3].transpose(-1, -2)  # (L, dof, 3, 3)
            gx, gy, gz = G[..., 0, None], G[..., 1, None], G[..., 2, None]  # columns, (L, dof, 3, 1)
            xT, yT, zT = x[..., None, :], y[..., None, :], z[..., None, :]
            Ms = (gx * yT - gy * xT, gx * xT + gy * yT, gz * zT)  # M_s, M_c, M_z
            vs, vc, vz = (_antisym(M) for M in Ms)
            ts, tc, tz = (0.5 * (M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2]) for M in Ms)
            tz = tz - 0.5
            # the 3-vectors component first, (3, L, dof): the loop's dot products are then 3 slices
            D, A, B, zA, zB, vs, vc, vz, zc = (t.movedim(-1, 0).contiguous() for t in
                                                (D, A * 1000.0, B * 1000.0, zA, zB, vs, vc, vz, z))
            rad = torch.deg2rad(delta_deg[a:b])
            c, s = torch.cos(rad), torch.sin(rad)  # (m, dof): window end k's offsets
            k = torch.arange(a, b)
            for d in range(min(win, b)):
                if a - d >= 0:  # rows k - d of the chunk's samples: a slice
                    sel = slice(a - d - lo, b - d - lo)
                else:
                    sel = (k - d).clamp(min=0) - lo
                ok = ((k - d) >= starts[k]).to(_F64)[:, None]  # (m, 1): sample k - d is in k's window
                ep = D[:, sel] - c * A[:, sel] - s * B[:, sel]  # (3, m, dof) mm
                v = c * vc[:, sel] + s * vs[:, sel] + vz[:, sel]
                cos_r = c * tc[sel] + s * ts[sel] + tz[sel]
                sin_r = torch.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                small = sin_r < 1e-8
                scale = torch.where(small, 1.0 + sin_r * sin_r / 6.0,
                                    torch.atan2(sin_r, cos_r) / torch.where(small, torch.ones_like(sin_r), sin_r))
                er = v * torch.rad2deg(scale)  # (3, m, dof) deg
                wide = cos_r < 0.0
                if bool(wide.any()):  # a residual over 90 deg: the general rotvec there
                    Mw = (c[..., None, None] * Ms[1][sel] + s[..., None, None] * Ms[0][sel] + Ms[2][sel])[wide]
                    er[:, wide] = torch.rad2deg(matrix_to_rotvec(Mw)).T
                ap = c * zA[:, sel] + s * zB[:, sel]  # dp/d(delta), mm/deg
                zi = zc[:, sel]
                sums[0, a:b] += ok * (wp * (ap * ep).sum(0) + wr * (zi * er).sum(0))
                sums[1, a:b] += ok * (wp * (ap * ap).sum(0) + wr * (zi * zi).sum(0))
                sums[2, a:b] += ok * (wp * (ep * ep).sum(0) + wr * (er * er).sum(0))
        return sums[0], sums[1], sums[2]

    def fit(self, q_cmd_rad, pose, t_s=None) -> LsFit:
        """Every joint's offset and cost, the decision and the posteriors (see the class)."""
        q, T, starts = self._inputs(q_cmd_rad, pose, t_s)
        n = q.shape[0]
        aWr, aWa, rWr = (causal_window_sum(x, self.window, starts) for x in self._linear_sums(q, T))
        delta = aWr / aWa  # a revolute joint always turns the tool: aWa >= 1 / sigma_deg^2 > 0
        cost = (rWr[:, None] - aWr * delta).clamp(min=0.0)
        if self.gauss_newton_iters:
            for _ in range(self.gauss_newton_iters):
                gWr, gWa, _ = self._at_offsets(q, T, starts, delta)
                delta = delta + gWr / gWa
            _, aWa, cost = self._at_offsets(q, T, starts, delta)
        rows = torch.arange(n)
        j = torch.argmin(cost, dim=1) if n else torch.zeros(0, dtype=torch.int64)
        d_abs, info = delta[rows, j].abs(), aWa[rows, j]
        thr = self.threshold_deg
        none = d_abs < thr
        s0 = 0.5 * (thr - d_abs) * (thr + d_abs) * info  # the sign of thr - |delta|, exactly
        s0 = torch.where(none, s0.clamp(min=_LS_TIE), s0.clamp(max=-_LS_TIE))
        logits = torch.cat((s0[:, None], -0.5 * (cost - cost[rows, j][:, None])), dim=1)
        post = torch.softmax(logits, dim=1)
        chosen = j + 1
        return LsFit(delta, cost, aWa, chosen, torch.where(none, torch.zeros_like(chosen), chosen), post)

    # ---- every joint at once (joints=all) --------------------------------------------------
    def _normal_terms(self, q: torch.Tensor, T: torch.Tensor):
        """Per sample at q (M, dof): (J^T W J (M, dof, dof), J^T W r (M, dof), r^T W r (M,))."""
        w = self.weights
        J, Tn = pose_jacobian(self.robot, q, with_pose=True)
        r = self.residual(Tn, T)
        WJ = J * w[:, None]
        return torch.einsum("nid,nie->nde", WJ, J), torch.einsum("nid,ni->nd", WJ, r), (r * r * w).sum(1)

    def _joint_sums(self, q: torch.Tensor, T: torch.Tensor, starts: torch.Tensor, delta_deg=None):
        """Window sums (A (N, dof, dof), b (N, dof), c (N,)) of :meth:`_normal_terms`, for each
        window end k at ``q_i + delta_deg[k]`` for the samples i of k's window (None: at q_i)."""
        n, dof = q.shape
        if delta_deg is None:
            parts = [self._normal_terms(q[a:a + _CHUNK], T[a:a + _CHUNK]) for a in range(0, n, _CHUNK)]
            if not parts:
                return torch.zeros(0, dof, dof, dtype=_F64), torch.zeros(0, dof, dtype=_F64), torch.zeros(0, dtype=_F64)
            return tuple(causal_window_sum(torch.cat(x), self.window, starts) for x in zip(*parts))
        A, b, c = torch.zeros(n, dof, dof, dtype=_F64), torch.zeros(n, dof, dtype=_F64), torch.zeros(n, dtype=_F64)
        rad, idx = torch.deg2rad(delta_deg), torch.arange(n)
        for d in range(min(self.window, n)):
            k = idx[d:]
            k = k[(k - d) >= starts[k]]  # window ends whose window holds sample k - d
            for a in range(0, len(k), _CHUNK):
                kk = k[a:a + _CHUNK]
                dA, db, dc = self._normal_terms(q[kk - d] + rad[kk], T[kk - d])
                A[kk] += dA
                b[kk] += db
                c[kk] += dc
        return A, b, c

    def fit_all(self, q_cmd_rad, pose, t_s=None) -> LsJointFit:
        """Every joint's offset at once, per sample (window): see the class (``joints="all"``)."""
        q, T, starts = self._inputs(q_cmd_rad, pose, t_s)
        n, dof = q.shape
        P = torch.eye(dof, dtype=_F64) / self.offset_prior_deg ** 2
        A, b, c = self._joint_sums(q, T, starts)
        delta = torch.linalg.solve(A + P, b[..., None])[..., 0]
        cost = c - 2 * (b * delta).sum(-1) + torch.einsum("nd,nde,ne->n", delta, A, delta)  # the linear model's
        if self.gauss_newton_iters:
            for _ in range(self.gauss_newton_iters):
                A, b, _ = self._joint_sums(q, T, starts, delta)
                delta = delta + torch.linalg.solve(A + P, (b - delta @ P)[..., None])[..., 0]
            A, _, cost = self._joint_sums(q, T, starts, delta)
        var = torch.diagonal(torch.linalg.inv(A + P), dim1=-2, dim2=-1) if n else torch.zeros(0, dof, dtype=_F64)
        thr = self.threshold_deg
        d_abs = delta.abs()
        logit = 0.5 * (d_abs - thr) * (d_abs + thr) / var
        return LsJointFit(delta, var.sqrt(), cost.clamp(min=0.0), d_abs >= thr, torch.sigmoid(logit))

    # ---- answers -----------------------------------------------------------------------------
    def estimate_offsets_deg(self, q_cmd_rad, pose, t_s=None) -> torch.Tensor:
        """(N, dof) float64 per sample (window): ``joints="one"``: joint j's offset (deg) if it
        alone were faulty; ``joints="all"``: every joint's offset fitted together."""
        if self.joints == "all":
            return self.fit_all(q_cmd_rad, pose, t_s).offset_deg
        return self.fit(q_cmd_rad, pose, t_s).offset_deg

    def results(self, q_cmd_rad, pose, t_s=None) -> dict:
        """Named results. ``joints="one"``: ``posteriors`` (N, dof + 1), ``joint_prob`` (N, dof)
        (the classes' posteriors: one faulty joint at most), ``offset_deg`` (N, dof) the chosen
        joint's offset, 0 on the others. ``joints="all"``: ``joint_prob``, ``offset_deg`` every
        joint's, ``faulty`` (N, dof) bool (:class:`LsJointFit`)."""
        if self.joints == "all":
            f = self.fit_all(q_cmd_rad, pose, t_s)
            return {"joint_prob": f.joint_prob, "offset_deg": f.offset_deg, "faulty": f.faulty}
        f = self.fit(q_cmd_rad, pose, t_s)
        rows, j = torch.arange(len(f.chosen)), f.chosen - 1
        off = torch.zeros_like(f.offset_deg)
        off[rows, j] = f.offset_deg[rows, j]
        return {"posteriors": f.posterior, "joint_prob": f.posterior[:, 1:], "offset_deg": off}

    def diagnose(self, q_cmd_rad, pose, t_s=None):
        """``joints="one"``: the posteriors (N, dof + 1); ``joints="all"``: the mapping :meth:`results`."""
        if self.joints == "all":
            return self.results(q_cmd_rad, pose, t_s)
        return self.fit(q_cmd_rad, pose, t_s).posterior
