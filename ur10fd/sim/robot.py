"""The robot: the serial chain between two links of a URDF (a file, or a shipped robot by name).

The URDF's tree is read first (links, joints, which joint is whose parent) to pick the chain from
``root_link`` to ``tip_link``; only that chain's joints are handed to pytorch-kinematics, which
parses them (its messages about unknown tags silenced) and builds the reference chain
(:meth:`Robot.fk_reference`). Side branches never reach it. The chain's fixed transforms and axes
are then rebuilt in float64 from the URDF's own numbers, for pytorch-kinematics' chain and for
the fast path (:meth:`Robot.fk`, a column program over the folded constants).

A UR arm may be loaded with its own factory calibration (``load_robot("ur10e",
calibration="my_robot_calibration.yaml")``, UR's ``kinematics:`` YAML,
:mod:`ur10fd.sim.calibration`): the file's six joint origins replace the model's, through a URDF
of the same layout, so the calibrated arm goes through the same parse and the same FK engines.
``Robot.kinematics_hash`` names the kinematics: the file's hash, else a stable hash of the URDF
chain's own numbers.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import io
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import torch

from ur10fd import _checks
from ur10fd.resources import urdf_dir
from ur10fd.sim.calibration import UR_ARMS, UR_URDF_ARMS, Calibration, load_calibration, ur_urdf
from ur10fd.sim.dh import DH_TABLES
from ur10fd.sim.fk import FkProgram, fold_chain
from ur10fd.sim.rotations import origin_matrix, unit_axis

DEFAULT_URDF = urdf_dir() / "ur10.urdf"
#: Joint types a chain may hold: ``continuous`` is a revolute joint without position limits.
_MOVABLE = ("revolute", "continuous")
#: URDF's default joint axis (pytorch-kinematics would take z; the URDF spec says x).
_DEFAULT_AXIS = (1.0, 0.0, 0.0)


def shipped_robots() -> tuple[str, ...]:
    """The study's arms ``load_robot`` accepts by name: ``urdf/<name>.urdf`` for each DH table
    (the other UR arms: :func:`shipped_ur_arms`)."""
    return tuple(DH_TABLES)


def shipped_ur_arms() -> tuple[str, ...]:
    """The further UR arms ``load_robot`` accepts by name (``urdf/<name>.urdf`` from UR's nominal
    kinematics, :data:`ur10fd.sim.calibration.UR_ARMS`): ur3e, ur5e, ur10e, ur16e, ur20, ur30."""
    return UR_URDF_ARMS


def resolve_urdf(urdf: Optional[str | Path]) -> Path:
    """The URDF file of ``urdf``: None -> the UR10; a shipped name; else an existing file."""
    if urdf is None:
        return DEFAULT_URDF
    if isinstance(urdf, str) and (urdf in DH_TABLES or urdf in UR_URDF_ARMS):
        return urdf_dir() / f"{urdf}.urdf"
    path = Path(urdf)
    if not path.is_file():
        raise ValueError(f"urdf {str(urdf)!r} does not exist and is not a shipped robot "
                         f"(shipped: {', '.join(shipped_robots())}) nor a shipped UR arm ({', '.join(UR_URDF_ARMS)})")
    return path


_one_line = _checks.one_line  # the one exception-to-line rule (ur10fd._checks)


# --------------------------------------------------------------------------------------------
# The URDF's tree and the chain through it
# --------------------------------------------------------------------------------------------
def _read_tree(path: Path, data: bytes) -> tuple[ET.Element, list[str], dict[str, ET.Element]]:
    """(the <robot> element, its link names, child link -> the joint element above it)."""
    try:
        robot = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ValueError(f"{path}: not a valid URDF (unparsable XML: {_one_line(exc)})") from None
    if robot.tag != "robot":
        raise ValueError(f"{path}: not a valid URDF (the root element is <{robot.tag}>, not <robot>)")
    links = [ln.get("name") for ln in robot.findall("link")]
    known, above = set(links), {}
    for j in robot.findall("joint"):
        ends = [(e.get("link") if e is not None else None) for e in (j.find("parent"), j.find("child"))]
        if None in ends:
            raise ValueError(f"{path}: not a valid URDF (joint {j.get('name')!r} lacks <parent link=> or <child link=>)")
        if not set(ends) <= known:
            raise ValueError(f"{path}: not a valid URDF (joint {j.get('name')!r} names an undeclared link: {ends})")
        if ends[1] in above:
            raise ValueError(f"{path}: not a valid URDF (link {ends[1]!r} is the child of two joints)")
        above[ends[1]] = j
    return robot, links, above


def _parent(joint: ET.Element) -> str:
    return joint.find("parent").get("link")


def _default_root(path: Path, links: list[str], above: dict[str, ET.Element], tip: Optional[str]) -> str:
    """The top of ``tip``'s branch, or the tree's only root link."""
    if tip is not None:
        link, seen = tip, set()
        while link in above and link not in seen:
            seen.add(link)
            link = _parent(above[link])
        return link
    roots = [ln for ln in links if ln not in above]
    if len(roots) != 1:
        raise ValueError(f"{path}: the URDF has {len(roots)} root links ({', '.join(roots) or 'a cycle'}); "
                         "give root_link=")
    return roots[0]


def _default_tip(path: Path, links: list[str], above: dict[str, ET.Element], root: str) -> str:
    """The only leaf link below ``root``; ValueError listing the leaves if the tree branches."""
    below: dict[str, list[str]] = {}
    for child, j in above.items():
        below.setdefault(_parent(j), []).append(child)
    leaves, todo, seen = [], [root], set()
    while todo:
        link = todo.pop()
        if link in seen:
            continue
        seen.add(link)
        todo.extend(reversed(below.get(link, [])))
        if link not in below:
            leaves.append(link)
    if len(leaves) != 1:
        raise ValueError(f"{path}: not a serial chain: the tree below {root!r} branches; give tip_link= one of "
                         f"its leaf links: {', '.join(leaves)}")
    return leaves[0]


def select_chain(path: Path, links: list[str], above: dict[str, ET.Element],
                 root_link: Optional[str], tip_link: Optional[str]) -> tuple[str, str, list[ET.Element]]:
    """(root, tip, the joint elements from root to tip) of the URDF tree ``above``."""
    for role, name in (("root_link", root_link), ("tip_link", tip_link)):
        if name is not None and name not in links:
            raise ValueError(f"{path}: no link {name!r} ({role}={name!r}); its links: {', '.join(links)}")
    root = root_link if root_link is not None else _default_root(path, links, above, tip_link)
    tip = tip_link if tip_link is not None else _default_tip(path, links, above, root)
    chain, link = [], tip
    while link != root:
        if link not in above or len(chain) > len(links):
            raise ValueError(f"{path}: tip_link {tip!r} is not below root_link {root!r}")
        chain.append(above[link])
        link = _parent(above[link])
    chain.reverse()
    for j in chain:
        if j.get("type") not in _MOVABLE + ("fixed",):
            raise ValueError(f"{path}: joint {j.get('name')!r} between {root!r} and {tip!r} is {j.get('type')}; "
                             "only revolute, continuous and fixed joints are supported")
    if not any(j.get("type") in _MOVABLE for j in chain):
        raise ValueError(f"{path}: no movable joint between root_link {root!r} and tip_link {tip!r}")
    return root, tip, chain


def _serial_urdf(robot: ET.Element, root: str, chain: list[ET.Element]) -> bytes:
    """A URDF of the chain alone: its joints verbatim, its links bare (no geometry)."""
    out = ET.Element("robot", {"name": robot.get("name") or "robot"})
    for name in [root] + [j.find("child").get("link") for j in chain]:
        ET.SubElement(out, "link", {"name": name})
    out.extend(copy.deepcopy(j) for j in chain)
    return ET.tostring(out)


# --------------------------------------------------------------------------------------------
# The chain's numbers: pytorch-kinematics' parse, rebuilt in float64
# --------------------------------------------------------------------------------------------
@dataclass
class _Chain:
    path: Path
    name: str
    root_link: str
    tip_link: str
    joints: list  # pytorch-kinematics' URDF joints, root to tip
    pk_chain: object  # pytorch_kinematics.SerialChain, float64


def _parse_chain(urdf: Optional[str | Path], root_link: Optional[str], tip_link: Optional[str],
                 text: Optional[bytes] = None) -> _Chain:
    """``urdf``'s chain; ``text``: the URDF's bytes instead of the file's (a calibrated UR arm)."""
    import pytorch_kinematics as pk
    from pytorch_kinematics.urdf_parser_py.urdf import URDF

    path = resolve_urdf(urdf)
    robot, links, above = _read_tree(path, path.read_bytes() if text is None else text)
    root, tip, chain = select_chain(path, links, above, root_link, tip_link)
    data = _serial_urdf(robot, root, chain)
    try:  # the parser writes a line per unknown tag or attribute (gazebo, meshes, ...) to stderr
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            model = URDF.from_xml_string(data)
            pk_chain = pk.build_serial_chain_from_urdf(data, tip, root).to(dtype=torch.float64)
    except Exception as exc:  # lxml / parser errors come in many types
        raise ValueError(f"{path}: not a valid URDF between {root!r} and {tip!r} ({_one_line(exc)})") from None
    by_name = {j.name: j for j in model.joints}
    return _Chain(path, robot.get("name") or path.stem, root, tip, [by_name[j.get("name")] for j in chain], pk_chain)


