"""The evaluate job: a saved model (or the study's exported network) scored on any scenario, no retraining.

Any checkpoint's task is scored with that task's scores (:meth:`ur10fd.learn.tasks.Task.scores`
on the model's outputs, the targets ``task.targets_from`` the plant's samples). A sequence model
is run over each whole run of a motion (every class, or with ``fault=multi`` every faulty-joint
subset, one plant call each), causally from its first sample, and every sample is scored;
``split=test`` is its training run's held-out motions (or time blocks). ``window=`` (summing a
per-sample classifier's posteriors) is the per-sample ``fault_class`` models' only.

A ``fault_class`` model is scored on its calibrated posteriors (the checkpoint's posterior
calibration, :mod:`ur10fd.learn.posterior_calibration`; applied per sample, before a window sums
them); metrics.json adds their expected calibration error (``metrics.ece``, 15 equal-mass bins of
the top-label confidence: :func:`ur10fd.learn.metrics.reliability`), the same of the network's
uncalibrated posteriors (``ece_uncalibrated``, ``cross_entropy_uncalibrated``), the bins of both
(``reliability``) and the calibration served (``calibration``); ``figures/reliability.png`` and,
with ``tensorboard=true``, every figure as a TensorBoard image in ``tensorboard/evaluate``."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from types import SimpleNamespace
import math
from typing import Optional, Sequence

import torch
from omegaconf import DictConfig, OmegaConf

from ur10fd import __version__, _checks
from ur10fd.config.build import FAULT_KNOBS, build_robot, build_scenario, check_memory, sync_fault_knobs, upgrade_config
from ur10fd.config.components import SCENARIO_GROUPS, build
from ur10fd.config.compose import compose_config
from ur10fd.config.schema import TrainConfig, check_keys, to_plain
from ur10fd.io.checkpoint import resolve_checkpoint
from ur10fd.io import plots
from ur10fd.io.jsonio import write_json
from ur10fd.io.tensorboard import TensorBoardRun
from ur10fd.jobs.training import _per_class_auc
from ur10fd.learn import windows
from ur10fd.learn.data import plant_samples, run_masks, stratified_split
from ur10fd.learn.metrics import reliability, roc_curves
from ur10fd.learn.posterior_calibration import nll
from ur10fd.sim.faults import class_masks
from ur10fd.sim.testsets import make_test_set

#: Scenario keys that are not inside a component group.
SCENARIO_KNOBS = ("freq", "fault_deg", "disturbance", "onset_s", "seed", "commissioning")


def override_keys(overrides: Sequence[str]) -> list:
    """The keys of command-line overrides (``+key=``, ``~key`` and ``key=`` alike), in order."""
    return [o.split("=", 1)[0].lstrip("+~") for o in overrides]


def _scenario_keys(overrides: Sequence[str]) -> set:
    return {k for k in override_keys(overrides) if _is_scenario_key(k)}


def _is_scenario_key(key: str) -> bool:
    head = key.split(".", 1)[0]
    return head in SCENARIO_KNOBS or head in SCENARIO_GROUPS


def scenario_config(eval_cfg: DictConfig, diag, overrides: Sequence[str]) -> DictConfig:
    """The checkpoint's training config (unresolved, so that ``fault_deg=`` still feeds the fault;
    the study's training defaults for its exported network) with the scenario keys and groups of
    ``overrides`` taken from the composed evaluation config."""
    source = None if diag is None else (diag.config_source or diag.config)
    base = OmegaConf.create(upgrade_config(source) if source else
                            OmegaConf.to_container(compose_config("train"), resolve=False))
    ev = OmegaConf.to_container(eval_cfg, resolve=False)
    keys = override_keys(overrides)
    for key in sorted((k for k in keys if _is_scenario_key(k)), key=lambda k: "." in k):  # groups first
        OmegaConf.update(base, key, OmegaConf.select(OmegaConf.create(ev), key), merge=False)
    base.resume = None  # the run it came from may have resumed from a file that has moved since
    base.memory_budget_gb = eval_cfg.memory_budget_gb  # this command's budget, not the training run's
    scen = OmegaConf.merge(OmegaConf.structured(TrainConfig), base)
    sync_fault_knobs(scen, given=tuple(k for k in keys if k in FAULT_KNOBS))
    return scen


def check_servable(diag, scen: DictConfig, robot, features: bool = True) -> None:
    """Refuse a scenario the model cannot serve: other features (``features``: checked), another robot."""
    name = scen.features.name
    if features and name != diag.feature:
        raise ValueError(f"features={name} cannot be served: {diag.source} was trained on features={diag.feature}")
    outputs = diag.task_kind.n_outputs(robot.dof) if hasattr(diag, "task_kind") else robot.dof + 1
    if outputs != len(diag.class_names) or robot.dof != diag.robot_dof:
        raise ValueError(f"robot={scen.robot.urdf} has {robot.dof} joints; {diag.source} diagnoses {diag.robot_dof}")
    trained = build_robot(upgrade_config(diag.config)["robot"] if diag.config else {"urdf": "ur10"})
    if not same_model(trained, robot):
        raise ValueError(f"robot.urdf={scen.robot.urdf} is another robot than the one {diag.source} was trained on "
                         f"({trained.urdf_path})")


def same_model(trained, robot) -> bool:
    """Whether ``robot`` is the arm ``trained`` is, or the same UR model with its own kinematics (a
    calibration file or a commissioning: checked for this model where it was loaded): the same
    joints, and (uncalibrated both) the same poses at a spread of configurations."""
    if trained.joint_names != robot.joint_names:
        return False
    if (trained.calibration is not None or robot.calibration is not None) and trained.name == robot.name:
        return True
    q = torch.rand(16, robot.dof, generator=torch.Generator().manual_seed(0), dtype=torch.float64) * 4 - 2
    return torch.allclose(trained.fk(q), robot.fk(q), atol=1e-6)


def arm_record(robot, commissioning=None) -> dict:
    """metrics.json's / summary.json's ``arm``: the kinematics a run's diagnoser knew (the model's
    nominal, a calibration file's, or a commissioning's) by hash and file."""
    cal = robot.calibration
    return {"robot": robot.name, "kinematics_hash": robot.kinematics_hash,
            "calibration": None if cal is None or cal.source is None else str(cal.source),
            "commissioning": None if commissioning is None else str(commissioning.source)}


def serve_arm(diag, robot) -> None:
    """A model serves ``robot``, the scenario's arm (its calibration or commissioning): the nominal
    poses its features need are that arm's FK, not the nominal one it was trained on."""
    if getattr(diag, "robot_dof", None) == robot.dof and hasattr(type(diag), "robot"):
        diag.robot = robot


