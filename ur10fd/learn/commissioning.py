"""Commissioning: an arm's own kinematics, a tracker's place and clock, and a marker, from one run.

The measurement model (every frame and clock named):

    T_tracker_marker(t) = inverse(T_base_tracker) @ FK(q(t - time_offset_s)) @ T_tool0_marker

- ``T_tracker_marker(t)``: what the tracker reports, the marker in the tracker's frame, stamped
  ``t`` on the *tracker's* clock;
- ``T_base_tracker`` (the *registration*): the tracker's frame in the robot's base frame (the
  controller's ``base``, the frame of :func:`ur10fd.sim.robot.load_robot`);
- ``T_tool0_marker`` (the *marker*): the marker's frame on the flange (``tool0``);
- ``time_offset_s``: how far the tracker's clock is ahead of the robot's (a pose stamped ``t`` by
  the tracker was taken at robot time ``t - time_offset_s``);
- ``FK(q) = prod_i Origin_i Rz(q_i) @ C_tip``: the arm, base to ``tool0``, its joint origins
  ``Origin_i`` (for a UR arm the six URDF origins of its ``kinematics:`` file; ``C_tip`` is the
  chain's fixed end, the identity for a UR arm); ``q(t)`` the encoders' joints, interpolated at
  robot time ``t`` (a cubic Hermite through the joint samples around it, tangents of the parabola
  through three samples; never extrapolated, never across a gap of the joint stream).

Parameters (one vector, in scaled units so that the identification Jacobian is unit-sized: mm,
mrad, ms): the registration's and the marker's corrections (3 translations, 3 rotations each,
``T = T_seed @ [Cayley(r) t]``), the clock offset, and per joint origin 3 translations (in the
origin's parent frame) and 3 rotations (in its own frame): ``Origin_i = Trans(t0 + dt) R0 Cayley(dr)``,
13 + 6 dof in all. Residuals: per sample, the position error in the tracker's frame (mm) and the
rotation error in the marker's frame (``vee(skew(R_meas^T R_pred))``, mrad), each divided by its
noise (per axis).

Identifiability. A kinematic direction that a change of the registration or the marker (or of
nothing at all) reproduces exactly cannot be seen in any run: the shoulder's whole origin (the
registration absorbs it), at every joint the translation along and the rotation about its axis
(the next origin absorbs them; the last joint's: the marker), 18 of a 6-joint arm's 36. They are
found, not listed: the SVD of the kinematic columns of the Jacobian, the registration's and the
marker's projected out, at a few hundred random configurations of the arm (the *structural*
null space, which no run can fill), and they are **held at their prior** (the starting arm's
values): the kinematics move only in the orthogonal complement, ``V`` (the parameters are
``prior + V z``). The run itself must then identify every direction that is left: its reduced
Jacobian ``[J_registration, J_marker, J_clock, J_kinematics V]`` (a 6-joint arm: 13 + 18 = 31
columns) must have a condition number within ``max_condition``, else the run is refused naming
its weakest direction.

Solving: Levenberg-Marquardt on the reduced parameters (written here, in torch float64), the
Jacobian in closed form (:meth:`Problem.jacobian`: each parameter's twist carried to the marker's
frame by the adjoint of the factors right of it), equal to torch's forward-mode autograd of the
residuals (:meth:`Problem.jacobian_autograd`, :func:`torch.func.jacfwd`; tested to 1e-13) at a
small fraction of its cost. Seeding: the clock
offset by a scan of a closed-form hand-eye fit (``T_base_tracker T_tracker_marker = FK
T_tool0_marker``, rotations by the null vector of a Kronecker system, translations by linear
least squares) over ``time_offset_s +- time_search_s``; then the registration, marker and clock
with the prior arm (*before*: the best the prior kinematics can do), then everything identifiable
(*after*); the noise per axis re-estimated from the residuals and the fit repeated once with it
(unless given). The last ``held_out_fraction`` of the run (robot time) is not fitted: its residual
is the honest one.

Batched tensors: a leading time dimension (N samples); per-joint shapes follow the robot's dof.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
import torch

from ur10fd.sim.interpolation import JointInterpolator

_F64 = torch.float64
#: The parameter vector's layout: registration (0:6), marker (6:12), clock (12), kinematics (13:).
N_EXTERNAL = 13
#: Scaled units: a parameter unit is this many metres / radians / seconds.
MM, MRAD, MS = 1e-3, 1e-3, 1e-3
#: Per joint origin, its six parameters' names (translations in the parent frame, rotations in its own).
ORIGIN_PARAMS = ("dx", "dy", "dz", "rx", "ry", "rz")
#: Kinematic directions whose singular value (structural reference) is below this fraction of the
#: largest are unidentifiable in any run (exact redundancies come out near 1e-15).
STRUCTURAL_RTOL = 1e-8
#: Random configurations of the structural reference.
REFERENCE_CONFIGURATIONS = 400
#: Samples per chunk of the autograd Jacobian (bounds its memory: 49 tangents x chunk x 3 x 3).
JACOBIAN_CHUNK = 2048


class CommissioningError(ValueError):
    """A run that cannot commission the arm: ``str()`` is one line saying what the run lacks."""


@dataclass
class CommissioningOptions:
    """How a run is commissioned (``commission.*`` of ``python -m ur10fd.commission``)."""

    time_offset_s: float = 0.0  # where the clock offset is searched from (recording.time_offset_s)
    time_search_s: float = 0.25  # the clock offset is searched within time_offset_s +- this
    held_out_fraction: float = 0.2  # the run's last fraction (robot time) is held out of the fit
    min_duration_s: float = 20.0  # the fitted part of the run must span at least this long
    min_joint_range_deg: float = 30.0  # every joint must move over at least this range
    min_rotation_deg: float = 10.0  # the tool must turn at least this much about its least-turned direction
    max_condition: float = 1000.0  # the reduced identification Jacobian's condition number, at most
    position_noise_mm: Optional[float] = None  # per axis; None: estimated from the fit's residuals
    orientation_noise_deg: Optional[float] = None  # per axis; None: estimated
    max_iterations: int = 50  # Levenberg-Marquardt iterations per stage
    seed: int = 0  # the structural reference's random configurations

    def check(self) -> None:
        def bad(key, v, allowed):
            raise ValueError(f"commission.{key}={v!r} is not allowed: must be {allowed}")

        def num(v):
            return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

        if not num(self.time_offset_s) or abs(self.time_offset_s) > 86400:
            bad("time_offset_s", self.time_offset_s, "a number of seconds within +-86400")
        for key, lo, hi in (("time_search_s", 0.0, 10.0), ("min_duration_s", 0.0, 86400.0),
                            ("min_joint_range_deg", 0.0, 360.0), ("min_rotation_deg", 0.0, 90.0)):
            v = getattr(self, key)
            if not num(v) or not lo <= v <= hi:
                bad(key, v, f"a number in [{lo:g}, {hi:g}]")
        if not num(self.held_out_fraction) or not 0 <= self.held_out_fraction <= 0.5:
            bad("held_out_fraction", self.held_out_fraction, "a fraction in [0, 0.5] (0: nothing held out)")
        if not num(self.max_condition) or self.max_condition <= 1:
            bad("max_condition", self.max_condition, "a number > 1")
        for key in ("position_noise_mm", "orientation_noise_deg"):
            v = getattr(self, key)
            if v is not None and (not num(v) or v <= 0):
                bad(key, v, "null (estimated from the residuals) or a noise > 0 (per axis)")
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int) or not 1 <= self.max_iterations <= 10000:
            bad("max_iterations", self.max_iterations, "an integer in 1..10000")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            bad("seed", self.seed, "an integer >= 0")


# --------------------------------------------------------------------------------------------
# Small rotations, differentiable everywhere
# --------------------------------------------------------------------------------------------
def _skew(w: torch.Tensor) -> torch.Tensor:
    z = torch.zeros_like(w[..., 0])
    x, y, zz = w.unbind(-1)
    return torch.stack((torch.stack((z, -zz, y), -1), torch.stack((zz, z, -x), -1),
                        torch.stack((-y, x, z), -1)), -2)


def cayley(w: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 3, 3) ``I + 2 / (1 + |c|^2) (C + C^2)``, ``c = w / 2``, ``C = skew(c)``:
    a rotation by ``2 atan(|w| / 2)`` about ``w`` (``exp(skew(w))`` to third order), a rational
    function of ``w`` (smooth at 0, unlike the axis-angle's norm)."""
    c = w / 2
    C = _skew(c)
    k = 2.0 / (1.0 + (c * c).sum(-1))[..., None, None]
    return torch.eye(3, dtype=w.dtype) + k * (C + C @ C)


