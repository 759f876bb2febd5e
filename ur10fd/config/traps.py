"""Chance-level traps: training configurations whose features cannot tell the classes apart
across the motions they train (or are scored) on, found from the config before any work.

A pose-only feature kind (``pose_rpy``, the default, ``pose_quat``, ``pose_rotvec``: the measured
pose and nothing else) sees a fault only as a pose the fault-free arm would not take at that
point of the motion. On the study's short path the classifier learns the path's pose per class;
along a long random motion, a recorded one or across new motions it cannot: a 0.5 deg joint
offset moves the pose by millimetres, the motion by tens of centimetres, and a faulty arm's pose
is a healthy arm's pose elsewhere. Measured: the iiwa14 on ``trajectory=random`` with
``pose_rpy`` trains to 12.85 % (chance 12.5 %), with ``features=residual`` to 99.82 % (issue 21);
the UR10 on ``trajectory=random freq=50`` (300 epochs) with ``pose_rpy`` to 14.57 % (chance
14.29 %), with ``features=residual`` to 100.00 %. The traps: a pose-only kind with
``trajectory=random`` (one long motion, or a sequence model's motions split by motion:
validation and test on motions never trained on), ``trajectory=file`` (a recorded motion) or
``data.fresh_motions``. A residual kind compares the measured pose with the FK of the commanded
joints, which does not depend on the motion.

:func:`chance_traps` names each trap in one line; :func:`warn_chance_traps` logs them (the
training job calls it before training and again at the end, where the lines go to
``metrics.json`` as ``warnings``).
"""

from __future__ import annotations

import logging
from typing import Optional

from omegaconf import DictConfig

#: What to train instead: the residual kinds compare the pose with the FK of the commanded joints.
FIX = "features=residual (the measured pose against the FK of the commanded joints)"


def pose_only(features) -> bool:
    """Whether a feature kind sees the measured pose alone (no commanded joints, no nominal pose)."""
    return not (features.needs_nominal or features.needs_q_cmd)


def _motions(cfg: DictConfig, sc) -> Optional[str]:
    """Where the motions trained on (or scored on) are many or arbitrary, as the warning says it
    ("along a trajectory=random motion", ...), or None (one configured path, learnt by heart)."""
    from ur10fd.config.build import is_sequence_model

    traj = cfg.trajectory.name
    if bool(cfg.data.get("fresh_motions", False)):
        return f"across the new trajectory={traj} motions of data.fresh_motions=true"
    if hasattr(sc.trajectory, "resample") and is_sequence_model(cfg.model.name):  # split by motion
        return f"across trajectory={traj} motions (model={cfg.model.name} is validated and tested on motions it never saw)"
    if traj == "file":
        return "along a recorded motion (trajectory=file)"
    if hasattr(sc.trajectory, "resample"):  # one long random motion
        return f"along a trajectory={traj} motion"
    return None


#: A joint's column of the pose Jacobian (mm/deg and deg/deg) smaller than this at every sample
#: of the motion, or two joints' columns closer than this, is a joint the pose cannot show (or two
#: it cannot tell apart): a 1 deg fault would move the tool by less than a nanometre.
INVISIBLE_PER_DEG = 1e-6
#: The kinematics check looks at this many samples of the motion, evenly spread.
KINEMATICS_SAMPLES = 64


def hidden_joints(sc) -> list[str]:
    """One line per joint the tool pose cannot show along the scenario's motion (its column of the
    pose Jacobian zero at every sample) and per pair of joints it cannot tell apart (their columns
    equal at every sample: their axes coincide all along the motion, e.g. an iiwa14 held straight),
    whatever the features: no diagnoser can name such a fault."""
    import torch

    from ur10fd.sim.jacobian import pose_jacobian

    t, q = sc.trajectory.sample(min(float(sc.sample_hz), 1000.0))
    idx = torch.linspace(0, q.shape[0] - 1, min(q.shape[0], KINEMATICS_SAMPLES)).round().long().unique()
    J = pose_jacobian(sc.robot, q[idx].to(torch.float64))  # (n, 6, dof)
    names = sc.robot.joint_names
    lines = []
    size = torch.linalg.vector_norm(J, dim=1).amax(0)  # (dof,)
    for j in torch.nonzero(size < INVISIBLE_PER_DEG).flatten().tolist():
        lines.append(f"joint {j + 1} ({names[j]}) does not move the tool anywhere on this motion: its fault cannot be "
                     "seen and its class trains to chance; use a motion that moves the joints it carries "
                     "(trajectory=random)")
    dof = J.shape[2]
    for j in range(dof):
        for k in range(j + 1, dof):
            if size[j] >= INVISIBLE_PER_DEG and float(torch.linalg.vector_norm(J[:, :, j] - J[:, :, k], dim=1).max()) \
                    < INVISIBLE_PER_DEG:
                lines.append(f"joints {j + 1} and {k + 1} ({names[j]}, {names[k]}) move the tool alike all along this "
                             "motion (their axes coincide): no feature can tell their faults apart, so their two "
                             "classes are at best a coin toss; use a motion that bends the joints between them "
                             "(trajectory=random)")
    return lines


def chance_traps(cfg: DictConfig, sc) -> list[str]:
    """One line per chance-level trap of a training config and its scenario (empty: none): joints
    the pose cannot show on the motion (:func:`hidden_joints`), and pose-only features on motions
    they cannot generalise across."""
    hidden = hidden_joints(sc)
    where = _motions(cfg, sc)
    if where is None or not pose_only(sc.features):
        return hidden
    if cfg.task.name == "fault_class":
        n = sc.robot.dof + 1
        level = f"chance level ({n} classes: {100 / n:.1f} %)"
    else:
        level = f"chance level (task={cfg.task.name})"
    return hidden + [f"features={sc.features.name} is the pose alone, which cannot tell the fault classes apart "
                     f"{where}: a joint fault moves the pose far less than the motion does, so this trains to about "
                     f"{level}; use {FIX}"]


def warn_chance_traps(cfg: DictConfig, sc, log: logging.Logger, again: bool = False) -> list[str]:
    """Log each of :func:`chance_traps` as one warning line (``again``: the end-of-run repeat)
    and return them (``metrics.json``'s ``warnings``)."""
    lines = chance_traps(cfg, sc)
    for line in lines:
        log.warning("%s%s", "trained into a chance-level trap: " if again else "chance-level trap: ", line)
    return lines
