"""The forward-kinematics engine: one program per robot, with a per-sample NumPy twin.

:func:`fold_chain` folds a chain's float64 transforms into the constants of
``T = C_0 Rz(q_1) C_1 ... Rz(q_n) C_n``; :class:`FkProgram` compiles them once into column updates
on (4, N) tensors (every joint rotation mixes two columns of the running rotation, no 4x4
products): :meth:`ur10fd.sim.robot.Robot.fk`. :class:`SampleKinematics` evaluates the same product
for one configuration on preallocated NumPy buffers (the online monitor's per-sample path, and
the program's own path for a handful of poses, where torch's per-operation overhead dominates);
:func:`compile_chain` generates the same product as straight-line float arithmetic (the monitor's
fused residual features compute the nominal pose with it in a few microseconds).
pytorch-kinematics' FK (``Robot.fk_reference``) and the closed-form DH product
(:func:`ur10fd.sim.dh.dh_fk`) are the references both are tested against.
"""

from __future__ import annotations

import math
from typing import Callable, Optional, Sequence

import numpy as np
import torch

from ur10fd.sim.rotations import z_alignment


def fold_chain(steps: Sequence[tuple[torch.Tensor, Optional[Sequence[float]]]]) -> torch.Tensor:
    """Fold a serial chain's fixed transforms: ``steps`` are (origin (4, 4), axis or None for a
    fixed joint) from root to tip. Returns the (dof + 1, 4, 4) float64 constants C_i of
    ``T = C_0 Rz(q_1) C_1 ... Rz(q_n) C_n``, every revolute axis turned into a local z."""
    consts, running = [], torch.eye(4, dtype=torch.float64)
    align_prev_T = torch.eye(4, dtype=torch.float64)
    for origin, axis in steps:
        running = running @ origin
        if axis is not None:
            A = z_alignment(axis)
            consts.append(align_prev_T @ running @ A)
            align_prev_T, running = A.T.contiguous(), torch.eye(4, dtype=torch.float64)
    consts.append(align_prev_T @ running)
    return torch.stack(consts)


# --------------------------------------------------------------------------------------------
# The fast path's program: the chain T = C_0 Rz(q_1) C_1 ... Rz(q_n) C_n unrolled once into
# column operations (built in float64 from the folded constants, executed per call).
# --------------------------------------------------------------------------------------------
#: Entries of a folded constant at most this large are rounding residue of an exact zero (e.g.
#: cos(pi/2) = 6e-17); skipping them changes a pose by less than 1e-15.
_FK_ZERO = 1e-15
#: Up to this many poses per call, the per-sample twin beats torch's per-operation overhead;
#: above, the batched column program runs.
_FK_SCALAR_MAX_N = 4
#: Batches above this are run in slices of it, so the program's working set stays in cache.
_FK_CHUNK_N = 32768


