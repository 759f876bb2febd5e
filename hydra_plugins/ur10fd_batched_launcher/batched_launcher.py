"""``hydra/launcher=batched``: the jobs of a ``python -m ur10fd.train -m ...`` sweep that can share a
computation (one model shape, data shape and optimiser kind: :func:`ur10fd.jobs.batched_training.why_not`)
train as one batched group in one process; the others run one by one, as Hydra's basic launcher
runs them. Every job's folder, outputs, ``error.json``, the sweep summary and the exit status are
those of the basic launcher. Any other app's sweep runs as the basic launcher runs it.

Options (``hydra.launcher.<key>=``): ``n_jobs`` (worker processes for the groups, joblib's loky
backend; 1 runs everything in this process), ``max_group`` (the most jobs in one group: the
memory bound), ``compile`` (the step as one ``torch.compile`` graph), ``fast_tanh``
(``tanh`` as ``2 sigmoid(2z) - 1``: faster, a few ulps off ``torch.tanh``).
"""

# (no `from __future__ import annotations`: Hydra's plugin scan loads this module outside
# sys.modules, where dataclasses cannot resolve string annotations)
import logging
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
             task_function: TaskFunction, options: Dict[str, Any], singleton_state: Optional[Dict] = None) -> List:
    setup_globals()
    if singleton_state is not None:  # a worker process: Hydra's singletons as in the parent
        Singleton.set_state(singleton_state)
    from ur10fd.jobs.batched_training import run_task

    return run_task(indices, configs, hydra_context, task_function, options)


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

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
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
        from ur10fd.jobs.batched_training import plan

        if self.config.hydra.job.name == "train":
            tasks = plan(configs, self.options["n_jobs"], self.options["max_group"])
        else:  # not a training sweep: every job alone, in order
            tasks = [[i] for i in range(len(configs))]
        log.info("Launching %d jobs as %d tasks (%d batched groups)", len(configs), len(tasks),
                 sum(len(t) > 1 for t in tasks))
        for t in tasks:
            log.info("\t%s", " | ".join(" ".join(filter_overrides(job_overrides[i])) for i in t))
        if self.options["n_jobs"] == 1 or len(tasks) == 1:
            results = [_execute(t, configs, self.hydra_context, self.task_function, self.options) for t in tasks]
        else:
            from joblib import Parallel, delayed

            state = Singleton.get_state()
            results = Parallel(n_jobs=min(self.options["n_jobs"], len(tasks)), backend="loky")(
                delayed(_execute)(t, configs, self.hydra_context, self.task_function, self.options, state)
                for t in tasks)
        runs: List[Optional[JobReturn]] = [None] * len(configs)
        for t, rets in zip(tasks, results):
            for i, r in zip(t, rets):
                runs[i] = r
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        return runs  # type: ignore[return-value]