def cayley_jacobian(w: torch.Tensor) -> torch.Tensor:
    """(3,) -> (3, 3) ``K`` with ``Cayley(w)^T dCayley(w) = skew(K dw)``: ``(I - skew(w / 2)) / (1 + |w / 2|^2)``
    (from ``R = (I - C)^-1 (I + C)``: ``R^T dR = 2 (I + C)^-1 dC (I - C)^-1``)."""
    c = w / 2
    return (torch.eye(3, dtype=w.dtype) - _skew(c)) / (1.0 + float((c * c).sum()))


def _vee_skew(A: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 3): the vector of ``(A - A^T) / 2`` (``sin(angle) axis`` of a rotation)."""
    return torch.stack((A[..., 2, 1] - A[..., 1, 2], A[..., 0, 2] - A[..., 2, 0], A[..., 1, 0] - A[..., 0, 1]), -1) / 2


def _angle(A: torch.Tensor) -> torch.Tensor:
    """The angle (rad) of rotations ``A`` (..., 3, 3), from the chord to identity (exact at small angles)."""
    chord = torch.linalg.matrix_norm(A - torch.eye(3, dtype=A.dtype))
    return 2 * torch.asin((chord / (2 * math.sqrt(2))).clamp(max=1.0))


# --------------------------------------------------------------------------------------------
# The model: poses from parameters
# --------------------------------------------------------------------------------------------
class ArmModel:
    """The chain ``prod_i Origin_i Rz(q_i) @ C_tip`` with each origin perturbed by its six scaled
    parameters (``Origin_i = Trans(t0 + dt) R0 Cayley(dr)``), the registration and the marker by
    theirs (``T = T_seed @ [Cayley(r), t]``); :meth:`predict` gives ``T_tracker_marker``."""

    def __init__(self, origins: np.ndarray, tip: np.ndarray, registration: np.ndarray, marker: np.ndarray,
                 time_offset_s: float):
        self.origins0 = torch.as_tensor(np.asarray(origins, dtype=np.float64))  # (dof, 4, 4)
        self.tip = torch.as_tensor(np.asarray(tip, dtype=np.float64))
        self.B0 = torch.as_tensor(np.asarray(registration, dtype=np.float64))
        self.M0 = torch.as_tensor(np.asarray(marker, dtype=np.float64))
        self.tau0 = float(time_offset_s)
        self.dof = self.origins0.shape[0]

    @property
    def n_params(self) -> int:
        return N_EXTERNAL + 6 * self.dof

    @staticmethod
    def _moved(T0: torch.Tensor, d: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(R, t) of ``T0 @ [Cayley(d[3:] mrad), d[:3] mm]``."""
        R0, t0 = T0[:3, :3], T0[:3, 3]
        return R0 @ cayley(d[3:] * MRAD), t0 + R0 @ (d[:3] * MM)

    def origins(self, p: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
        out = []
        for i in range(self.dof):
            d = p[N_EXTERNAL + 6 * i:N_EXTERNAL + 6 * i + 6]
            O = self.origins0[i]
            out.append((O[:3, :3] @ cayley(d[3:] * MRAD), O[:3, 3] + d[:3] * MM))
        return out

    def fk(self, p: torch.Tensor, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(R (N, 3, 3), p (N, 3)) of base -> tool0 at joints ``q`` (N, dof)."""
        n = q.shape[0]
        R = torch.eye(3, dtype=_F64).expand(n, 3, 3)
        pos = torch.zeros(n, 3, dtype=_F64)
        c, s = torch.cos(q), torch.sin(q)
        for i, (Ri, ti) in enumerate(self.origins(p)):
            pos = pos + R @ ti
            R = _rc(R, Ri)
            a, b = R[..., 0], R[..., 1]  # R Rz(q): columns 0 and 1 turn
            ci, si = c[:, i:i + 1], s[:, i:i + 1]
            R = torch.stack((a * ci + b * si, b * ci - a * si, R[..., 2]), -1)
        pos = pos + R @ self.tip[:3, 3]
        return _rc(R, self.tip[:3, :3]), pos

    def predict(self, p: torch.Tensor, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(R, p) of the predicted ``T_tracker_marker = inverse(B) FK(q) M``."""
        RB, tB = self._moved(self.B0, p[0:6])
        RM, tM = self._moved(self.M0, p[6:12])
        RF, pF = self.fk(p, q)
        return _cr(RB.T, _rc(RF, RM)), (pF + RF @ tM - tB) @ RB  # (x - tB) @ RB == RB^T (x - tB)

    # ---- the estimate as plain transforms ----
    def registration(self, p: torch.Tensor) -> np.ndarray:
        return _T(*self._moved(self.B0, p[0:6]))

    def marker(self, p: torch.Tensor) -> np.ndarray:
        return _T(*self._moved(self.M0, p[6:12]))

    def time_offset_s(self, p: torch.Tensor) -> float:
        return self.tau0 + float(p[12]) * MS

    def origin_transforms(self, p: torch.Tensor) -> np.ndarray:
        return np.stack([_T(R, t) for R, t in self.origins(p)])


def _rc(R: torch.Tensor, A: torch.Tensor) -> torch.Tensor:
    """(n, 3, 3) @ (3, 3) as one (3n, 3) @ (3, 3) product (torch's batched 3 x 3 products are far slower)."""
    return (R.reshape(-1, 3) @ A).reshape(R.shape)


def _cr(A: torch.Tensor, R: torch.Tensor) -> torch.Tensor:
    """(3, 3) @ (n, 3, 3), likewise."""
    return _rc(R.transpose(-1, -2), A.T).transpose(-1, -2)


def _rv(R: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """(n, 3, 3) @ (n, 3) -> (n, 3)."""
    return (R * v.unsqueeze(-2)).sum(-1)


def _T(R: torch.Tensor, t: torch.Tensor) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R.detach().numpy(), t.detach().numpy()
    return T


@dataclass
class _Batch:
    """Samples to fit: the tracker's stamps (relative tracker clock), the measured poses, and the
    interpolation stencil of the joints (or fixed joints: the structural reference)."""

    t_tracker: torch.Tensor  # (N,) s
    R_meas: torch.Tensor  # (N, 3, 3)
    p_meas: torch.Tensor  # (N, 3) m
    joints: Optional[JointInterpolator] = None
    q_fixed: Optional[torch.Tensor] = None
    stencil: Optional[dict] = None

    def __len__(self) -> int:
        return self.t_tracker.shape[0]

    def refresh(self, tau_s: float) -> None:
        if self.joints is not None:
            self.stencil = self.joints.stencil((self.t_tracker - tau_s).numpy())

    def chunk(self, a: int, b: int) -> "_Batch":
        st = None if self.stencil is None else {k: v[a:b] for k, v in self.stencil.items()}
        return _Batch(self.t_tracker[a:b], self.R_meas[a:b], self.p_meas[a:b], self.joints,
                      None if self.q_fixed is None else self.q_fixed[a:b], st)


class Problem:
    """The weighted residuals of :class:`ArmModel` on a :class:`_Batch`, their Jacobian, and
    Levenberg-Marquardt on a subspace of the parameters (``E``: (n_params, k) columns)."""

    def __init__(self, model: ArmModel, sigma_mm: float, sigma_mrad: float):
        self.model = model
        self.sigma_mm, self.sigma_mrad = float(sigma_mm), float(sigma_mrad)

    def q_of(self, p: torch.Tensor, b: _Batch) -> torch.Tensor:
        if b.q_fixed is not None:
            return b.q_fixed
        return JointInterpolator.at(b.stencil, b.t_tracker - (self.model.tau0 + p[12] * MS))

    def raw(self, p: torch.Tensor, b: _Batch) -> tuple[torch.Tensor, torch.Tensor]:
        """(position error (N, 3) mm in the tracker's frame, rotation error (N, 3) mrad in the marker's)."""
        R, pos = self.model.predict(p, self.q_of(p, b))
        return (pos - b.p_meas) / MM, _vee_skew(b.R_meas.transpose(-1, -2) @ R) / MRAD

    def residual(self, p: torch.Tensor, b: _Batch) -> torch.Tensor:
        e_p, e_r = self.raw(p, b)
        return torch.cat((e_p / self.sigma_mm, e_r / self.sigma_mrad), -1).reshape(-1)

    def jacobian_autograd(self, p: torch.Tensor, b: _Batch) -> tuple[torch.Tensor, torch.Tensor]:
        """(residuals (6N,), Jacobian (6N, n_params)) by forward-mode autograd of :meth:`residual`
        (:func:`torch.func.jacfwd`): the reference :meth:`jacobian` is checked against."""
        from torch.func import jacfwd

        rs, Js = [], []
        for a in range(0, len(b), JACOBIAN_CHUNK):
            c = b.chunk(a, a + JACOBIAN_CHUNK)
            f = lambda x, c=c: self.residual(x, c)  # noqa: E731
            Js.append(jacfwd(f)(p))
            rs.append(f(p))
        return torch.cat(rs), torch.cat(Js)

    def jacobian(self, p: torch.Tensor, b: _Batch) -> tuple[torch.Tensor, torch.Tensor]:
        """(residuals (6N,), Jacobian (6N, n_params)) at ``p``, in closed form: each parameter's
        first-order change of a factor ``X`` of ``inverse(B) O_1 Rz(q_1) ... O_n Rz(q_n) C_tip M``
        is a twist ``xi`` in ``X``'s frame, which reaches the marker's frame as
        ``Ad(Y^-1) xi = (R_Y^T (v + w x p_Y), R_Y^T w)`` (``Y``: the factors right of ``X``); a
        marker-frame twist ``(rho, phi)`` moves the position residual by ``R_pred rho`` and the
        rotation residual by ``(tr(A) I - A^T) phi / 2``, ``A = R_meas^T R_pred``. Equal to
        :meth:`jacobian_autograd` to rounding (tests/test_commission.py)."""
        m = self.model
        n, dof = len(b), m.dof
        q = self.q_of(p, b)
        qd = (JointInterpolator.rate(b.stencil, b.t_tracker - (m.tau0 + p[12] * MS)) if b.q_fixed is None
              else torch.zeros_like(q))
        origins = m.origins(p)
        RB, tB = m._moved(m.B0, p[0:6])
        RM, tM = m._moved(m.M0, p[6:12])
        # the factors right of each joint: W_i = O_{i+1} Rz(q_{i+1}) ... C_tip M (after Rz(q_i)), Y_i = O_i's rest
        RW = (m.tip[:3, :3] @ RM).expand(n, 3, 3)
        pW = (m.tip[:3, :3] @ tM + m.tip[:3, 3]).expand(n, 3)
        c, s = torch.cos(q), torch.sin(q)
        J = torch.zeros(n, 6, m.n_params, dtype=_F64)
        ez = torch.tensor([0.0, 0.0, 1.0], dtype=_F64)
        tw_tau = torch.zeros(n, 6, dtype=_F64)
        for i in range(dof - 1, -1, -1):
            # joint i's rotation: a twist (0, e_z) after Rz(q_i), the rest W_i: (R_W^T e_z) x (R_W^T p_W), R_W^T e_z
            phi_j = RW[:, 2, :]  # R_W^T e_z: row 2 of R_W
            rho_j = torch.linalg.cross(phi_j, _rv(RW.transpose(-1, -2), pW))
            tw_tau -= torch.cat((rho_j, phi_j), -1) * (qd[:, i:i + 1] * MS)
            # Y_i = Rz(q_i) W_i: rows 0 and 1 of W_i turn
            ci, si = c[:, i, None], s[:, i, None]
            RY = torch.stack((ci * RW[:, 0] - si * RW[:, 1], si * RW[:, 0] + ci * RW[:, 1], RW[:, 2]), 1)
            pY = torch.stack((ci[:, 0] * pW[:, 0] - si[:, 0] * pW[:, 1], si[:, 0] * pW[:, 0] + ci[:, 0] * pW[:, 1],
                              pW[:, 2]), -1)
            RO, tO = origins[i]
            RYt = RY.transpose(-1, -2)
            u = _rv(RYt, pY)  # R_Y^T p_Y
            col = N_EXTERNAL + 6 * i
            # W_{i-1} = O_i Y_i
            RW, pW = _cr(RO, RY), tO + pY @ RO.T
            # translations (parent frame, mm): v = R_O^T e_k MM, w = 0 -> rho = (R_O R_Y)^T e_k MM = R_W^T e_k MM
            J[:, :3, col:col + 3] = RW.transpose(-1, -2) * MM
            # rotations (own frame, mrad): w_k = K e_k MRAD -> phi = R_Y^T w_k, rho = phi x (R_Y^T p_Y)
            K = cayley_jacobian(p[col + 3:col + 6] * MRAD) * MRAD  # (3, 3): columns w_k
            phi = _rc(RYt, K)  # (n, 3, k)
            J[:, 3:, col + 3:col + 6] = phi
            J[:, :3, col + 3:col + 6] = torch.linalg.cross(phi, u.unsqueeze(-1).expand(n, 3, 3), dim=1)
        J[:, :, 12] = tw_tau
        # the marker (its own frame = the prediction's): translations rho = R_dM^T e_k MM, rotations phi = K e_k MRAD
        dM = cayley(p[9:12] * MRAD)
        J[:, :3, 6:9] = (dM.T * MM).expand(n, 3, 3)
        J[:, 3:, 9:12] = (cayley_jacobian(p[9:12] * MRAD) * MRAD).expand(n, 3, 3)
        # the prediction
        R_pred = _cr(RB.T, RW)
        p_pred = (pW - tB) @ RB
        # body twists (rho, phi) -> residuals: position R_pred rho (mm), rotation L phi (mrad)
        A = b.R_meas.transpose(-1, -2) @ R_pred
        tr = A.diagonal(dim1=-2, dim2=-1).sum(-1)
        L = 0.5 * (tr[:, None, None] * torch.eye(3, dtype=_F64) - A.transpose(-1, -2))
        out = torch.empty_like(J)
        out[:, :3] = R_pred @ J[:, :3] / MM
        out[:, 3:] = L @ J[:, 3:] / MRAD
        # the registration B = B0 [Cayley(r), t]: B (I + xi) makes the prediction (I - xi) P, a twist of the
        # tracker's frame: position -(v + w x p_pred), rotation -R_pred^T w; v_k = Cayley(r)^T e_k, w_k = K e_k
        Vb = cayley(p[3:6] * MRAD).T * MM
        Kb = cayley_jacobian(p[3:6] * MRAD) * MRAD
        out[:, :3, 0:3] = -Vb.expand(n, 3, 3) / MM
        out[:, 3:, 0:3] = 0.0
        wxp = torch.linalg.cross(Kb.expand(n, 3, 3), p_pred.unsqueeze(-1).expand(n, 3, 3), dim=1)
        out[:, :3, 3:6] = -wxp / MM
        out[:, 3:, 3:6] = -(L @ _rc(R_pred.transpose(-1, -2), Kb)) / MRAD
        r = torch.cat(((p_pred - b.p_meas) / MM / self.sigma_mm,
                       _vee_skew(A) / MRAD / self.sigma_mrad), -1).reshape(-1)
        out[:, :3] /= self.sigma_mm
        out[:, 3:] /= self.sigma_mrad
        return r, out.reshape(6 * n, m.n_params)

    def cost(self, p: torch.Tensor, b: _Batch) -> float:
        b.refresh(self.model.tau0 + float(p[12]) * MS)
        return float(sum((self.residual(p, b.chunk(a, a + 8192)) ** 2).sum() for a in range(0, len(b), 8192)))

    def solve(self, p: torch.Tensor, b: _Batch, E: torch.Tensor, max_iterations: int,
              tau_bounds: Optional[tuple[float, float]] = None) -> tuple[torch.Tensor, dict]:
        """Levenberg-Marquardt from ``p`` moving only along ``E``'s columns (Marquardt's scaling by
        the normal matrix's diagonal); stops when the cost falls by less than 1e-10 of itself or the
        step is below 1e-8 scaled units. Returns (p, {"iterations", "cost", "converged"})."""
        lam, it, converged = 1e-3, 0, False
        b.refresh(self.model.tau0 + float(p[12]) * MS)
        r, J = self.jacobian(p, b)
        cost = float(r @ r)
        for it in range(1, max_iterations + 1):
            Jr = J @ E
            A, g = Jr.T @ Jr, Jr.T @ r
            D = torch.diag(A).clamp(min=1e-12)
            accepted = False
            for _ in range(20):
                try:
                    step = -torch.linalg.solve(A + lam * torch.diag(D), g)
                except RuntimeError:
                    lam *= 10
                    continue
                p_new = p + E @ step
                if tau_bounds is not None:
                    tau = self.model.tau0 + float(p_new[12]) * MS
                    if not tau_bounds[0] <= tau <= tau_bounds[1]:
                        lam *= 10
                        continue
                new_cost = self.cost(p_new, b)
                if new_cost < cost:
                    accepted = True
                    break
                lam *= 10
            if not accepted:
                converged = True  # no step lowers the cost: at the minimum (to rounding)
                break
            small = float(step.abs().max()) < 1e-8
            drop = (cost - new_cost) / max(cost, 1e-300)
            p, cost, lam = p_new, new_cost, max(lam / 10, 1e-12)
            b.refresh(self.model.tau0 + float(p[12]) * MS)
            r, J = self.jacobian(p, b)
            cost = float(r @ r)
            if small or drop < 1e-10:
                converged = True
                break
        return p, {"iterations": it, "cost": cost, "converged": converged, "r": r, "J": J}


# --------------------------------------------------------------------------------------------
# Seeding: a closed-form hand-eye fit, the clock offset by a scan of it
# --------------------------------------------------------------------------------------------
def _project_so3(X: np.ndarray) -> np.ndarray:
    U, _, Vt = np.linalg.svd(X)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def hand_eye(R_F: np.ndarray, p_F: np.ndarray, R_P: np.ndarray, p_P: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``B P_k = F_k M`` for ``B`` (the tracker in the base) and ``M`` (the marker on tool0) in closed
    form: rotations from the null vector of ``[A_k^T (x) I, -(I (x) C_k)] [vec R_B; vec R_M] = 0``
    (``A_k = R_P``, ``C_k = R_F``), translations by least squares of
    ``R_B p_P + t_B = R_F t_M + p_F``. Returns (B (4, 4), M (4, 4), the position residual's RMS, m)."""
    n = R_F.shape[0]
    I3 = np.eye(3)
    # column-major vec: vec(X A) = (A^T kron I) vec X, vec(C Y) = (I kron C) vec Y; for rotations the normal
    # matrix is [[n I, -S], [-S^T, n I]] with S = sum_k A_k kron C_k, so the null vector is S's top singular pair
    S = np.einsum("kij,kab->iajb", R_P, R_F).reshape(9, 9)
    U, _, Vt = np.linalg.svd(S)
    X, Y = U[:, 0].reshape(3, 3, order="F"), Vt[0].reshape(3, 3, order="F")
    if np.linalg.det(X) < 0:
        X, Y = -X, -Y
    RB, RM = _project_so3(X), _project_so3(Y)
    A = np.concatenate((np.broadcast_to(I3, (n, 3, 3)), -R_F), axis=2).reshape(3 * n, 6)
    rhs = (p_F - np.einsum("ij,kj->ki", RB, p_P)).reshape(-1)
    sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    res = A @ sol - rhs
    B, M = np.eye(4), np.eye(4)
    B[:3, :3], B[:3, 3], M[:3, :3], M[:3, 3] = RB, sol[:3], RM, sol[3:]
    return B, M, float(np.sqrt(np.mean(res.reshape(n, 3) ** 2) * 3))


# --------------------------------------------------------------------------------------------
# The estimate
# --------------------------------------------------------------------------------------------
@dataclass
class Commissioning:
    """A commissioning's result. Frames: ``registration`` = ``T_base_tracker`` (4, 4), ``marker`` =
    ``T_tool0_marker`` (4, 4); ``origins`` (dof, 4, 4) the arm's joint origins (``prior_origins``:
    where they started); ``time_offset_s`` the tracker's clock ahead of the robot's. ``stderr``:
    one-sigma errors (registration and marker: [x y z mm, rx ry rz deg], clock: ms, kinematics per
    origin [dx dy dz mm, rx ry rz deg], 0 where held at the prior). ``residuals``: RMS before /
    after, in-sample / held-out; ``observability``: the SVD's findings; ``trace``: per sample, the
    robot time and the position (mm) and orientation (deg) errors before and after, and whether
    it was held out (for the figure)."""

    origins: np.ndarray
    prior_origins: np.ndarray
    tip: np.ndarray
    registration: np.ndarray
    marker: np.ndarray
    time_offset_s: float
    stderr: dict
    residuals: dict
    noise: dict
    observability: dict
    fit: dict
    run: dict
    trace: dict = field(repr=False, default_factory=dict)
    parameters: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))  # (13 + 6 dof,) scaled units
    covariance: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))  # of ``parameters``
    basis: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))  # (6 dof, r) identifiable kinematics

    @property
    def dof(self) -> int:
        return self.origins.shape[0]

    def fk(self, q_rad: torch.Tensor) -> torch.Tensor:
        """(N, dof) -> (N, 4, 4) base -> tool0 of the commissioned arm."""
        model = ArmModel(self.origins, self.tip, np.eye(4), np.eye(4), 0.0)
        R, p = model.fk(torch.zeros(model.n_params, dtype=_F64), torch.as_tensor(q_rad, dtype=_F64))
        T = torch.zeros(R.shape[0], 4, 4, dtype=_F64)
        T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = R, p, 1.0
        return T