def _origin(joint) -> torch.Tensor:
    o = joint.origin
    return origin_matrix(o.xyz if o is not None else None, o.rpy if o is not None else None)


def _axis(joint) -> tuple[float, ...]:
    return tuple(joint.axis) if joint.axis is not None else _DEFAULT_AXIS


def _exact_pk_chain(c: _Chain) -> None:
    """Put the float64 URDF numbers into pytorch-kinematics' chain (it rounds offsets and axes
    through float32): every frame's static offset below the root, every joint axis."""
    pk_chain, by_name = c.pk_chain, {j.name: j for j in c.joints}
    offs = pk_chain._static_offsets.clone()
    for idx, fname in pk_chain.idx_to_frame.items():
        jname = pk_chain.find_frame(fname).joint.name
        if idx != 0 and jname in by_name:
            offs[idx] = _origin(by_name[jname])
    pk_chain._static_offsets = offs
    axes = pk_chain.axes.clone()
    for k, jname in enumerate(pk_chain.get_joint_parameter_names()):
        axes[k] = unit_axis(_axis(by_name[jname]))
    pk_chain.axes = axes


def _chain_hash(joints) -> str:
    """``nominal_<16 hex>``: SHA-256 of the chain's own numbers as the URDF gives them (joint names,
    types, origins, axes; Python's exact float repr), the same on every machine."""
    def nums(v):
        return None if v is None else tuple(float(x) for x in v)

    text = repr([(j.name, j.type, nums(j.origin.xyz) if j.origin is not None else None,
                  nums(j.origin.rpy) if j.origin is not None else None, nums(j.axis)) for j in joints])
    return "nominal_" + hashlib.sha256(text.encode()).hexdigest()[:16]


