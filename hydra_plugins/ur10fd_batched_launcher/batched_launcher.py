"""``hydra/launcher=batched``: the jobs of a ``python -m ur10fd.train -m ...`` sweep that can share a
computation (one model shape, data shape and optimiser kind: :func:`ur10fd.jobs.batched_training.why_not`)
train as one batched group in one process; the others run one by one, as Hydra's basic launcher
runs them. Every job's folder, outputs, ``error.json``, the sweep summary and the exit status are
those of the basic launcher. Any other app's sweep runs as the basic launcher runs it.

Options (``hydra.launcher.<key>=``): ``n_jobs`` (worker processes for the groups, joblib's loky
backend; 1 runs everything in this process), ``max_group`` (the most jobs in one group: the
memory bound), ``compile`` (the step as one ``torch.compile`` graph), ``fast_tanh``
(``tanh`` as ``2 sigmoid(2z) - 1``: faster, a few ulps off ``torch.tanh``).

A sweep is one unit of work (``n_jobs`` > 1 too): its worker processes die with it, ``kill -9``
included, and hold its folder with it (a rerun into the folder is refused while any of them
lives); SIGTERM / SIGINT reach every worker, each job stops as a job alone stops (an epoch
boundary, ``last.pt``, ``error.json``, one line with its resume hint), a task not begun is not
begun, and the sweep exits with status 143 / 130 (:mod:`ur10fd.jobs.batched_training`). The
sweep folder keeps no lock once the sweep ends, however it ends.
"""

# (no `from __future__ import annotations`: Hydra's plugin scan loads this module outside
# sys.modules, where dataclasses cannot resolve string annotations)
import logging
import os
import signal
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from hydra.core.config_store import ConfigStore
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, configure_log, filter_overrides, setup_globals
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf, open_dict

log = logging.getLogger(__name__)


@dataclass
class BatchedLauncherConf:
    _target_: str = "hydra_plugins.ur10fd_batched_launcher.batched_launcher.BatchedLauncher"
    n_jobs: int = 1
    max_group: int = 64
    compile: bool = False
    fast_tanh: bool = False


ConfigStore.instance().store(group="hydra/launcher", name="batched", node=BatchedLauncherConf,
                             provider="ur10fd")


def _check(n_jobs: int, max_group: int) -> None:
    if not isinstance(n_jobs, int) or n_jobs < 1:
        raise ValueError(f"hydra.launcher.n_jobs={n_jobs!r} is not allowed: an integer >= 1")
    if not isinstance(max_group, int) or max_group < 1:
        raise ValueError(f"hydra.launcher.max_group={max_group!r} is not allowed: an integer >= 1")


def _execute(indices: Sequence[int], configs: Sequence[DictConfig], hydra_context: HydraContext,
             task_function: TaskFunction, options: Dict[str, Any], singleton_state: Optional[Dict] = None) -> Any:
    """One task in a worker process: its jobs' ``JobReturn``s, or ``Stopped`` (a signal)."""
    setup_globals()
    if singleton_state is not None:  # a worker process: Hydra's singletons as in the parent
        Singleton.set_state(singleton_state)
    from ur10fd.jobs.batched_training import run_in_worker

    return run_in_worker(indices, configs, hydra_context, task_function, options)