def _rms(x: torch.Tensor) -> Optional[float]:
    return float(torch.sqrt((x ** 2).mean())) if x.numel() else None


def _errors(problem: Problem, p: torch.Tensor, b: _Batch) -> tuple[torch.Tensor, torch.Tensor]:
    """(position error (N,) mm, orientation error (N,) deg) of each sample at ``p``."""
    if len(b) == 0:
        return torch.zeros(0, dtype=_F64), torch.zeros(0, dtype=_F64)
    b.refresh(problem.model.tau0 + float(p[12]) * MS)
    R, pos = problem.model.predict(p, problem.q_of(p, b))
    e_p = torch.linalg.vector_norm(pos - b.p_meas, dim=-1) / MM
    e_r = torch.rad2deg(_angle(b.R_meas.transpose(-1, -2) @ R))
    return e_p, e_r


def _summary(problem, p, fit_b, hold_b) -> dict:
    out = {}
    for name, b in (("in_sample", fit_b), ("held_out", hold_b)):
        e_p, e_r = _errors(problem, p, b)
        out[name] = {"position_mm": _rms(e_p), "orientation_deg": _rms(e_r), "samples": len(b)}
    return out


def _joint_name(names, i):
    return names[i] if names else f"joint {i + 1}"


def _describe_direction(v: np.ndarray, origin_names: Sequence[str], top: int = 3) -> str:
    """The parameters a direction (n_params,) mostly moves, e.g. ``forearm dz 61 %, wrist_1 rx 30 %``."""
    names = ["registration " + k for k in ORIGIN_PARAMS] + ["marker " + k for k in ORIGIN_PARAMS] + ["clock offset"]
    names += [f"{o} {k}" for o in origin_names for k in ORIGIN_PARAMS]
    w = v ** 2 / max(float((v ** 2).sum()), 1e-300)
    order = np.argsort(-w)[:top]
    return ", ".join(f"{names[k]} {100 * w[k]:.0f} %" for k in order if w[k] >= 0.05)


