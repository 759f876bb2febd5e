"""Per-sample stages for the online monitor: kinematics, features, normalisation, network and posteriors of one sample on NumPy buffers, each checked against the batched stages at construction."""

from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np
import torch

from ur10fd.io.checkpoint import Diagnoser
from ur10fd.learn.features import EVIDENCE_DEG, EVIDENCE_MM, POLAR_FLOOR_DEG, POLAR_FLOOR_MM, FeatureKind, get_features
from ur10fd.learn.models import ACTIVATIONS, FeedForward
from ur10fd.learn.normalisation import MinMaxScaler, ZScoreScaler
from ur10fd.sim.fk import SampleKinematics, compile_chain  # noqa: F401 (SampleKinematics re-exported)
from ur10fd.sim.jacobian import MM_PER_DEG_PER_M_PER_RAD
from ur10fd.sim.kinematics import Robot

#: The feature kinds the NumPy fast path computes itself.
FAST_FEATURES = ("pose_rpy", "residual", "residual_polar", "evidence")
_DEG = 180.0 / math.pi
_TINY = float(np.finfo(np.float64).tiny)
_POLAR_MM, _POLAR_DEG = POLAR_FLOOR_MM, POLAR_FLOOR_DEG
_EVIDENCE_WP, _EVIDENCE_WR = EVIDENCE_MM ** -2, EVIDENCE_DEG ** -2
_MM_PER_DEG = MM_PER_DEG_PER_M_PER_RAD


# --------------------------------------------------------------------------------------------
# Per-sample kinematics, features, normalisation, network, posteriors
# --------------------------------------------------------------------------------------------
def _ndtr():
    """A NumPy ufunc for the standard normal CDF ``(1 + erf(x / sqrt 2)) / 2`` (SciPy's, when
    installed), or None."""
    try:
        from scipy.special import ndtr
    except ImportError:  # SciPy is optional: GELU then runs through torch on the buffer
        return None
    return ndtr


def _numpy_activation(name: str) -> Optional[Callable[[np.ndarray, np.ndarray], None]]:
    """In-place NumPy version ``act(h, tmp)`` of a model activation (``tmp``: a scratch buffer of
    h's size), or None if there is none here."""
    if name == "tanh":
        return lambda h, tmp: np.tanh(h, out=h)
    if name == "relu":
        return lambda h, tmp: np.maximum(h, 0, out=h)
    if name == "sigmoid":
        def sigmoid(h, tmp):
            np.negative(h, out=h)
            np.exp(h, out=h)
            h += 1
            np.reciprocal(h, out=h)
        return sigmoid
    if name == "silu":  # x / (1 + exp(-x)), as torch
        def silu(h, tmp):
            np.negative(h, out=tmp)
            np.exp(tmp, out=tmp)
            tmp += 1
            h /= tmp
        return silu
    if name == "gelu":  # the exact GELU (torch's default): x Phi(x) = x / 2 (1 + erf(x / sqrt 2))
        ndtr = _ndtr()
        if ndtr is None:
            def gelu_torch(h, tmp):
                np.copyto(h, torch.nn.functional.gelu(torch.from_numpy(h)).numpy())
            return gelu_torch

        def gelu(h, tmp):
            ndtr(h, out=tmp)
            h *= tmp
        return gelu
    return None


def _affine_scaler(scaler) -> Optional[tuple[np.ndarray, np.ndarray, Optional[tuple[float, float]]]]:
    """A scaler as ``u = (f - offset) / scale`` then clipped to ``(lo, hi)`` (or not), float64,
    exactly the arithmetic of its ``transform`` on float64 features; None for another kind."""
    if isinstance(scaler, MinMaxScaler):
        span = torch.clamp(scaler.xmax - scaler.xmin, min=scaler.eps)
        return scaler.xmin.numpy().astype(np.float64), span.numpy().astype(np.float64), (0.0, 1.0) if scaler.clip else None
    if isinstance(scaler, ZScoreScaler):
        std = torch.clamp(scaler.std, min=scaler.eps)
        clip = None if scaler.clip is None else (-scaler.clip, scaler.clip)
        return scaler.mean.numpy().astype(np.float64), std.numpy().astype(np.float64), clip
    return None