def _calibrated_urdf(urdf, root_link, tip_link, calibration) -> tuple[str, Calibration, bytes]:
    """(the UR arm's name, its checked calibration, the URDF of the calibrated chain)."""
    name = "ur10" if urdf is None else urdf
    if not (isinstance(name, str) and name in UR_ARMS):
        raise ValueError(f"calibration= needs a shipped UR arm as urdf ({', '.join(UR_ARMS)}), got urdf={str(urdf)!r}")
    for role, link, allowed in (("root_link", root_link, "base_link"), ("tip_link", tip_link, "tool0")):
        if link not in (None, allowed):
            raise ValueError(f"{role}={link!r} is not allowed with calibration=: the calibration is the whole "
                             f"base_link-to-tool0 chain (leave {role} unset or give {allowed!r})")
    cal = load_calibration(calibration, name)
    note = (f"{name} with the calibration {cal.source or '(given in memory)'} (hash {cal.hash}), "
            "by ur10fd.sim.calibration.ur_urdf")
    return name, cal, ur_urdf(name, cal.origins, note=note).encode()


def _limits(joints) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(lower rad, upper rad, velocity rad/s), each (dof,) float64; inf where the URDF has none."""
    lower, upper, vel = [], [], []
    for j in joints:
        lim = j.limit
        bounded = j.type == "revolute" and lim is not None
        lower.append(lim.lower if bounded and lim.lower is not None else -math.inf)
        upper.append(lim.upper if bounded and lim.upper is not None else math.inf)
        vel.append(lim.velocity if lim is not None and lim.velocity is not None else math.inf)
    return tuple(torch.tensor(v, dtype=torch.float64) for v in (lower, upper, vel))


# --------------------------------------------------------------------------------------------
# The robot
# --------------------------------------------------------------------------------------------
class Robot:
    """A serial chain of revolute joints between two links of a URDF.

    ``fk(q)`` maps (N, dof) joint angles in radians to (N, 4, 4) root-to-tip poses in metres, in
    q's dtype (float32 or float64), on the CPU. ``urdf``: a URDF path or a shipped robot's name
    (``shipped_robots()``, ``shipped_ur_arms()``), default the UR10; ``root_link``: default the
    URDF's root; ``tip_link``: default the only leaf below the root. ``calibration``: a UR arm's
    own ``kinematics:`` YAML (a path) or a :class:`ur10fd.sim.calibration.Calibration`, whose six
    joint origins replace the model's (``T(q) = prod_i Origin_i Rz(q_i)``, base to tool0); a file
    of another model or an inconsistent chain is refused in one line.

    ``kinematics_hash``: the calibration's hash, else ``nominal_<hex>`` of the URDF chain's
    numbers; ``calibration``: the :class:`Calibration` or None.
    """

    def __init__(self, urdf: Optional[str | Path] = None, root_link: Optional[str] = None,
                 tip_link: Optional[str] = None, calibration=None):
        self.calibration: Optional[Calibration] = None
        if calibration is None:
            c = _parse_chain(urdf, root_link, tip_link)
        else:
            urdf, self.calibration, text = _calibrated_urdf(urdf, root_link, tip_link, calibration)
            c = _parse_chain(urdf, None, None, text=text)
        self.kinematics_hash: str = self.calibration.hash if self.calibration is not None else _chain_hash(c.joints)
        _exact_pk_chain(c)
        self.urdf_path, self.name, self.root_link, self.tip_link = c.path, c.name, c.root_link, c.tip_link
        self.chain = c.pk_chain
        movable = [j for j in c.joints if j.type in _MOVABLE]
        self.joint_names: list[str] = [j.name for j in movable]
        self.lower_rad, self.upper_rad, self.velocity_rad_s = _limits(movable)
        steps = [(_origin(j), _axis(j) if j.type in _MOVABLE else None) for j in c.joints]
        self._steps = steps  # (origin, axis or None) root to tip, for with_joint_origins_moved
        self._consts64 = fold_chain(steps)  # (dof + 1, 4, 4)

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    def check_q(self, q_rad: torch.Tensor, name: str = "q_rad") -> torch.Tensor:
        if not isinstance(q_rad, torch.Tensor):
            raise ValueError(f"{name} must be a torch.Tensor of shape (N, {self.dof}), got {type(q_rad).__name__}")
        if q_rad.ndim != 2 or q_rad.shape[1] != self.dof:
            raise ValueError(f"{name} must have shape (N, {self.dof}), got {tuple(q_rad.shape)}")
        if q_rad.dtype not in (torch.float32, torch.float64):
            raise ValueError(f"{name} must be float32 or float64, got {q_rad.dtype}")
        # abs().amax() < inf is False for NaN and inf alike, and several times cheaper than isfinite().all()
        if q_rad.numel() and not bool(q_rad.detach().abs().amax() < math.inf):
            raise ValueError(f"{name} contains NaN or infinite angles; all joint angles must be finite")
        return q_rad

    @property
    def folded_transforms(self) -> torch.Tensor:
        """(dof + 1, 4, 4) float64 constants C_i of ``T = C_0 Rz(q_1) C_1 ... Rz(q_n) C_n``: the
        chain's fixed transforms with every revolute axis turned into a local z (a copy)."""
        return self._consts64.clone()

    def fk(self, q_rad: torch.Tensor) -> torch.Tensor:
        """(N, dof) rad -> (N, 4, 4) root-to-tip poses, metres, q's dtype."""
        self.check_q(q_rad)
        program = self.__dict__.get("_fk_program")
        if program is None:  # built once, on first use, from the float64 constants
            program = self._fk_program = FkProgram(self._consts64)
        return program(q_rad)

    def fk_reference(self, q_rad: torch.Tensor) -> torch.Tensor:
        """pytorch-kinematics' own batched FK of the same chain (float64 offsets); (N, 4, 4)."""
        self.check_q(q_rad)
        chain = self.chain if q_rad.dtype == torch.float64 else self._chain_as(q_rad.dtype)
        return chain.forward_kinematics(q_rad).get_matrix()

    def _chain_as(self, dtype: torch.dtype):
        if not hasattr(self, "_chain_cache"):
            self._chain_cache = {}
        if dtype not in self._chain_cache:
            self._chain_cache[dtype] = copy.deepcopy(self.chain).to(dtype=dtype)
        return self._chain_cache[dtype]

    def with_joint_origins_moved(self, moves: dict) -> "Robot":
        """A copy of the arm whose movable joint ``k`` (0-based) has its URDF origin translated by
        ``moves[k] = (dx, dy, dz)`` metres in its parent frame (a real arm unlike its nominal
        model: ``fk``, ``fk_reference`` and ``folded_transforms`` are the moved arm's)."""
        movable = [i for i, (_, axis) in enumerate(self._steps) if axis is not None]
        steps = list(self._steps)
        shifts = {}
        for k, d in moves.items():
            if not 0 <= k < self.dof:
                raise ValueError(f"joint {k + 1} is not a joint of robot {self.name!r} (it has {self.dof})")
            shift = torch.eye(4, dtype=torch.float64)
            shift[:3, 3] = torch.tensor([float(v) for v in d], dtype=torch.float64)
            origin, axis = steps[movable[k]]
            steps[movable[k]] = (shift @ origin, axis)
            shifts[self.joint_names[k]] = shift
        moved = copy.copy(self)
        for cached in ("_fk_program", "_chain_cache"):
            moved.__dict__.pop(cached, None)
        moved._steps, moved._consts64 = steps, fold_chain(steps)
        moved.chain = copy.deepcopy(self.chain)
        offs = moved.chain._static_offsets.clone()
        for idx, fname in moved.chain.idx_to_frame.items():
            jname = moved.chain.find_frame(fname).joint.name
            if idx != 0 and jname in shifts:
                offs[idx] = shifts[jname] @ offs[idx]
        moved.chain._static_offsets = offs
        text = repr(sorted((k, tuple(float(v) for v in d)) for k, d in moves.items()))
        moved.kinematics_hash = f"{self.kinematics_hash}+moved_{hashlib.sha256(text.encode()).hexdigest()[:8]}"
        return moved

    def __repr__(self) -> str:
        cal = "" if self.calibration is None else f", calibration={str(self.calibration.source or self.calibration.hash)!r}"
        return (f"Robot({self.name!r}, dof={self.dof}, {self.root_link!r} -> {self.tip_link!r}, "
                f"urdf={str(self.urdf_path)!r}{cal})")


def joint_label(robot: Optional["Robot"], j: int) -> str:
    """Joint ``j`` (0-based) as a message names it: 1-based, with its URDF name if the robot is known."""
    return f"joint {j + 1} ({robot.joint_names[j]})" if robot is not None else f"joint {j + 1}"


def load_robot(urdf: Optional[str | Path] = None, root_link: Optional[str] = None,
               tip_link: Optional[str] = None, calibration=None) -> Robot:
    """The chain from ``root_link`` to ``tip_link`` of ``urdf`` (a path or a shipped name:
    ``ur10`` (default), ``ur5``, ``ur3``, ``iiwa14``, ``ur3e``, ``ur5e``, ``ur10e``, ``ur16e``,
    ``ur20``, ``ur30``), with a UR arm's own ``calibration`` file if given; see :class:`Robot`."""
    return Robot(urdf, root_link, tip_link, calibration)