def check_run(t_robot: np.ndarray, q: np.ndarray, R_tool: np.ndarray, opts: CommissioningOptions,
              joint_names: Sequence[str], what: str) -> dict:
    """The run's excitation, refused in one line if it lacks what commissioning needs: its fitted
    span (``min_duration_s``), every joint's range (``min_joint_range_deg``), the tool's turning
    about its least-turned direction (``min_rotation_deg``: ``sqrt(lambda_min(G) / N)``, ``G =
    sum_k (R_k - mean R)^T (R_k - mean R)``, about the RMS angle of a small turn; 0 when the tool
    only ever turns about one axis, and the marker's offset along that axis is then unseen)."""
    span = float(t_robot[-1] - t_robot[0]) if len(t_robot) else 0.0
    ranges = np.degrees(q.max(0) - q.min(0)) if len(q) else np.zeros(q.shape[1])
    Rm = R_tool.mean(0)
    D = R_tool - Rm
    G = np.einsum("kij,kil->jl", D, D) / max(len(R_tool), 1)
    turn = math.degrees(math.sqrt(max(float(np.linalg.eigvalsh(G)[0]), 0.0)))
    facts = {"fitted_span_s": span, "joint_ranges_deg": [float(r) for r in ranges], "rotation_deg": turn}
    if span < opts.min_duration_s:
        raise CommissioningError(
            f"{what}: the run is too short to commission the arm: its fitted part spans {span:.1f} s of robot time "
            f"(the streams' overlap less the held-out {opts.held_out_fraction:g}), at least commission.min_duration_s="
            f"{opts.min_duration_s:g} s of varied motion are needed (record about a minute)")
    still = [i for i, r in enumerate(ranges) if r < opts.min_joint_range_deg]
    if still:
        moving = [i for i in range(len(ranges)) if i not in still]
        listed = ", ".join(f"{i + 1} ({_joint_name(joint_names, i)}) {ranges[i]:.1f} deg" for i in still)
        raise CommissioningError(
            f"{what}: the run does not move every joint: joint{'s' if len(still) > 1 else ''} {listed} "
            f"{'move' if len(still) > 1 else 'moves'} less than commission.min_joint_range_deg="
            f"{opts.min_joint_range_deg:g} deg"
            + (f" (only joint{'s' if len(moving) > 1 else ''} {', '.join(str(i + 1) for i in moving)} "
               f"{'move' if len(moving) > 1 else 'moves'})" if moving else "")
            + "; commissioning needs every joint moved over a wide range (a minute of varied motion)")
    if turn < opts.min_rotation_deg:
        raise CommissioningError(
            f"{what}: the run turns the tool too little: {turn:.2f} deg about its least-turned direction (at least "
            f"commission.min_rotation_deg={opts.min_rotation_deg:g} deg); the marker's place on the flange needs the "
            f"tool turned about more than one axis (vary the wrist joints)")
    return facts