#: Entries of a folded constant at most this large are rounding residue of an exact zero (as in
#: ur10fd.sim.fk); the compiled chain skips them (a pose changes by less than 1e-15).
def check_motion(robot, n: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The start-up checks' samples: ``n`` random commanded joints (float64), their nominal
    poses and measured poses off them in the base frame (a few mm, up to about a degree)."""
    from ur10fd.sim.rotations import rotvec_to_matrix

    g = torch.Generator().manual_seed(1)
    q = (torch.rand(n, robot.dof, generator=g, dtype=torch.float64) - 0.5) * 2 * math.pi
    nominal = robot.fk(q)
    delta = torch.zeros(n, 4, 4, dtype=torch.float64)
    delta[:, :3, :3] = rotvec_to_matrix((torch.rand(n, 3, generator=g, dtype=torch.float64) - 0.5) * 0.03)
    delta[:, :3, 3] = (torch.rand(n, 3, generator=g, dtype=torch.float64) - 0.5) * 0.01
    delta[:, 3, 3] = 1.0
    return q, nominal, delta @ nominal


class SampleDiagnoser:
    """Pose -> features -> the training scaler -> network -> posteriors, for one sample.
    ``__call__(pose (4, 4), nominal=None, q_cmd=None)`` returns ``(posteriors (C,), features (F,),
    scaled features (F,))``, NumPy views of internal buffers (valid until the next call).
    ``nominal``: the nominal pose (FK of ``q_cmd``) of a residual feature kind; given ``q_cmd``
    only, it is computed here (the fast path: ``robot``'s chain compiled by :func:`compile_chain`,
    fused with the features; otherwise :class:`SampleKinematics`), so a source need not
    (:attr:`computes_nominal`).

    ``fast`` (default): ``pose_rpy`` or ``residual`` features, a ``minmax`` or ``zscore`` scaler
    and a :class:`FeedForward` network on NumPy buffers, in the network's dtype; anything else, or
    ``fast=False``, runs the package's batched stage functions on a batch of one. The fast path is
    checked against the batched one at construction (residual features on random commanded
    joints and a measured pose perturbed off the nominal one).
    ``robot``: the arm (default the diagnoser's, :attr:`Diagnoser.robot`).
    """

    def __init__(self, diagnoser: Diagnoser, fast: bool = True, check: bool = True, robot: Optional[Robot] = None):
        self._bind(diagnoser, robot)
        self.n_classes = len(diagnoser.class_names) or self.dof + 1
        model = diagnoser.model
        self.dtype = next(model.parameters()).dtype
        with torch.no_grad():  # the model's own sizes, before buffers are laid out for them
            try:
                out = model(torch.zeros(1, self.n_features, dtype=self.dtype))
            except RuntimeError as exc:
                raise ValueError(f"{diagnoser.source}: the model does not take the {self.n_features} "
                                 f"{diagnoser.feature} features: {str(exc).splitlines()[0] if str(exc) else exc}") from None
        if tuple(out.shape) != (1, self.n_classes):
            raise ValueError(f"{diagnoser.source}: the model has {out.shape[-1]} outputs but {self.n_classes} classes")
        np_dtype = np.float64 if self.dtype == torch.float64 else np.float32
        cal = getattr(diagnoser, "calibration", None)  # the posterior calibration diagnose() applies
        self._cal = None if cal is None or cal.is_identity else cal
        self._f = np.empty(self.n_features)
        self._u64 = np.empty(self.n_features)
        affine = _affine_scaler(diagnoser.scaler)
        self.fast = bool(fast) and affine is not None and self._fast_supported(model)
        if self.fast:
            self._offset, self._scale, self._clip = affine
            self._np_dtype = np_dtype
            if self.features.needs_nominal:  # the nominal pose: the chain compiled to straight-line floats
                self._fk = compile_chain(self.robot.folded_transforms, axes=self.features.name == "evidence")
            self._u = np.empty(self.n_features, dtype=np_dtype)
            self._gain = model.in_gain.detach().numpy().astype(np_dtype)
            self._bias = model.in_bias.detach().numpy().astype(np_dtype)
            self._act = _numpy_activation(model.activation)
            linears = [m for m in model.net if isinstance(m, torch.nn.Linear)]
            self._W = [lin.weight.detach().numpy().astype(np_dtype).copy() for lin in linears]
            self._b = [lin.bias.detach().numpy().astype(np_dtype).copy() for lin in linears]
            self._h = [np.empty(w.shape[0], dtype=np_dtype) for w in self._W]
            self._tmp = [np.empty(w.shape[0], dtype=np_dtype) for w in self._W]
            self._p = np.empty(self.n_classes, dtype=np_dtype)
        if check:
            self._self_check()

    def _bind(self, diagnoser: Diagnoser, robot: Optional[Robot]) -> None:
        """The diagnoser, its feature kind and names, and the arm (``robot``; default the trained
        one where the features need the nominal pose): what every per-sample diagnoser starts from."""
        self.diagnoser = diagnoser
        self.features: FeatureKind = get_features(diagnoser.feature)
        self.dof = diagnoser.robot_dof
        if robot is not None and robot.dof != self.dof:
            raise ValueError(f"robot {robot.name!r} has {robot.dof} joints but {diagnoser.source} diagnoses {self.dof}")
        self.robot = robot
        if self.robot is None and self.features.needs_nominal:
            self.robot = diagnoser.robot  # the trained arm: the nominal poses are its FK
        self._kin: Optional[SampleKinematics] = None
        self.feature_names = self.features.feature_names(self.dof)
        self.n_features = len(self.feature_names)

    def _fast_supported(self, model) -> bool:
        if self.features.name not in FAST_FEATURES or not isinstance(model, FeedForward):
            return False
        if _numpy_activation(model.activation) is None:
            return False
        kinds = [type(m) for m in model.net]
        allowed = (torch.nn.Linear, ACTIVATIONS[model.activation], torch.nn.Dropout)
        return all(k in allowed for k in kinds)

    def nominal(self, q_cmd: np.ndarray) -> np.ndarray:
        """The nominal pose (4, 4) of ``q_cmd`` (a view of an internal buffer)."""
        if self._kin is None:
            if self.robot is None:
                raise ValueError(f"feature kind {self.features.name!r} needs the robot for the nominal pose")
            self._kin = SampleKinematics(self.robot)
        return self._kin(np.asarray(q_cmd, dtype=np.float64))

    @property
    def computes_nominal(self) -> bool:
        """Whether a call computes the nominal pose itself from ``q_cmd`` (the fast residual path:
        its own FK, fused with the features), so a source need not hand it over."""
        return self.fast and self.features.needs_nominal

    def __call__(self, pose: np.ndarray, nominal: Optional[np.ndarray] = None, q_cmd: Optional[np.ndarray] = None):
        if self.features.needs_q_cmd and q_cmd is None:
            raise ValueError(f"feature kind {self.features.name!r} needs the commanded joints q_cmd")
        if not self.fast:
            if self.features.needs_nominal and nominal is None:
                nominal = self.nominal(q_cmd)
            return self._batched(pose, nominal, q_cmd)
        f = self._f
        if self.features.name == "pose_rpy":
            # pose_rpy: [x, y, z] mm and ZYX [roll, pitch, yaw] deg (ur10fd.learn.features.zyx_euler_deg)
            f[0] = pose[0, 3] * 1000.0
            f[1] = pose[1, 3] * 1000.0
            f[2] = pose[2, 3] * 1000.0
            r00, r10, r20 = pose[0, 0], pose[1, 0], pose[2, 0]
            f[3] = math.degrees(math.atan2(pose[2, 1], pose[2, 2]))
            f[4] = math.degrees(math.atan2(-r20, math.sqrt(r00 * r00 + r10 * r10)))
            f[5] = math.degrees(math.atan2(r10, r00))
        elif self.features.name == "residual":
            f[:] = self._residual(pose, nominal, q_cmd)
        elif self.features.name == "evidence":
            self._evidence(pose, nominal, q_cmd)
        else:
            self._residual_polar(pose, nominal, q_cmd)
        u64 = self._u64
        np.subtract(f, self._offset, out=u64)
        np.divide(u64, self._scale, out=u64)
        if self._clip is not None:
            np.clip(u64, self._clip[0], self._clip[1], out=u64)
        v = self._u  # the network's input map, in its dtype
        v[:] = u64
        v *= self._gain
        v += self._bias
        x = v
        last = len(self._W) - 1
        for i, (W, b, h) in enumerate(zip(self._W, self._b, self._h)):
            np.dot(W, x, out=h)
            h += b
            if i < last:
                self._act(h, self._tmp[i])
            x = h
        if self._cal is not None:  # the calibrated logits (float64), as Diagnoser.diagnose
            x = self._cal.numpy_apply(x)
        p = self._p
        np.subtract(x, x.max(), out=p)
        np.exp(p, out=p)
        p /= p.sum()
        # the scaled features are returned before the input map (u64 holds them)
        return p, f, u64

    def _residual(self, pose: np.ndarray, nominal: Optional[np.ndarray], q_cmd: np.ndarray) -> list:
        """``residual``'s values as Python floats: the nominal pose (given, or the compiled
        FK of the commanded joints, :func:`compile_chain`), p_meas - p_nom mm,
        rotvec(R_meas R_nom^T) deg, sin q, cos q (the arithmetic of
        ur10fd.learn.features.residual and rotvec, per sample)."""
        q = q_cmd.tolist() if isinstance(q_cmd, np.ndarray) else [float(v) for v in q_cmd]
        sin, cos = [math.sin(v) for v in q], [math.cos(v) for v in q]
        if nominal is None:
            self._chain_out = v = self._fk(cos, sin)  # evidence's chain: the joints' axes follow the pose
            a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23 = v[:12]
        else:
            (a00, a01, a02, a03), (a10, a11, a12, a13), (a20, a21, a22, a23) = nominal[:3].tolist()
        (p00, p01, p02, p03), (p10, p11, p12, p13), (p20, p21, p22, p23) = pose[:3].tolist()
        # R = R_meas R_nom^T
        r00, r01, r02 = p00 * a00 + p01 * a01 + p02 * a02, p00 * a10 + p01 * a11 + p02 * a12, p00 * a20 + p01 * a21 + p02 * a22
        r10, r11, r12 = p10 * a00 + p11 * a01 + p12 * a02, p10 * a10 + p11 * a11 + p12 * a12, p10 * a20 + p11 * a21 + p12 * a22
        r20, r21, r22 = p20 * a00 + p21 * a01 + p22 * a02, p20 * a10 + p21 * a11 + p22 * a12, p20 * a20 + p21 * a21 + p22 * a22
        vx, vy, vz = 0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)
        s = math.sqrt(vx * vx + vy * vy + vz * vz)
        c = 0.5 * (r00 + r11 + r22 - 1.0)
        theta = math.atan2(s, c)
        if c >= 0:
            k = theta / s if s > 0 else 1.0
            rx, ry, rz = vx * k * _DEG, vy * k * _DEG, vz * k * _DEG
        else:  # beyond 90 deg: the axis from the symmetric part (R + R^T) / 2 - c I (as rotvec)
            d = (r00 - c, r11 - c, r22 - c)
            j = d.index(max(d))
            col = ((d[0], 0.5 * (r01 + r10), 0.5 * (r02 + r20)), (0.5 * (r01 + r10), d[1], 0.5 * (r12 + r21)),
                   (0.5 * (r02 + r20), 0.5 * (r12 + r21), d[2]))[j]
            k = theta / math.sqrt(max(d[j], _TINY) * (1.0 - c))
            if col[0] * vx + col[1] * vy + col[2] * vz < 0:
                k = -k
            rx, ry, rz = col[0] * k * _DEG, col[1] * k * _DEG, col[2] * k * _DEG
        self._nominal_rotation = (a00, a01, a02, a10, a11, a12, a20, a21, a22)
        return [(p03 - a03) * 1000.0, (p13 - a13) * 1000.0, (p23 - a23) * 1000.0, rx, ry, rz, *sin, *cos]

    def _residual_polar(self, pose: np.ndarray, nominal: Optional[np.ndarray], q_cmd: np.ndarray) -> None:
        """``residual_polar`` into ``self._f`` (ur10fd.learn.features.residual_polar): the residual,
        then log-magnitude and direction of its position and rotation parts."""
        dx, dy, dz, rx, ry, rz, *rest = self._residual(pose, nominal, q_cmd)
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = self._nominal_rotation
        npos = math.sqrt(dx * dx + dy * dy + dz * dz) + _POLAR_MM
        nrot = math.sqrt(rx * rx + ry * ry + rz * rz) + _POLAR_DEG
        ux, uy, uz, vx, vy, vz = dx / npos, dy / npos, dz / npos, rx / nrot, ry / nrot, rz / nrot
        self._f[:] = [math.log(npos), ux, uy, uz, math.log(nrot), vx, vy, vz,  # then R_nom^T u (the tool frame)
                      a00 * ux + a10 * uy + a20 * uz, a01 * ux + a11 * uy + a21 * uz, a02 * ux + a12 * uy + a22 * uz,
                      a00 * vx + a10 * vy + a20 * vz, a01 * vx + a11 * vy + a21 * vz, a02 * vx + a12 * vy + a22 * vz,
                      *rest]

    def _evidence(self, pose: np.ndarray, nominal: Optional[np.ndarray], q_cmd: np.ndarray) -> None:
        """``evidence`` into ``self._f`` (ur10fd.learn.features.evidence): the residual, then per
        joint ``s_j = J_j^T W r`` and ``n_j = J_j^T W J_j`` with the Jacobian column of joint j from
        the chain's joint axes and origins (:func:`compile_chain` with ``axes``; the arithmetic of
        ur10fd.sim.jacobian.pose_jacobian), in Python floats."""
        res = self._residual(pose, nominal, q_cmd)
        dof = self.dof
        dx, dy, dz, rx, ry, rz = res[:6]
        sin, cos = res[6:6 + dof], res[6 + dof:]
        v = self._chain_out if nominal is None else self._fk(cos, sin)  # one chain evaluation a sample
        px, py, pz = v[3], v[7], v[11]
        wp, wr = _EVIDENCE_WP, _EVIDENCE_WR
        s_out, n_out = [], []
        for i in range(12, 12 + 6 * dof, 6):
            zx, zy, zz, ox, oy, oz = v[i:i + 6]
            ex, ey, ez = px - ox, py - oy, pz - oz
            lx, ly, lz = (zy * ez - zz * ey) * _MM_PER_DEG, (zz * ex - zx * ez) * _MM_PER_DEG, (zx * ey - zy * ex) * _MM_PER_DEG
            s_out.append(wp * (lx * dx + ly * dy + lz * dz) + wr * (zx * rx + zy * ry + zz * rz))
            n_out.append(wp * (lx * lx + ly * ly + lz * lz) + wr * (zx * zx + zy * zy + zz * zz))
        self._f[:] = [dx, dy, dz, rx, ry, rz, *s_out, *n_out, *sin, *cos]

    @torch.no_grad()
    def _batched(self, pose: np.ndarray, nominal: Optional[np.ndarray], q_cmd: Optional[np.ndarray] = None):
        P = torch.from_numpy(np.asarray(pose, dtype=np.float64))[None]
        N = None if nominal is None else torch.from_numpy(np.asarray(nominal, dtype=np.float64))[None]
        Q = None if q_cmd is None else torch.from_numpy(np.asarray(q_cmd, dtype=np.float64))[None]
        X = self.features(P, N, Q, self.robot)
        U = self.diagnoser.scaler(X)
        post = torch.softmax(self._calibrated(self.diagnoser.model(U.to(self.dtype))), -1)[0]
        return post.numpy(), X[0].numpy(), U[0].numpy()

    def _calibrated(self, outputs: torch.Tensor) -> torch.Tensor:
        """The network's outputs with the diagnoser's posterior calibration applied (none: as they are)."""
        return outputs if self._cal is None else self._cal.apply(outputs)

    def _check_robot(self) -> Optional[Robot]:
        if self.robot is not None:
            return self.robot
        try:
            return self.diagnoser.robot
        except ValueError:  # the trained arm's URDF is not here: a pose-only kind runs unchecked, as before
            return None

    def _self_check(self, n: int = 32) -> None:
        """The per-sample path equals the batched stages on random commanded joints and measured
        poses perturbed off their nominal poses (a few mm, up to about a degree)."""
        robot = self._check_robot()
        if robot is None:
            return
        q, nominal, T = check_motion(robot, n)
        with torch.no_grad():
            X = self.features(T, nominal, q, robot)
            ref = torch.softmax(self._calibrated(self.diagnoser.model(self.diagnoser.scaler(X).to(self.dtype))),
                                -1).to(torch.float64)
        # rounding of the logits reaches the posteriors magnified by the calibration's gain (1 / T)
        tol = (1e-12 if self.dtype == torch.float64 else 1e-5) * max(1.0, self._cal.gain if self._cal else 1.0)
        err = 0.0
        for k in range(n):
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # an overflow: compared below
                # every other sample without its nominal pose: the call computes it (the fast path's own FK)
                p, f, _ = self(T[k].numpy(), None if k % 2 else nominal[k].numpy(), q[k].numpy())
            r = ref[k].numpy()
            finite = np.isfinite(p)
            if (finite != np.isfinite(r)).any() or not np.isfinite(f).all():
                # one path gives NaN / inf where the other does not: the network overflows
                raise ValueError(f"{self.diagnoser.source}: the network's outputs are not finite on some poses and "
                                 "the per-sample and batched paths disagree on which (it overflows); refusing it")
            # both paths NaN at the same place agree: the loop reports those samples as failures
            if finite.any():
                err = max(err, float(np.abs(p[finite] - r[finite]).max()))
            err = max(err, float(np.abs(f - X[k].numpy()).max()) * 1e-3)
        if not err <= tol:
            raise RuntimeError(f"per-sample diagnosis differs from the batched stages by {err:.3g} (> {tol}); "
                               "run with fast=False and report it")


class BaselineSample:
    """A model-based baseline (``ur10fd.learn.baselines``: ``bayes``, ``ls``) as the monitor's
    per-sample diagnoser: the baseline's posteriors of the sample, over its causal window of the
    last ``baseline.window`` samples (state carried from call to call), and the ``residual``
    features of the sample for the scopes. ``__call__(pose, nominal, q_cmd)`` like
    :class:`SampleDiagnoser`."""

    fast = False
    computes_nominal = False

    def __init__(self, baseline, robot: Robot):
        from collections import deque

        self.diagnoser, self.robot = baseline, robot
        self.features: FeatureKind = get_features("residual")
        self.n_features = self.features.dim_for(robot.dof)
        self.n_classes = robot.dof + 1
        self.window = int(getattr(baseline, "window", 1))
        self._q: deque = deque(maxlen=self.window)
        self._pose: deque = deque(maxlen=self.window)

    def reset(self) -> None:
        """Forget the window (after a warm-up, before a new run)."""
        self._q.clear()
        self._pose.clear()

    @torch.no_grad()
    def __call__(self, pose: np.ndarray, nominal: Optional[np.ndarray] = None, q_cmd: Optional[np.ndarray] = None):
        if q_cmd is None:
            raise ValueError("a baseline needs the commanded joints q_cmd")
        self._q.append(np.asarray(q_cmd, dtype=np.float64).copy())
        self._pose.append(np.asarray(pose, dtype=np.float64).copy())
        Q = torch.from_numpy(np.stack(self._q))
        P = torch.from_numpy(np.stack(self._pose))
        post = self.diagnoser.diagnose(Q, P)[-1].numpy()
        X = self.features.compute(Q[-1:], P[-1:], self.robot)[0].numpy()
        return post, X, X