class DerivedCompositions:
    """``load_sweep_config`` of one config loader, each job's config derived from one composition:
    Hydra's own ``load_sweep_config`` runs for every job (its overrides parsed and checked, the
    config-value overrides applied, ``hydra.overrides``, ``hydra.runtime``, ``hydra.job`` filled
    in), but the two costly steps, the defaults list and the merge of its config files (about
    0.25 s a job), run once per choice of the config groups: jobs whose group overrides (and
    Hydra's) are the same share them, as a copy. (A config-value override cannot change the
    defaults list: its interpolations name config groups only.) The sweeper's check of every
    job's config and the launcher's composition of it both go through it, so an 8-seed sweep
    composes once where it composed 16 times; and the config the sweeper checked is the one the
    launcher gets (once: a second request for the same job derives a new one)."""

    def __init__(self, loader: Any) -> None:
        self.loader = loader
        self.original = loader.load_sweep_config
        self.defaults: Dict[tuple, Any] = {}  # (config, flags, group overrides) -> Hydra's DefaultsList
        self.composed: Dict[int, DictConfig] = {}  # id(a cached defaults list) -> its merged config, untouched
        self.made: Dict[tuple, DictConfig] = {}  # (master, job overrides) -> the config handed out once

    def __call__(self, master_config: DictConfig, sweep_overrides: List[str]) -> DictConfig:
        key = (id(master_config), tuple(sweep_overrides))
        made = self.made.pop(key, None)
        if made is not None:
            return made
        cfg = self._derive(master_config, sweep_overrides)
        self.made[key] = cfg
        return cfg

    def _derive(self, master_config: DictConfig, sweep_overrides: List[str]) -> DictConfig:
        import copy
        import dataclasses

        from hydra._internal import config_loader_impl as impl

        real_defaults = getattr(impl, "create_defaults_list", None)
        real_compose = getattr(self.loader, "_compose_config_from_defaults_list", None)
        if real_defaults is None or real_compose is None:  # another Hydra: compose every job
            return self.original(master_config, sweep_overrides)

        def defaults_list(repo, config_name, overrides_list, prepend_hydra, skip_missing):
            groups, values = [], []
            for ov in overrides_list:  # Hydra's own split (hydra._internal.defaults_list.Overrides)
                if not ov.is_sweep_override() and (isinstance(ov.value(), dict) or
                                                   not repo.group_exists(ov.key_or_group)):
                    values.append(ov)
                else:
                    groups.append(ov.input_line)
            key = (config_name, prepend_hydra, skip_missing, tuple(groups))
            hit = self.defaults.get(key)
            if hit is None:
                made = real_defaults(repo, config_name, overrides_list, prepend_hydra, skip_missing)
                if [o.input_line for o in made.config_overrides] == [o.input_line for o in values]:
                    self.defaults[key] = made
                return made
            return dataclasses.replace(hit, config_overrides=values)

        def compose(defaults, repo):
            cached = next((d for d in self.defaults.values() if d.defaults is defaults), None)
            if cached is None:
                return real_compose(defaults, repo)
            base = self.composed.get(id(defaults))
            if base is None:
                base = self.composed[id(defaults)] = real_compose(defaults, repo)
            return copy.deepcopy(base)

        impl.create_defaults_list = defaults_list
        self.loader._compose_config_from_defaults_list = compose
        try:
            return self.original(master_config, sweep_overrides)
        finally:
            impl.create_defaults_list = real_defaults
            del self.loader._compose_config_from_defaults_list


def derive_compositions(loader: Any) -> None:
    """Route ``loader.load_sweep_config`` through :class:`DerivedCompositions` (once)."""
    if not isinstance(getattr(loader, "load_sweep_config", None), DerivedCompositions):
        loader.load_sweep_config = DerivedCompositions(loader)