def _reference_q(lower: np.ndarray, upper: np.ndarray, n: int, seed: int) -> torch.Tensor:
    lo = np.maximum(np.nan_to_num(lower, neginf=-math.pi), -math.pi)
    hi = np.minimum(np.nan_to_num(upper, posinf=math.pi), math.pi)
    g = np.random.default_rng(seed)
    return torch.from_numpy(lo + (hi - lo) * g.random((n, len(lo))))


def _eliminate(J: torch.Tensor, keep: slice | list, drop: list) -> torch.Tensor:
    """The columns ``keep`` of ``J`` with the range of the columns ``drop`` projected out."""
    Jd = J[:, drop]
    Q, _ = torch.linalg.qr(Jd)
    Jk = J[:, keep]
    return Jk - Q @ (Q.T @ Jk)


def commission_streams(t_joint_s: np.ndarray, q_joint_rad: np.ndarray, gap_after: np.ndarray,
                       t_tracker_s: np.ndarray, T_tracker_marker: np.ndarray, prior_origins: np.ndarray,
                       tip: np.ndarray, options: Optional[CommissioningOptions] = None,
                       joint_names: Sequence[str] = (), origin_names: Sequence[str] = (),
                       lower_rad: Optional[np.ndarray] = None, upper_rad: Optional[np.ndarray] = None,
                       what: str = "the run") -> Commissioning:
    """Commission an arm from its two streams.

    ``t_joint_s`` (M,) robot clock, ``q_joint_rad`` (M, dof) the encoders, ``gap_after`` (M - 1,)
    bool the joint stream's gaps; ``t_tracker_s`` (N,) the tracker's stamps on its clock,
    ``T_tracker_marker`` (N, 4, 4) its poses (m); ``prior_origins`` (dof, 4, 4) the arm's joint
    origins to start from (``Origin_i``; the nominal model's or a calibration file's), ``tip`` (4,
    4) the chain's fixed end (identity for a UR arm's tool0); ``lower_rad`` / ``upper_rad`` the
    joint limits (the structural reference's configurations). ``what`` names the run in refusals.
    Returns a :class:`Commissioning`; refuses in one line (:class:`CommissioningError`) a run
    that cannot identify what it must."""
    opts = options or CommissioningOptions()
    opts.check()
    dof = q_joint_rad.shape[1]
    joint_names = list(joint_names) or [f"joint {i + 1}" for i in range(dof)]
    origin_names = list(origin_names) or [f"origin {i + 1}" for i in range(dof)]
    t_joint_s = np.asarray(t_joint_s, dtype=np.float64)
    t_tracker_s = np.asarray(t_tracker_s, dtype=np.float64)
    T_meas = np.asarray(T_tracker_marker, dtype=np.float64)
    # relative clocks: the interpolation keeps its digits on an epoch clock
    t_ref = float(t_joint_s[0])
    tau_ref = float(opts.time_offset_s)
    joints = JointInterpolator(t_joint_s - t_ref, q_joint_rad, gap_after)
    t_trk = t_tracker_s - t_ref  # tracker clock, shifted by the joints' first stamp
    # the samples fitted whatever the clock offset within the search window
    S = float(opts.time_search_s)
    t_rob0 = t_trk - tau_ref
    ok = joints.valid(t_rob0 - S, t_rob0 + S)
    if ok.sum() < 2:
        raise CommissioningError(
            f"{what}: the streams do not overlap: {int(ok.sum())} tracker sample(s) lie within the joints' time (and "
            f"+-commission.time_search_s={S:g} s of it) under recording.time_offset_s={tau_ref:g}; set "
            f"recording.time_offset_s to about how far the tracker's clock is ahead of the robot's")
    idx = np.flatnonzero(ok)
    t_keep = t_rob0[idx]
    split = t_keep[0] + (1.0 - opts.held_out_fraction) * (t_keep[-1] - t_keep[0])
    fit_i = idx[t_keep <= split] if opts.held_out_fraction > 0 else idx
    hold_i = idx[t_keep > split] if opts.held_out_fraction > 0 else idx[:0]
    q_fit0 = joints(t_rob0[fit_i])
    # ---- the run's excitation (with the prior arm's tool orientations) ----
    model0 = ArmModel(prior_origins, tip, np.eye(4), np.eye(4), 0.0)
    zero = torch.zeros(model0.n_params, dtype=_F64)
    RF0, _ = model0.fk(zero, torch.from_numpy(q_fit0))
    facts = check_run(t_rob0[fit_i], q_fit0, RF0.numpy(), opts, joint_names, what)

    def batch(sel) -> _Batch:
        T = torch.from_numpy(T_meas[sel])
        return _Batch(torch.from_numpy(t_trk[sel]), T[:, :3, :3].contiguous(), T[:, :3, 3].contiguous(), joints)

    fit_b, hold_b = batch(fit_i), batch(hold_i)
    # ---- seed: the clock offset by a scan of the closed-form hand-eye fit (on about 500 samples): a 10 ms grid
    # over the window, then 1 ms around its best, then the parabola through the best three ----
    sub = fit_i[:: max(1, len(fit_i) // 500)]
    R_P, p_P = T_meas[sub, :3, :3], T_meas[sub, :3, 3]

    def seed_at(tau):
        RF, pF = model0.fk(zero, torch.from_numpy(joints(t_trk[sub] - tau)))
        return hand_eye(RF.numpy(), pF.numpy(), R_P, p_P)

    def scan(grid):
        y = np.array([seed_at(tau)[2] for tau in grid])
        return int(np.argmin(y)), y

    coarse = tau_ref + np.linspace(-S, S, max(2, int(round(2 * S / 0.01)) + 1)) if S > 0 else np.array([tau_ref])
    k, _ = scan(coarse)
    if len(coarse) > 1 and k in (0, len(coarse) - 1):
        raise CommissioningError(
            f"{what}: the clock offset lies outside the search window: the fit is best at its edge, "
            f"time_offset_s={coarse[k]:.4g} s (searched {tau_ref - S:.4g} .. {tau_ref + S:.4g} s: recording.time_offset_s +- "
            f"commission.time_search_s); set recording.time_offset_s nearer how far the tracker's clock is ahead of "
            f"the robot's, or widen commission.time_search_s")
    tau_seed = float(coarse[k])
    if len(coarse) > 1:
        fine = np.clip(tau_seed + np.arange(-0.01, 0.0105, 0.001), tau_ref - S, tau_ref + S)
        k, y = scan(fine)
        tau_seed = float(fine[k])
        if 0 < k < len(fine) - 1:
            den = y[k - 1] - 2 * y[k] + y[k + 1]
            if den > 0:
                tau_seed += 0.5 * 0.001 * (y[k - 1] - y[k + 1]) / den
    B_seed, M_seed, seed_rms_m = seed_at(tau_seed)
    # ---- the model around the seed; noise weights ----
    model = ArmModel(prior_origins, tip, B_seed, M_seed, tau_seed)
    n = model.n_params
    sig_mm = opts.position_noise_mm if opts.position_noise_mm is not None else 0.05
    sig_mrad = math.radians(opts.orientation_noise_deg) / MRAD if opts.orientation_noise_deg is not None else 0.2
    problem = Problem(model, sig_mm, sig_mrad)
    tau_bounds = (tau_ref - S, tau_ref + S)
    ext = torch.eye(n, dtype=_F64)[:, :N_EXTERNAL]
    p = torch.zeros(n, dtype=_F64)
    # ---- before: registration, marker and clock with the prior arm ----
    p, info_before = problem.solve(p, fit_b, ext, opts.max_iterations, tau_bounds)
    p_before = p.clone()
    # ---- the structural null space: random configurations of the arm ----
    lower = np.full(dof, -math.pi) if lower_rad is None else np.asarray(lower_rad, dtype=np.float64)
    upper = np.full(dof, math.pi) if upper_rad is None else np.asarray(upper_rad, dtype=np.float64)
    q_ref = _reference_q(lower, upper, REFERENCE_CONFIGURATIONS, opts.seed)
    Rr, pr = model.predict(p, q_ref)
    ref = _Batch(torch.zeros(len(q_ref), dtype=_F64), Rr, pr, None, q_ref)
    _, J_ref = problem.jacobian(p, ref)
    kin = list(range(N_EXTERNAL, n))
    Jk_ref = _eliminate(J_ref, kin, list(range(12)))
    _, S_ref, Vt_ref = torch.linalg.svd(Jk_ref, full_matrices=True)
    n_ident = int((S_ref > STRUCTURAL_RTOL * S_ref[0]).sum())
    V = Vt_ref[:n_ident].T.clone()  # (6 dof, r): the identifiable kinematic directions
    V[V.abs() < 1e-12] = 0.0  # rounding of exact zeros: a parameter no direction moves stays exactly at its prior
    V_null = Vt_ref[n_ident:].T
    E = torch.zeros(n, N_EXTERNAL + n_ident, dtype=_F64)
    E[:N_EXTERNAL, :N_EXTERNAL] = torch.eye(N_EXTERNAL, dtype=_F64)
    E[N_EXTERNAL:, N_EXTERNAL:] = V
    # ---- the run's observability of what is left ----
    J_run = info_before["J"]
    Jr = J_run @ E
    sv = torch.linalg.svdvals(Jr)
    cond = float(sv[0] / sv[-1]) if float(sv[-1]) > 0 else math.inf
    Jk_run = _eliminate(Jr, list(range(N_EXTERNAL, N_EXTERNAL + n_ident)), list(range(N_EXTERNAL)))
    _, S_kin, Vt_kin = torch.linalg.svd(Jk_run, full_matrices=False)
    kin_cond = float(S_kin[0] / S_kin[-1]) if n_ident and float(S_kin[-1]) > 0 else (math.inf if n_ident else 1.0)
    if not cond <= opts.max_condition or not kin_cond <= opts.max_condition:
        _, _, Vt_all = torch.linalg.svd(Jr, full_matrices=False)
        weakest = (E @ Vt_all[-1]).numpy() if cond >= kin_cond else (E[:, N_EXTERNAL:] @ Vt_kin[-1]).numpy()
        raise CommissioningError(
            f"{what}: the run cannot identify the arm: the condition number of its identification Jacobian is "
            f"{max(cond, kin_cond):.3g} (at most commission.max_condition={opts.max_condition:g}); its weakest direction "
            f"moves {_describe_direction(weakest, origin_names)}: vary the motion more (every joint over a wide "
            f"range, the wrist in many orientations)")
    # ---- after: everything identifiable ----
    p, info = problem.solve(p, fit_b, E, opts.max_iterations, tau_bounds)
    noise_given = opts.position_noise_mm is not None and opts.orientation_noise_deg is not None
    m = 3 * len(fit_b)
    dofs = max(m - E.shape[1] / 2, 1.0)

    def noise_of(pp):
        fit_b.refresh(model.tau0 + float(pp[12]) * MS)
        e_p, e_r = problem.raw(pp, fit_b)
        return math.sqrt(float((e_p ** 2).sum()) / dofs), math.sqrt(float((e_r ** 2).sum()) / dofs)

    est_mm, est_mrad = noise_of(p)
    if not noise_given:  # once more with the noise the residuals show
        problem.sigma_mm = opts.position_noise_mm if opts.position_noise_mm is not None else max(est_mm, 1e-6)
        problem.sigma_mrad = (math.radians(opts.orientation_noise_deg) / MRAD if opts.orientation_noise_deg is not None
                              else max(est_mrad, 1e-6))
        p, info2 = problem.solve(p, fit_b, E, opts.max_iterations, tau_bounds)
        info = {**info2, "iterations": info["iterations"] + info2["iterations"]}
        est_mm, est_mrad = noise_of(p)
    tau = model.time_offset_s(p)
    if not tau_bounds[0] < tau < tau_bounds[1]:
        raise CommissioningError(
            f"{what}: the clock offset lies outside the search window: the fit ends at its edge, time_offset_s="
            f"{tau:.4g} s (searched {tau_bounds[0]:.4g} .. {tau_bounds[1]:.4g} s); set recording.time_offset_s nearer "
            f"how far the tracker's clock is ahead of the robot's, or widen commission.time_search_s")
    # ---- covariance (whitened residuals: the noise as estimated or given) ----
    J = info["J"] @ E
    A = J.T @ J
    cov_red = torch.linalg.inv(A)
    cov = E @ cov_red @ E.T  # (n, n) scaled units^2
    se = torch.sqrt(torch.diag(cov).clamp(min=0)).numpy()
    sv_final = torch.linalg.svdvals(J).numpy()
    Jk_fin = _eliminate(J, list(range(N_EXTERNAL, J.shape[1])), list(range(N_EXTERNAL)))
    S_kin_final = torch.linalg.svdvals(Jk_fin).numpy() if n_ident else np.zeros(0)

    def pose_se(s):
        return [float(s[0]), float(s[1]), float(s[2]),
                *(float(math.degrees(x * MRAD)) for x in s[3:6])]

    identifiable_share = (V ** 2).sum(1).reshape(dof, 6).numpy()  # per parameter, the share in V's span
    se[N_EXTERNAL:][identifiable_share.reshape(-1) < 1e-9] = 0.0  # held at the prior: no error
    kin_se = se[N_EXTERNAL:].reshape(dof, 6)
    # ---- residuals and the trace ----
    before = _summary(problem, p_before, fit_b, hold_b)
    after = _summary(problem, p, fit_b, hold_b)
    all_b = batch(idx)
    eb_p, eb_r = _errors(problem, p_before, all_b)
    ea_p, ea_r = _errors(problem, p, all_b)
    all_b.refresh(tau)
    trace = {"t_s": (t_trk[idx] - tau + t_ref), "position_before_mm": eb_p.numpy(), "orientation_before_deg": eb_r.numpy(),
             "position_after_mm": ea_p.numpy(), "orientation_after_deg": ea_r.numpy(),
             "held_out": np.isin(idx, hold_i)}
    null_desc = [_describe_direction(np.concatenate((np.zeros(N_EXTERNAL), V_null[:, k].numpy())), origin_names)
                 for k in range(V_null.shape[1])]
    observability = {
        "parameters": n, "identifiable": N_EXTERNAL + n_ident, "kinematic_identifiable": n_ident,
        "unidentifiable": 6 * dof - n_ident,
        "condition_number": float(sv_final[0] / sv_final[-1]),
        "singular_values": [float(x) for x in sv_final],
        "kinematic_condition_number": float(S_kin_final[0] / S_kin_final[-1]) if n_ident else None,
        "kinematic_singular_values": [float(x) for x in S_kin_final],
        "noise_amplification_index": float(S_kin_final[-1] ** 2 / S_kin_final[0]) if n_ident else None,
        "max_condition": opts.max_condition,
        "identifiable_share": identifiable_share,
        "unidentifiable_directions": null_desc,
        "structural_singular_values": [float(x) for x in S_ref],
    }
    fit = {"seed_time_offset_s": tau_seed, "seed_position_rms_mm": seed_rms_m / MM,
           "iterations_before": info_before["iterations"], "iterations": info["iterations"],
           "converged": bool(info["converged"] and info_before["converged"]),
           "time_search_s": [tau_ref - S, tau_ref + S], "weights": {"position_mm": problem.sigma_mm,
                                                                    "orientation_deg": math.degrees(problem.sigma_mrad * MRAD)}}
    run = {**facts, "samples": int(len(idx)), "fitted": int(len(fit_i)), "held_out": int(len(hold_i)),
           "tracker_samples": int(len(t_tracker_s)), "outside_window": int(len(t_tracker_s) - len(idx)),
           "robot_time_s": [float(t_rob0[idx[0]] + t_ref), float(t_rob0[idx[-1]] + t_ref)],
           "held_out_from_s": float(split + t_ref) if len(hold_i) else None}
    return Commissioning(
        origins=model.origin_transforms(p), prior_origins=np.asarray(prior_origins, dtype=np.float64).copy(),
        tip=np.asarray(tip, dtype=np.float64).copy(), registration=model.registration(p), marker=model.marker(p),
        time_offset_s=tau,
        stderr={"registration": pose_se(se[0:6]), "marker": pose_se(se[6:12]), "time_offset_ms": float(se[12]),
                "kinematics": [pose_se(r) for r in kin_se]},
        residuals={"before": before, "after": after},
        noise={"position_mm": est_mm, "orientation_deg": math.degrees(est_mrad * MRAD),
               "estimated": not noise_given},
        observability=observability, fit=fit, run=run, trace=trace, parameters=p.numpy(), covariance=cov.numpy(),
        basis=V.numpy())


def kinematic_parameters(origins: np.ndarray, prior_origins: np.ndarray) -> np.ndarray:
    """(dof, 4, 4) origins as the (6 dof,) scaled kinematic parameters of :class:`ArmModel` around
    ``prior_origins``: ``dt`` (mm, parent frame) and the Cayley vector of ``R0^T R`` (mrad)."""
    out = []
    for O, O0 in zip(np.asarray(origins, dtype=np.float64), np.asarray(prior_origins, dtype=np.float64)):
        dR = O0[:3, :3].T @ O[:3, :3]
        c = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (1.0 + np.trace(dR))  # tan(a/2) axis
        out.append(np.concatenate(((O[:3, 3] - O0[:3, 3]) / MM, 2 * c / MRAD)))
    return np.concatenate(out)


def in_gauge(result: Commissioning, origins: np.ndarray, registration: np.ndarray, marker: np.ndarray,
             n: int = 400, seed: int = 1, lower_rad=None, upper_rad=None) -> dict:
    """An arm (``origins`` (dof, 4, 4)) with a tracker (``registration``) and a marker, re-expressed
    in ``result``'s gauge: the kinematics at ``result.prior_origins`` plus a change in the span of
    ``result.basis`` only (its unidentifiable directions held at the prior), the registration and
    the marker absorbing the rest. An exact equivalent (the same tracker poses at every
    configuration: ``rms_mm`` says how close, on ``n`` random ones): what an estimate of a
    simulated arm is compared with. Returns {origins, registration, marker, kinematic_parameters, rms_mm}."""
    dof = result.dof
    lower = np.full(dof, -math.pi) if lower_rad is None else np.asarray(lower_rad, dtype=np.float64)
    upper = np.full(dof, math.pi) if upper_rad is None else np.asarray(upper_rad, dtype=np.float64)
    q = _reference_q(lower, upper, n, seed)
    truth = ArmModel(origins, result.tip, registration, marker, 0.0)
    R, pos = truth.predict(torch.zeros(truth.n_params, dtype=_F64), q)
    model = ArmModel(result.prior_origins, result.tip, registration, marker, 0.0)
    b = _Batch(torch.zeros(n, dtype=_F64), R, pos, None, q)
    V = torch.from_numpy(result.basis)
    E = torch.zeros(model.n_params, 12 + V.shape[1], dtype=_F64)
    E[:12, :12] = torch.eye(12, dtype=_F64)
    E[N_EXTERNAL:, 12:] = V
    problem = Problem(model, 1e-3, 1e-3)
    p, _ = problem.solve(torch.zeros(model.n_params, dtype=_F64), b, E, 100)
    e_p, _ = _errors(problem, p, b)
    return {"origins": model.origin_transforms(p), "registration": model.registration(p), "marker": model.marker(p),
            "kinematic_parameters": p[N_EXTERNAL:].numpy(), "rms_mm": _rms(e_p)}