class FkProgram:
    """``T = C_0 Rz(q_1) C_1 ... Rz(q_n) C_n`` as column updates on (4, N) tensors.

    The running pose ``[R p]`` is held as three rotation columns and the position, each a (4, N)
    tensor (batch last, so every update is one contiguous elementwise pass; the fourth row is the
    pose's bottom row, 0 or 1, so the result is four column copies). A column is a tensor
    times a scale fixed at build time, so a constant that only permutes, negates or rescales
    columns (the UR10's ``Rx(+-pi/2)``) costs no operation, only bookkeeping here. Joint i then
    costs ``a = c R0 + s R1`` and ``b = c R1 - s R0`` (two passes each) and one pass per
    remaining nonzero term of ``C_i``: no 4x4 products, no stack. Every scale and weight is
    computed in float64 from the chain's float64 constants.
    """

    def __init__(self, consts64: torch.Tensor):
        self._consts64 = consts64.to(torch.float64)
        C = self._consts64
        self.dof = C.shape[0] - 1
        start = C[0, :3, :]
        self.start64 = tuple(tuple(float(v) for v in start[:, j]) for j in range(4))  # 4 columns of 3
        scales = [1.0, 1.0, 1.0]  # rotation column j is scales[j] * (its tensor)
        self.joints = []
        for i in range(1, self.dof + 1):
            K = C[i].tolist()
            # Sources after Rz(q_i): 0 = a (scale k0), 1 = b (scale k1), 2 = column 2 (scale k2).
            k0, k1, _ = src_scale = tuple(scales)
            cols, scales = [], []
            for j in range(3):
                terms = [(r, src_scale[r] * K[r][j]) for r in range(3) if abs(K[r][j]) > _FK_ZERO]
                # the largest term leads: a tiny lead (cos(1.57079632679) = 5e-12) would scale the
                # column's tensor by 1/lead at every such joint and overflow float32
                terms.sort(key=lambda t: -abs(t[1]))
                lead = terms[0][1]
                cols.append((terms[0][0], tuple((r, w / lead) for r, w in terms[1:])))
                scales.append(lead)
            pos = tuple((r, src_scale[r] * K[r][3]) for r in range(3) if abs(K[r][3]) > _FK_ZERO)
            used = {r for r, _ in pos} | {r for lead, rest in cols for r in (lead, *(t for t, _ in rest))}
            # a = k0 (c T0 + (k1/k0) s T1);  b = k1 (c T1 - (k0/k1) s T0)
            self.joints.append((k1 / k0, -k0 / k1, 0 in used, 1 in used, tuple(cols), pos))
        self.scales = tuple(scales)
        self._start: dict = {}

    def _constants(self, dtype: torch.dtype) -> tuple[torch.Tensor, ...]:
        """The base's columns as (4, 1) tensors: three rotation columns ending in 0, the position
        ending in 1, so the final columns carry the pose's bottom row [0 0 0 1] with them."""
        if dtype not in self._start:
            self._start[dtype] = tuple(torch.tensor((*col, 1.0 if j == 3 else 0.0), dtype=dtype).view(4, 1)
                                       for j, col in enumerate(self.start64))
        return self._start[dtype]

    def __call__(self, q_rad: torch.Tensor) -> torch.Tensor:
        n = q_rad.shape[0]
        if n <= _FK_SCALAR_MAX_N and not q_rad.requires_grad:
            return self._scalar(q_rad)
        T = torch.empty(n, 4, 4, dtype=q_rad.dtype)
        for i in range(0, n, _FK_CHUNK_N):
            self._batched(q_rad[i:i + _FK_CHUNK_N], T[i:i + _FK_CHUNK_N])
        return T

    def _batched(self, q_rad: torch.Tensor, out: torch.Tensor) -> None:
        """q_rad (n, dof) -> poses written into ``out`` (n, 4, 4)."""
        n = q_rad.shape[0]
        t0, t1, t2, p = self._constants(q_rad.dtype)  # (4, 1): broadcast by the first joint
        # (dof, n): joint i's angles contiguous (numpy's transposing copy is several times torch's)
        qT = q_rad.T.contiguous() if q_rad.requires_grad else torch.from_numpy(np.ascontiguousarray(q_rad.numpy().T))
        cos, sin = torch.cos(qT), torch.sin(qT)
        p_owned = False
        for i, (ka, kb, need_a, need_b, cols, pos) in enumerate(self.joints):
            c, s = cos[i], sin[i]
            src = (torch.mul(t0, c).addcmul_(t1, s, value=ka) if need_a else None,
                   torch.mul(t1, c).addcmul_(t0, s, value=kb) if need_b else None,
                   t2)
            new = []
            for lead, rest in cols:
                col = src[lead]
                if rest:
                    col = torch.add(col, src[rest[0][0]], alpha=rest[0][1])
                    for r, w in rest[1:]:
                        col.add_(src[r], alpha=w)
                new.append(col)
            for r, w in pos:
                if p_owned and p.shape[1] == n:
                    p.add_(src[r], alpha=w)
                else:
                    p, p_owned = torch.add(p, src[r], alpha=w), True
            t0, t1, t2 = new
        cols_out = out.permute(2, 1, 0)  # (4 columns, 4 rows, n) view of out
        for j, (t, k) in enumerate(zip((t0, t1, t2), self.scales)):
            if k == 1.0:
                cols_out[j].copy_(t)
            elif t.requires_grad:  # out= does not record a graph
                cols_out[j].copy_(t * k)
            else:
                torch.mul(t, k, out=cols_out[j])
        cols_out[3].copy_(p)

    def _scalar(self, q_rad: torch.Tensor) -> torch.Tensor:
        """The same product for a handful of poses, on the per-sample twin (float64); q's dtype out."""
        twin = self.__dict__.get("_twin")
        if twin is None:
            twin = self._twin = SampleKinematics(consts64=self._consts64, check=False)
        f64 = q_rad.dtype == torch.float64
        q = q_rad.numpy() if f64 else q_rad.numpy().astype(np.float64)  # numpy's casts cost less than torch's
        T = np.empty((q.shape[0], 4, 4))
        for k in range(q.shape[0]):
            T[k] = twin(q[k])
        return torch.from_numpy(T if f64 else T.astype(np.float32))


class SampleKinematics:
    """``robot.fk`` for one configuration: q (dof,) rad -> (4, 4) metres, float64.

    The same product as :meth:`Robot.fk` (``C_0 Rz(q_1) C_1 ... Rz(q_n) C_n`` with the robot's
    folded float64 constants) on preallocated 4x4 buffers. Checked against ``robot.fk`` at
    construction (1e-12 m and 1e-12 on rotation entries).
    """

    def __init__(self, robot=None, check: bool = True, consts64: Optional[torch.Tensor] = None):
        self.robot = robot
        C = (robot.folded_transforms if consts64 is None else consts64).to(torch.float64).numpy()  # (dof + 1, 4, 4)
        self.dof = C.shape[0] - 1
        self._C = [np.ascontiguousarray(C[i]) for i in range(C.shape[0])]
        self._Z = np.eye(4)
        self._T = np.empty((4, 4))
        self._tmp = np.empty((4, 4))
        if check and robot is not None:
            self._self_check()

    def __call__(self, q_rad: np.ndarray) -> np.ndarray:
        """q_rad (dof,) float64 -> (4, 4) base-to-tip pose (a view of an internal buffer, valid
        until the next call)."""
        T, tmp, Z, C = self._T, self._tmp, self._Z, self._C
        np.copyto(T, C[0])
        for i in range(self.dof):
            c, s = math.cos(q_rad[i]), math.sin(q_rad[i])
            Z[0, 0] = c
            Z[0, 1] = -s
            Z[1, 0] = s
            Z[1, 1] = c
            np.matmul(T, Z, out=tmp)
            np.matmul(tmp, C[i + 1], out=T)
        return T

    def _self_check(self, n: int = 32) -> None:
        g = torch.Generator().manual_seed(0)
        q = (torch.rand(n, self.dof, generator=g, dtype=torch.float64) - 0.5) * 4 * math.pi
        ref = self.robot.fk(q).numpy()
        err = max(float(np.abs(self(q[k].numpy()) - ref[k]).max()) for k in range(n))
        if err > 1e-12:
            raise RuntimeError(f"per-sample kinematics differs from robot.fk by {err:.3g}; fix SampleKinematics")