class BatchedLauncher(Launcher):
    def __init__(self, n_jobs: int = 1, max_group: int = 64, compile: bool = False, fast_tanh: bool = False) -> None:
        _check(n_jobs, max_group)
        self.options = {"n_jobs": int(n_jobs), "max_group": int(max_group), "compile": bool(compile),
                        "fast_tanh": bool(fast_tanh)}
        self.config: Optional[DictConfig] = None
        self.task_function: Optional[TaskFunction] = None
        self.hydra_context: Optional[HydraContext] = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.config, self.hydra_context, self.task_function = config, hydra_context, task_function
        derive_compositions(hydra_context.config_loader)

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        from ur10fd.jobs import entry
        from ur10fd.jobs.batched_training import SweepSignals

        assert self.config is not None
        sweep_dir = os.path.abspath(str(self.config.hydra.sweep.dir))
        stop = SweepSignals().install()  # from here a signal stops the sweep (no job starts after it)
        try:
            return self._launch(job_overrides, initial_job_idx, sweep_dir, stop)
        except BaseException:  # stopped (a signal) or failed: the sweep is over, its folder keeps no lock
            entry.release_sweep(sweep_dir)
            raise
        finally:
            stop.restore()

    def _launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int, sweep_dir: str,
                stop: Any) -> Sequence[JobReturn]:
        from ur10fd.jobs import entry
        from ur10fd.jobs.batched_training import PROG, Stopped, run_stoppable, worker_start

        setup_globals()
        assert self.config is not None and self.hydra_context is not None and self.task_function is not None
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        Path(str(self.config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
        configs = []
        for n, overrides in enumerate(job_overrides):
            idx = initial_job_idx + n
            cfg = self.hydra_context.config_loader.load_sweep_config(self.config, list(overrides))
            with open_dict(cfg):
                cfg.hydra.job.id = idx
                cfg.hydra.job.num = idx
                # each job's folder name, in job order in this process (as the basic launcher
                # resolves them): a job whose name an earlier one took gets a folder of its own
                # (ur10fd.jobs.entry.sweep_subdir), whichever worker runs it
                cfg.hydra.sweep.subdir = str(OmegaConf.select(cfg, "hydra.sweep.subdir"))
            configs.append(cfg)
        made = getattr(self.hydra_context.config_loader.load_sweep_config, "made", None)
        if made is not None:  # handed out: none is kept for a later batch of the sweep
            made.clear()
        from ur10fd.jobs.batched_training import plan

        if self.config.hydra.job.name == "train":
            tasks = plan(configs, self.options["n_jobs"], self.options["max_group"])
        else:  # not a training sweep: every job alone, in order
            tasks = [[i] for i in range(len(configs))]
        log.info("Launching %d jobs as %d tasks (%d batched groups)", len(configs), len(tasks),
                 sum(len(t) > 1 for t in tasks))
        for t in tasks:
            log.info("\t%s", " | ".join(" ".join(filter_overrides(job_overrides[i])) for i in t))
        results: List[Any] = []
        if self.options["n_jobs"] == 1 or len(tasks) == 1:
            for t in tasks:  # in this process; a stopped task ends the sweep
                results.append(run_stoppable(t, configs, self.hydra_context, self.task_function, self.options,
                                             lambda: stop.signum))
                if isinstance(results[-1], Stopped):
                    break
        elif stop.signum is None:
            from joblib import Parallel, delayed

            state = Singleton.get_state()
            try:
                stop.sweep_dir = sweep_dir if entry.share_sweep(sweep_dir) else None  # the workers hold it too
            except entry.FolderRefused as exc:
                print(f"{PROG}: error: {exc}", file=sys.stderr)
                raise SystemExit(2) from None
            with stop.forwarding():
                results = Parallel(n_jobs=min(self.options["n_jobs"], len(tasks)), backend="loky",
                                   initializer=worker_start, initargs=(os.getpid(), stop.sweep_dir))(
                    delayed(_execute)(t, configs, self.hydra_context, self.task_function, self.options, state)
                    for t in tasks)
        stopped = [r for r in results if isinstance(r, Stopped)]
        if stopped or (stop.signum is not None and len(results) < len(tasks)):
            signum = stop.signum if stop.signum is not None else stopped[0].status - 128
            if not any(s.started for s in stopped):  # no job said where it stopped: the sweep says it
                begun = sum(len(t) for t, r in zip(tasks, results) if not isinstance(r, Stopped))
                print(f"{PROG}: interrupted by {signal.Signals(signum).name} before "
                      f"{'the sweep' if not begun else f'{len(configs) - begun} of its {len(configs)} jobs'} "
                      "started; nothing to resume", file=sys.stderr)
            raise SystemExit(128 + signum)
        if stop.signum is not None:  # after the last job: its outputs are complete, the summary follows
            log.warning("%s arrived after the sweep's last job: its outputs were completed",
                        signal.Signals(stop.signum).name)
        runs: List[Optional[JobReturn]] = [None] * len(configs)
        for t, rets in zip(tasks, results):
            for i, r in zip(t, rets):
                runs[i] = r
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        return runs  # type: ignore[return-value]