def evaluate(cfg: DictConfig, out_dir: Path, overrides: Sequence[str] = ()) -> dict:
    """Score a diagnoser on a scenario: a checkpoint (or the exported network) on its own
    scenario with the scenario keys of ``overrides`` (the command line's) changed, or a baseline
    (``checkpoint=bayes`` / ``ls``) built for that scenario; over the configured motion or every
    motion of ``test_set``, per sample or over causal windows; writes metrics.json and figures."""
    from ur10fd.io.checkpoint import load_diagnoser

    validate_eval(cfg)
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.set_flush_denormal(True)
    baseline = is_baseline(cfg.checkpoint)
    diag = None if baseline else load_diagnoser(cfg.checkpoint, cfg.which)
    if cfg.which == "last" and (baseline or diag.kind != "checkpoint"):
        raise ValueError(f"which=last needs a ur10fd last.pt checkpoint: {cfg.checkpoint} has one set of weights")
    typed = set(override_keys(overrides))
    changed = sorted(_scenario_keys(overrides))
    if cfg.split == "test":
        if changed:
            raise ValueError(f"split=test is the training run's own test split; with {', '.join(changed)} changed it is "
                             "another scenario, not held-out data: use split=all")
        if cfg.test_set is not None or cfg.window != 1:
            raise ValueError("split=test is a random subset of the training run's samples: test_set= and window= need "
                             "split=all")
        if baseline or diag.config is None:
            raise ValueError("split=test needs a ur10fd checkpoint (this diagnoser has no recorded split); use split=all")
    if cfg.test_set is None and typed & {"test_motions", "test_seed"}:
        raise ValueError(f"{sorted(typed & {'test_motions', 'test_seed'})[0]}= is not allowed without test_set=: "
                         "it picks the motions of a named test set")
    if cfg.test_set is not None and any(k.split(".")[0] == "trajectory" for k in typed):
        raise ValueError(f"trajectory= is not allowed with test_set={cfg.test_set}: the test set brings its own "
                         "motions (drop trajectory.*, or drop test_set= to score that trajectory)")
    plain = baseline or diag.returns_posteriors  # a per-sample classifier's posteriors (the study's)
    options = {k: v for k, v in to_plain(cfg.baseline).items() if v is not None}
    if options and not baseline:
        raise ValueError(f"baseline.{sorted(options)[0]} is not allowed: baseline.* are the options of "
                         f"checkpoint=bayes / ls, not of {cfg.checkpoint}")
    if not plain and cfg.window != 1:
        raise ValueError(f"window={cfg.window} is not allowed for {diag.source}: {_what(diag)}; window= sums a "
                         "per-sample fault_class model's posteriors over time (drop window=)")
    scen = scenario_config(cfg, diag, overrides)
    check_keys(scen)
    sc = build_scenario(scen, own_motion=cfg.test_set is None)  # a test set's motions are checked one by one below
    robot = sc.robot
    if baseline:
        diag = build_baseline(cfg.checkpoint, scen, robot, cfg.window, {k: v for k, v in options.items() if k != "task"})
    else:
        check_servable(diag, scen, robot)
        serve_arm(diag, robot)
        if diag.sequence and float(scen.freq) != diag.sample_hz:
            diag.check_rate(torch.arange(3, dtype=torch.float64) / float(scen.freq))  # one line, before any work
    motions = [sc.trajectory] if cfg.test_set is None else make_test_set(cfg.test_set, robot, cfg.test_motions,
                                                                        cfg.test_seed)
    for m in motions:
        check_memory(scen, dataclasses.replace(sc, trajectory=m), sc.robot.dof + 1, "the evaluation data set")
        if cfg.test_set is not None and scen.onset_s >= m.duration_s:
            raise ValueError(f"onset_s={scen.onset_s:g} is not allowed: a motion of test_set={cfg.test_set} lasts "
                             f"{m.duration_s:g} s; the fault would never act")
    if baseline and "task" in options:
        from ur10fd.learn.tasks import TASKS

        task = TASKS.build(_checks.one_of("baseline.task", options.pop("task"), tuple(TASKS.names())))
    else:
        task = build("task", scen.task)
    n_motions = len(motions)
    rows, raw = None, None  # raw: a classifier's uncalibrated outputs beside the calibrated ``logits``
    if cfg.split == "test" and not plain and diag.sequence:
        logits, Y, n_motions = _sequence_test_split(diag, scen, sc, task)
    elif cfg.split == "test" and not plain:
        # the training run's data set (ur10fd.learn.data.plant_dataset: every subset for fault=multi) and its test split
        s, y = plant_samples(sc.plant(), sc.trajectory, sc.sample_hz, seed=int(scen.seed))
        _, _, idx = stratified_split(y, scen.data.train_fraction, scen.data.val_fraction, seed=scen.seed)
        logits = diag.outputs(s.q_cmd_rad[idx], s.pose[idx], s.t_s[idx])
        Y = task.targets_from(SimpleNamespace(mask=s.mask[idx], offset_deg=s.offset_deg[idx]))
    elif cfg.split == "test":
        # the training run's data set (ur10fd.learn.data.plant_dataset) and its test split
        s = sc.plant().along(sc.trajectory, sc.sample_hz, class_masks(robot.dof),
                             torch.Generator().manual_seed(int(scen.seed)))
        y = torch.arange(robot.dof + 1).repeat_interleave(len(s) // (robot.dof + 1))
        _, _, idx = stratified_split(y, scen.data.train_fraction, scen.data.val_fraction, seed=scen.seed)
        logits, raw = class_log_posteriors(diag, s.q_cmd_rad[idx], s.pose[idx], s.t_s[idx])
        Y = task.targets(s.mask[idx])
    else:
        uncalibrated = []
        logits, Y, Q, rows = score_motions(diag, sc.plant(), motions, sc.sample_hz, cfg.window, int(scen.seed), task,
                                           native_window=baseline, uncalibrated=uncalibrated)
        raw = torch.cat(uncalibrated) if uncalibrated else None
    if raw is None and not plain and task.name == "fault_class":  # a model's raw outputs: calibrated here
        raw, logits = logits, diag.calibrated(logits)
    if logits.shape[0] == 0:
        raise ValueError(f"window={cfg.window} is not allowed here: it is longer than every run "
                         f"(at freq={scen.freq:g} Hz), so no sample has a full window")
    check_finite_logits(logits, diag.source)
    m = task.scores(logits, Y)
    calibration = calibration_scores(diag, task, logits, logits if raw is None else raw, Y, m)
    timing = by_time(task, logits, Y, rows, float(scen.onset_s)) if rows is not None else None
    change = None
    if cfg.decision.name == "cusum":
        if task.name != "fault_class" or Y.ndim != 1 or rows is None:
            raise ValueError(f"decision=cusum is not allowed with checkpoint={cfg.checkpoint}: its task={task.name} "
                             "gives no class posteriors per sample along runs")
        from ur10fd.jobs.alarms import cusum_scores

        change = cusum_scores(diag, sc, cfg.decision, logits, Y, rows, logits.shape[1])
    names = task.output_names(robot.dof)
    classifier = task.name == "fault_class"
    result = {
        "status": "completed",
        "checkpoint": diag.source,
        "checkpoint_kind": diag.kind,
        "arm": arm_record(robot, sc.commissioning),
        "task": task.name,
        "sequence": bool(getattr(diag, "sequence", False)),
        "split": cfg.split,
        "test_set": cfg.test_set,
        "n_motions": n_motions,
        "window": cfg.window,
        "scenario": {"freq": scen.freq, "fault_deg": scen.fault_deg,
                     "amplitude_deg": scen.disturbance.amplitude_deg, "disturbance_hz": scen.disturbance.freq_hz,
                     "onset_s": scen.onset_s, "robot": to_plain(scen.robot), "trajectory": to_plain(scen.trajectory),
                     "fault": to_plain(scen.fault), "measurement": to_plain(scen.measurement),
                     "features": sc.features.name, "fault_text": sc.fault.describe(),
                     "measurement_text": sc.measurement.describe()},
        "metrics": m,
        **task.named_scores(m, robot.dof),
        "class_names": names,
        **calibration,
        **({} if cfg.split == "test" or Y.ndim != 1 or not classifier
           else {"by_conditioning": by_conditioning(robot, Q, logits, Y)}),
        **({} if timing is None else {"by_time": timing}),
        **({} if change is None else {"change": change}),
        "trained_on": None if getattr(diag, "config", None) is None else {k: diag.config.get(k) for k in
                                                        ("freq", "fault_deg", "disturbance", "seed", "tag")},
        "config": to_plain(cfg),
        "output_dir": str(out_dir),
        "ur10fd_version": __version__,
    }
    if (cfg.figures or cfg.tensorboard) and classifier:  # the confusion matrix and ROC curves are a classifier's
        fpr, tpr = roc_curves(logits, Y)
        figs = {"confusion_matrix": plots.confusion_figure(m["confusion_matrix"], names, "Confusion matrix"),
                "roc": plots.roc_figure(fpr, tpr, names, _per_class_auc(fpr, tpr))}
        if "reliability" in calibration:
            rel = calibration["reliability"]
            figs["reliability"] = plots.reliability_figure({"calibrated": rel["calibrated"],
                                                            "uncalibrated": rel["uncalibrated"]})
        tb = TensorBoardRun(out_dir / "tensorboard", enabled=cfg.tensorboard, name="evaluate")
        for tag, fig in figs.items():
            tb.figure(f"figures/{tag}", fig)
            if cfg.figures:
                plots.save(fig, out_dir / "figures" / f"{tag}.png")
            else:
                plots.plt.close(fig)
        tb.close()
    result["wall_time_s"] = time.perf_counter() - t0
    write_json(out_dir / "metrics.json", result)
    return result


def class_log_posteriors(diag, q_cmd_rad, pose, t_s) -> tuple[torch.Tensor, torch.Tensor]:
    """(calibrated, uncalibrated) per-sample log-posteriors (N, C) float64 of a per-sample
    classifier, floored at :data:`ur10fd.learn.windows.LOG_FLOOR`: a checkpoint's calibration
    applied to its raw outputs (the calibrated ones are :meth:`Diagnoser.diagnose`'s); a
    baseline's or an uncalibrated model's posteriors, the same tensor twice."""
    cal = getattr(diag, "calibration", None)
    if cal is None or cal.is_identity:
        lp = windows.log_posteriors(diag.diagnose(q_cmd_rad, pose, t_s))
        return lp, lp
    out = diag.outputs(q_cmd_rad, pose, t_s)
    return windows.log_posteriors(cal.posteriors(out)), windows.log_posteriors(torch.softmax(out, dim=-1))


def calibration_scores(diag, task, logits: torch.Tensor, raw: torch.Tensor, Y: torch.Tensor, m: dict) -> dict:
    """A classifier's calibration scores: ``m`` gets ``ece`` (of the scored, calibrated
    posteriors), ``ece_uncalibrated`` and ``cross_entropy_uncalibrated`` (of ``raw``, the
    network's own); returns metrics.json's ``calibration`` (the one served: kind, temperature,
    status) and ``reliability`` (both bin sets). Another task: ``{}``."""
    if task.name != "fault_class" or Y.ndim != 1 or logits.shape[0] == 0:
        return {}
    rel = reliability(torch.softmax(logits.to(torch.float64), dim=-1), Y)
    unc = reliability(torch.softmax(raw.to(torch.float64), dim=-1), Y)
    m["ece"], m["ece_uncalibrated"] = rel["ece"], unc["ece"]
    m["cross_entropy_uncalibrated"] = nll(raw, Y)
    cal = getattr(diag, "calibration", None)
    served = cal.summary() if cal is not None else {"kind": "none", "status": f"{diag.source}: a model-based baseline"}
    return {"calibration": served,
            "reliability": {"binning": rel["binning"], "n_bins": rel["n_bins"], "calibrated": rel, "uncalibrated": unc}}


def _what(diag) -> str:
    return (f"a sequence model ({diag.config['model']['name']})" if diag.sequence
            else f"a task={diag.task_name} model")


def _sequence_test_split(diag, scen: DictConfig, sc, task) -> tuple[torch.Tensor, torch.Tensor, int]:
    """A sequence checkpoint's own held-out test motions (rebuilt from its training config:
    :func:`ur10fd.jobs.training.sequence_motions`), each run whole: (outputs, targets, motions)."""
    from ur10fd.jobs.training import sequence_motions

    ms, (_, _, te) = sequence_motions(scen, sc)
    targets = ms.targets(task)
    outs = [diag.logits(ms.X[m]).to(torch.float64) for m in te.tolist()]
    return torch.cat(outs), torch.cat([targets[m] for m in te.tolist()]), int(len(torch.unique(ms.group[te])))


def score_motions(diag, plant, motions, sample_hz: float, window: int, seed: int, task,
                  native_window: bool = False, uncalibrated: Optional[list] = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Every class over every motion through the plant, one plant call and one diagnosis per
    (motion, class) run (a fault drawn ``per: motion`` holds for the run; a window never spans two): (log-posteriors (M, C) of the rows with a full window,
    targets (M,)). The plant's randomness is seeded by ``seed`` and the motion's index.
    ``native_window``: the diagnoser windows itself (a baseline built with ``window``); otherwise
    its per-sample log-posteriors are summed over the window (:mod:`ur10fd.learn.windows`).

    A model that is no per-sample classifier (a sequence model, another task): its raw outputs
    over each whole run (a sequence model causally from the run's first sample) and the task's
    targets (``targets_from`` the samples: masks and offsets), every sample; with a multi-joint
    fault kind the runs are every faulty-joint subset it can draw (:func:`ur10fd.learn.data.run_masks`).

    A per-sample classifier's log-posteriors are its calibrated ones (:func:`class_log_posteriors`);
    ``uncalibrated`` (a list): the uncalibrated ones of the same rows are appended to it, run by run.
    A model's raw outputs are returned as they are (the caller calibrates them)."""
    if not diag.returns_posteriors or (native_window and (task.name != "fault_class"
                                                          or run_masks(plant).shape[0] != plant.dof + 1)):
        return _score_outputs(diag, plant, motions, sample_hz, seed, task, window, answers=native_window)
    masks = class_masks(plant.dof)
    out, targets, q_kept, rows = [], [], [], _Rows()
    for i, motion in enumerate(motions):
        g = torch.Generator().manual_seed(seed * 1_000_003 + i)
        for c in range(masks.shape[0]):  # one plant call per run: a fault drawn per motion holds for the run
            s = plant.along(motion, sample_hz, masks[c:c + 1], g)
            logp, logp_raw = class_log_posteriors(diag, s.q_cmd_rad, s.pose, s.t_s)
            same = logp_raw is logp  # uncalibrated: one tensor
            if not native_window:
                logp = windows.causal_window(logp, window)
                logp_raw = logp if same else windows.causal_window(logp_raw, window)
            keep = windows.full_windows(len(s), window)
            out.append(logp[keep])
            if uncalibrated is not None:
                uncalibrated.append(logp_raw[keep])
            targets.append(task.targets(s.mask[keep]))
            q_kept.append(s.q_cmd_rad[keep])
            rows.add(s.t_s, keep)
    return torch.cat(out), torch.cat(targets), torch.cat(q_kept), rows.done()


def _score_outputs(diag, plant, motions, sample_hz: float, seed: int, task, window: int = 1, answers: bool = False):
    """Every run's outputs in the task's form: a model's raw outputs over the whole run, or
    (``answers``: a baseline) its named ``results`` encoded for the task
    (:meth:`ur10fd.learn.tasks.Task.encode`), scored where its window is full."""
    masks = run_masks(plant)
    out, targets, q_kept, rows = [], [], [], _Rows()
    for i, motion in enumerate(motions):
        g = torch.Generator().manual_seed(seed * 1_000_003 + i)
        for c in range(masks.shape[0]):
            s = plant.along(motion, sample_hz, masks[c:c + 1], g)
            keep = windows.full_windows(len(s), window)
            if answers:
                out.append(task.encode(diag.results(s.q_cmd_rad, s.pose, s.t_s))[keep])
            else:
                out.append(diag.outputs(s.q_cmd_rad, s.pose, s.t_s)[keep])
            targets.append(task.targets_from(s)[keep])
            q_kept.append(s.q_cmd_rad[keep])
            rows.add(s.t_s, keep)
    return torch.cat(out), torch.cat(targets), torch.cat(q_kept), rows.done()


class _Rows:
    """Where each scored row sits: its run, its sample count since the run's first sample
    (1-based: the k-th sample has seen k samples) and its time."""

    def __init__(self):
        self.run, self.k, self.t_s = [], [], []

    def add(self, t_s: torch.Tensor, keep: torch.Tensor) -> None:
        """One run's samples ``t_s`` and the (bool) rows of it that are scored."""
        self.run.append(torch.full((int(keep.sum()),), len(self.run), dtype=torch.int64))
        self.k.append((torch.arange(len(t_s)) + 1)[keep])
        self.t_s.append(t_s.to(torch.float64)[keep])

    def done(self) -> SimpleNamespace:
        cat = (lambda x: torch.cat(x) if x else torch.zeros(0))
        return SimpleNamespace(run=cat(self.run), k=cat(self.k), t_s=cat(self.t_s))


#: The sample counts k at which ``by_time`` reports the accuracy (the rows that have seen exactly k samples).
SAMPLE_COUNTS = (1, 2, 3, 5, 10, 20, 50, 100, 200)
#: ``by_time``'s accuracy over every row that has seen at least this many samples.
FROM_K = 10


def by_time(task, logits: torch.Tensor, Y: torch.Tensor, rows, onset_s: float) -> Optional[dict]:
    """A classifier's accuracy by how much of its run a decision has seen, and its detection
    delays after a fault's onset (metrics.json's ``by_time``; None for the other tasks):

    - ``accuracy_at``: {str(k): accuracy of the rows that have seen exactly k samples of their run}
      for the k of :data:`SAMPLE_COUNTS` that have rows; ``accuracy_from_k``: over the rows with
      k >= :data:`FROM_K`;
    - with ``onset_s`` > 0 (the faulty runs are healthy before it): ``detection``, over the
      faulty runs, the delay (s) from the run's first faulty sample to its first decision naming
      the faulty joint (``first``) and to the decision that stays right to the run's end
      (``settled``): median, 90th percentile and the runs never detected; and the false alarms, the
      share of the healthy samples before an onset decided faulty."""
    if task.name != "fault_class" or Y.ndim != 1 or logits.shape[0] == 0:
        return None
    right = logits.argmax(-1) == Y
    out = {"accuracy_at": {str(k): float(right[rows.k == k].double().mean()) for k in SAMPLE_COUNTS
                           if bool((rows.k == k).any())},
           "n_at": {str(k): int((rows.k == k).sum()) for k in SAMPLE_COUNTS if bool((rows.k == k).any())},
           "from_k": FROM_K,
           "accuracy_from_k": float(right[rows.k >= FROM_K].double().mean()) if bool((rows.k >= FROM_K).any())
           else float("nan")}
    if onset_s > 0:
        out["detection"] = detection_delays(logits.argmax(-1), Y, rows)
    return out


def detection_delays(pred: torch.Tensor, Y: torch.Tensor, rows) -> dict:
    """See :func:`by_time`: per faulty run (one whose labels turn non-zero), the delays (s) to the
    first right decision and to the settled one; false alarms before the onsets."""
    first, settled, missed, n_runs = [], [], 0, 0
    healthy_before, alarms = 0, 0
    for r in torch.unique(rows.run).tolist():
        idx = torch.nonzero(rows.run == r).flatten()
        y, p, t = Y[idx], pred[idx], rows.t_s[idx]
        faulty = torch.nonzero(y != 0).flatten()
        before = y == 0 if len(faulty) == 0 else torch.arange(len(y)) < int(faulty[0])
        healthy_before += int(before.sum()) if len(faulty) else 0
        alarms += int((p[before] != 0).sum()) if len(faulty) else 0
        if len(faulty) == 0:
            continue
        n_runs += 1
        on = int(faulty[0])
        ok = (p == y) & (torch.arange(len(y)) >= on)
        hits = torch.nonzero(ok).flatten()
        if len(hits) == 0:
            missed += 1
            continue
        first.append(float(t[int(hits[0])] - t[on]))
        wrong = torch.nonzero(~ok[on:]).flatten()
        settled.append(float(t[on + int(wrong[-1]) + 1] - t[on]) if len(wrong) and on + int(wrong[-1]) + 1 < len(y)
                       else (0.0 if len(wrong) == 0 else math.inf))

    def stats(x):
        if not x:
            return {"median_s": float("nan"), "p90_s": float("nan")}
        v = torch.tensor(x, dtype=torch.float64)
        return {"median_s": float(v.quantile(0.5)), "p90_s": float(v.quantile(0.9))}

    return {"n_faulty_runs": n_runs, "missed": missed, "first": stats(first),
            "settled": stats([x for x in settled if math.isfinite(x)]),
            "never_settled": sum(1 for x in settled if not math.isfinite(x)),
            "false_alarm_rate": alarms / healthy_before if healthy_before else float("nan"),
            "n_healthy_before_onset": healthy_before}


def by_conditioning(robot, q_cmd_rad: torch.Tensor, logits: torch.Tensor, y: torch.Tensor, bins: int = 5) -> dict:
    """Accuracy by how well-conditioned the arm is: quantile bins of the smallest singular value
    of the commanded configuration's 6 x dof pose Jacobian (mm/deg and deg/deg,
    :func:`ur10fd.sim.jacobian.pose_jacobian`); small values are near a singularity."""
    from ur10fd.sim.jacobian import pose_jacobian

    sv = torch.cat([torch.linalg.svdvals(pose_jacobian(robot, q))[:, -1] for q in q_cmd_rad.split(65536)])
    edges = torch.quantile(sv, torch.linspace(0, 1, bins + 1, dtype=torch.float64)) if len(sv) else torch.zeros(bins + 1)
    which = (torch.bucketize(sv, edges[1:-1], right=True)).clamp(0, bins - 1)
    right = logits.argmax(-1) == y
    acc = [float(right[which == b].double().mean()) if bool((which == b).any()) else float("nan") for b in range(bins)]
    return {"edges": edges.tolist(), "accuracy": acc, "n": [int((which == b).sum()) for b in range(bins)]}


def is_baseline(name) -> bool:
    from ur10fd.learn.baselines import BASELINES

    return isinstance(name, str) and name in BASELINES


def build_baseline(name: str, scen: DictConfig, robot, window: int, options=None):
    """A model-based baseline for the scenario: it knows the arm, the noise and (``bayes``) the
    fault size the scenario simulates; a scenario it cannot know exactly is refused in one line."""
    from ur10fd.learn.baselines import make_baseline

    noise = measurement_noise(scen.measurement)
    if window > 1 and scen.fault.get("name") == "range" and scen.fault.get("per") == "sample":
        raise ValueError(f"checkpoint={name} window={window} with fault.per=sample is not allowed: the fault's sign is "
                         "drawn per sample, a baseline's window assumes one fault over it; give fault.per=motion")
    params = {"position_mm": noise[0], "orientation_deg": noise[1], "window": window}
    options = dict(options or {})
    for key in options:
        if key in params or key == "fault_deg":
            raise ValueError(f"baseline.{key} is not allowed: the scenario sets it (measurement.*, window=, the fault's size)")
    if name == "bayes":
        params["fault_deg"] = known_fault_size(scen.fault)
    else:  # ls: its no-fault threshold is half the fault size where that is known
        try:
            params["fault_deg"] = known_fault_size(scen.fault)
        except ValueError:
            pass
    return make_baseline(name, robot, **params, **options)


def measurement_noise(node) -> tuple[float, float]:
    """(position_mm, orientation_deg) sigmas of a measurement node whose noise is known exactly."""
    kind = node.get("name")
    if kind == "exact":
        return 0.0, 0.0
    if kind not in ("noisy", "real_arm"):
        raise ValueError(f"measurement={kind}: the baselines know only measurement=exact, noisy or real_arm")
    sp, sr = node.get("position_mm", 0.0), node.get("orientation_deg", 0.0)
    for key, v in (("position_mm", sp), ("orientation_deg", sr)):
        if not isinstance(v, (int, float)):
            raise ValueError(f"measurement.{key}={v} is a range: a baseline needs one known noise level (a number)")
    extras = [k for k in ("quantisation_deg",) if float(node.get(k, 0.0) or 0.0) != 0.0]
    extras += [k for k in ("bias_mm", "bias_deg") if any(float(b) != 0.0 for b in (node.get(k) or ()))]
    extras += [k for k in ("true_origin_mm",) if node.get(k)]
    if extras:
        raise ValueError(f"measurement.{extras[0]} is set: the baselines model Gaussian pose noise only "
                         "(position_mm, orientation_deg); set it to 0 for a baseline")
    return float(sp), float(sr)


def known_fault_size(node) -> float:
    """The one fault size a ``bayes`` baseline is told: ``offset`` without disturbance, or
    ``range`` with ``size_deg=[s, s]``."""
    kind = node.get("name")
    if kind == "offset":
        if float(node.get("amplitude_deg", 0.0)) != 0.0:
            raise ValueError("checkpoint=bayes knows one constant fault size: the fault has a disturbance "
                             "(disturbance.amplitude_deg > 0); the Bayes bound is for constant offsets")
        return abs(float(node.offset_deg))
    if kind == "range":
        lo, hi = (float(v) for v in node.size_deg)
        amp = [float(v) for v in (node.get("amplitude_deg") or [0.0, 0.0])]
        if lo != hi or max(amp) != 0.0:
            raise ValueError(f"checkpoint=bayes knows one constant fault size: give fault.size_deg=[s, s] without "
                             f"disturbance, got size_deg={[lo, hi]}")
        return lo
    if kind == "multi":
        lo, hi = (float(v) for v in node.size_deg)
        if lo != hi:
            raise ValueError(f"checkpoint=bayes knows one constant fault size: give fault.size_deg=[s, s], got "
                             f"size_deg={[lo, hi]}")
        return lo
    raise ValueError(f"checkpoint=bayes knows constant offsets only (fault=offset, range or multi), got fault={kind}")


def check_finite_logits(logits: torch.Tensor, source: str) -> None:
    """Refuse to score non-finite outputs (a model or an input that overflows): one line naming
    how many samples and the first few, instead of metrics over NaN."""
    bad = torch.nonzero(~torch.isfinite(logits).all(dim=-1)).flatten()
    if bad.numel():
        first = ", ".join(str(int(i)) for i in bad[:5]) + (", ..." if bad.numel() > 5 else "")
        raise ValueError(f"{source}: the model's logits are not finite on {bad.numel()} of {logits.shape[0]} samples "
                         f"(sample {first}); refusing to report metrics over them")


def validate_eval(cfg: DictConfig) -> None:
    """The evaluation keys' checks (the scenario is checked whole once the checkpoint's is known)."""
    if OmegaConf.is_missing(cfg, "checkpoint") or not cfg.checkpoint:
        raise ValueError("checkpoint is required: checkpoint=NAME or PATH (a shipped model, bayes, ls, a ur10fd .pt "
                         "checkpoint or an exported .json)")
    if not is_baseline(cfg.checkpoint):
        resolve_checkpoint(cfg.checkpoint)
    windows.check_window(cfg.window)
    from ur10fd.config.monitor import check_alarm_decision

    check_alarm_decision(cfg.decision)
    if cfg.decision.name == "cusum" and (cfg.window != 1 or cfg.split != "all"):
        what = f"window={cfg.window}" if cfg.window != 1 else f"split={cfg.split}"
        raise ValueError(f"decision=cusum with {what} is not allowed: the CUSUM sums per-sample evidence along whole "
                         "runs (window=1, split=all)")
    if cfg.test_set is not None:
        from ur10fd.sim.testsets import TEST_SETS

        if cfg.test_set not in TEST_SETS:
            raise ValueError(f"test_set={cfg.test_set!r} is not allowed: must be null (the scenario's trajectory) or one "
                             f"of {', '.join(TEST_SETS.names())}")
        if isinstance(cfg.test_motions, bool) or not 1 <= cfg.test_motions <= 1000:
            raise ValueError(f"test_motions must be an integer in 1..1000, got {cfg.test_motions!r}")
        if not 0 <= cfg.test_seed <= 9999:
            raise ValueError(f"test_seed must be an integer in 0..9999, got {cfg.test_seed!r}")
    check_keys(cfg)