# --------------------------------------------------------------------------------------------
# The chain as straight-line float arithmetic (the monitor's fused residual path)
# --------------------------------------------------------------------------------------------
_CHAIN_ZERO = 1e-15


class _ChainEmitter:
    """Straight-line Python for a product of linear forms: an entry is ``(coef, vars)`` (a
    constant, or a constant times one variable) until a sum or a product of variables needs a
    temporary, which is emitted as one line."""

    def __init__(self):
        self.lines: list[str] = []

    def entry(self, terms: list) -> tuple:
        acc: dict = {}
        for coef, names in terms:
            if abs(coef) > _CHAIN_ZERO:
                acc[names] = acc.get(names, 0.0) + coef
        kept = [(c, v) for v, c in acc.items() if abs(c) > _CHAIN_ZERO]
        if not kept:
            return (0.0, ())
        if len(kept) == 1 and len(kept[0][1]) <= 1:
            return kept[0]
        name = f"t{len(self.lines)}"
        self.lines.append(f"    {name} = " + " + ".join(self._term(c, v) for c, v in kept))
        return (1.0, (name,))

    @staticmethod
    def _term(c: float, names: tuple) -> str:
        if not names:
            return repr(float(c))
        f = "*".join(names)
        return f if c == 1.0 else f"-{f}" if c == -1.0 else f"{float(c)!r}*{f}"


def compile_chain(consts64: torch.Tensor, axes: bool = False) -> Callable[[list, list], tuple]:
    """The forward kinematics ``C_0 Rz(q_1) C_1 ... Rz(q_n) C_n`` of folded float64 constants
    (``Robot.folded_transforms``) as one generated Python function ``fk(cos, sin)`` -> the pose's
    rows 0-2 as 12 floats, row-major: straight-line arithmetic on floats, the exact zeros and
    unit factors of the constants (a UR arm's are mostly permutations) folded away. The same
    product as :class:`SampleKinematics` in a few microseconds instead of a dozen NumPy calls.
    ``axes``: then, per joint i, its axis ``z_i`` and origin ``o_i`` in the base frame (6 floats
    each: columns 2 and 3 of ``C_0 Rz(q_1) ... C_{i-1}``, which ``Rz(q_i)`` leaves alone), the
    pose Jacobian's ingredients (:func:`ur10fd.sim.jacobian.chain_frames`)."""
    C = consts64.to(torch.float64).numpy()
    dof = C.shape[0] - 1
    em = _ChainEmitter()

    def times(e, coef, var=None):
        return (e[0] * coef, e[1] + ((var,) if var else ()))

    A = [[(float(C[0, r, j]), ()) for j in range(4)] for r in range(3)]
    frames = []
    for i in range(dof):
        c, s = f"c{i}", f"s{i}"
        if axes:
            frames += [A[r][2] for r in range(3)] + [A[r][3] for r in range(3)]
        B = [[em.entry([times(a[0], 1.0, c), times(a[1], 1.0, s)]),  # T Rz(q): columns 0 and 1 turn
              em.entry([times(a[1], 1.0, c), times(a[0], -1.0, s)]), a[2], a[3]] for a in A]
        K = C[i + 1]
        A = [[em.entry([times(b[k], float(K[k, j])) for k in range(3)] + ([b[3]] if j == 3 else []))
              for j in range(4)] for b in B]  # T C_i (rows 0-2 of a rigid transform)
    unpack = [f"    {', '.join(f'{x}{i}' for i in range(dof))}{',' if dof == 1 else ''} = {x}" for x in ("c", "s")]
    out = ", ".join([_ChainEmitter._term(*A[r][j]) for r in range(3) for j in range(4)]
                    + [_ChainEmitter._term(*e) for e in frames])
    src = "\n".join(["def fk(c, s):", *unpack, *em.lines, f"    return ({out})"])
    namespace: dict = {}
    exec(compile(src, "<ur10fd.sim.fk.compile_chain>", "exec"), namespace)  # noqa: S102 (our own numbers only)
    return namespace["fk"]
