"""What every Hydra entry point shares: the run folder, the one-line error, the failed-job
record in a sweep, SIGTERM / SIGINT, and the closing line.

Run folders
    The default folders are unique: ``outputs/<entry point>/<date>/<HH-MM-SS-microseconds>-<6 hex>`` for a run,
    ``multirun/<entry point>/<date>/<same>/<override_dirname>`` for the jobs of a sweep (``${ur10fd_uid:}`` is
    the random suffix, resolved once per run or sweep, registered when this module is imported).
    A job never writes into a folder that holds an earlier run. "An earlier run" is any of
    :data:`RESULTS` (``metrics.json``, ``summary.json``, ``export.json``, ``error.json``,
    ``checkpoints/``, ``tensorboard/``, ``figures/``, ``trace.csv``, ``scopes.png``, the export
    files), or the ``.hydra/`` of a run that wrote nothing; for a sweep folder also
    ``multirun.yaml``, ``summary.csv`` / ``summary.md`` and any job folder below it. Such a folder
    is refused in one line (exit status 2) unless ``overwrite=true``, which moves the earlier run
    aside whole (its results, ``.hydra/`` and ``*.log``) to the sibling
    ``<folder>.prev-<YYYYmmdd-HHMMSS-micro>/`` before any work; a sweep folder is moved aside as
    a whole sweep. Files that are not a run's (anything else in the folder) stay where they are.
    The check runs in the :class:`RunFolders` Hydra callback, before Hydra writes ``.hydra/``
    and the log; :func:`run_job` repeats it for a sweep's job folders (two jobs of one sweep that
    would share a folder: the second is refused) and for a run the callback did not see.
    ``resume=`` a ``last.pt`` inside the run being moved aside resumes from its new place (in a
    sweep that is refused: the jobs' configs are composed from the command line).
    ``python -m ur10fd.evaluate`` / ``monitor`` / ``export`` never write into (nor move) a
    training run's folder: ``hydra.run.dir=<a training run's folder>`` is refused, even with
    ``overwrite=true``; give them their own folder (the default, or e.g. ``<run>/evaluate-1``).
    A folder is held by its job (``flock`` on ``.ur10fd.lock``): a second job started into it
    while the first runs is refused, in one line naming the holder's pid (written into the lock).
    A sweep folder is held (``.ur10fd-sweep.lock``) by the sweep's process and, with
    ``hydra/launcher=batched hydra.launcher.n_jobs>1``, by each of its worker processes
    (:func:`share_sweep`, :func:`join_sweep`) until the last of them ends: a rerun into it never
    mixes with a killed sweep's stragglers. Temporary files of atomic writes (``.*.tmp``) that a killed
    run left are removed when the next job starts in that folder.

Signals
    From :func:`run_job` on, SIGTERM and SIGINT stop the job with one line on stderr,
    ``error.json`` (``{"status": "interrupted", "signal": ...}``) and exit status 143 / 130.
    During setup (data generation) the job stops at once (nothing half-written); while a
    training job trains it stops at the next epoch boundary and writes ``last.pt``, an exact
    resume point (the line says ``resume=...``). A second signal while stopping aborts at once.
    The previous handlers are restored when the job ends.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import functools
import hashlib
import json
import logging
import os
import re
import secrets
import shlex
import signal
import sys
import threading
import traceback
from pathlib import Path
from typing import Callable, Iterator, Optional, Sequence

from omegaconf import DictConfig, OmegaConf, open_dict, read_write

from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from hydra.types import RunMode

from ur10fd.io.export import ONNX_NAME, TORCHSCRIPT_NAME
from ur10fd.io.jsonio import write_json

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: folders are not locked
    fcntl = None

log = logging.getLogger("ur10fd")

#: what a job leaves: its result (train / evaluate, monitor, export) or its error
RESULT_FILES = ("metrics.json", "summary.json", "export.json", "error.json")
#: everything a job writes into its folder besides Hydra's ``.hydra/`` and log: the folder holds a run
RESULTS = RESULT_FILES + ("checkpoints", "tensorboard", "figures", "trace.csv", "scopes.png", TORCHSCRIPT_NAME,
                          ONNX_NAME)
#: below a sweep's folder: the records of its jobs refused a folder that was not their own (:func:`claim`)
REFUSED = "refused"
#: what a sweep leaves in its own folder (beside its job folders)
SWEEP_RESULTS = ("multirun.yaml", "summary.csv", "summary.md", REFUSED)
LOCK, SWEEP_LOCK = ".ur10fd.lock", ".ur10fd-sweep.lock"

# The random part of the default folder names: cached per config like ${now:}, so a run (or a
# whole sweep, whose jobs copy the cache) resolves it once.
OmegaConf.register_new_resolver("ur10fd_uid", lambda: secrets.token_hex(3), use_cache=True, replace=True)


def config_groups_help() -> str:
    """``--help``'s list of config groups: each folder of ``conf/`` (not ``hydra/``) with its
    options, one line each, without the typed ``*_schema`` nodes the options build on."""
    from ur10fd.resources import conf_dir

    root = conf_dir()
    lines = []
    for group in sorted(p for p in root.iterdir() if p.is_dir() and p.name != "hydra"):
        options = sorted(f.stem for f in group.glob("*.yaml") if not f.stem.endswith("_schema"))
        if options:
            lines.append(f"{group.name}: {', '.join(options)}")
    return "\n".join(lines)


OmegaConf.register_new_resolver("ur10fd_groups", config_groups_help, replace=True)

#: The longest file-name component most file systems take, bytes.
NAME_MAX = 255


def _short(name: str, num) -> str:
    if all(len(part.encode()) <= NAME_MAX for part in name.split("/")):
        return name
    return f"job{num}-{hashlib.sha1(name.encode()).hexdigest()[:10]}"


#: the marker of a job folder whose name another job of the same sweep took first (see :func:`sweep_subdir`)
SAME_AS = ".same-as-job"
_SUBDIRS: dict[tuple[str, str], int] = {}  # (sweep folder, folder name) -> the job that took it, in this process


def sweep_subdir(name, num, sweep_dir=None) -> str:
    """A sweep job's folder below the sweep's (``${ur10fd_subdir:...}`` in ``conf/hydra``): Hydra's
    ``override_dirname`` (``key=value,...``), or, where a component of it would be longer than a
    file name may be (many or long overrides), ``job<num>-<10 hex of its SHA-1>``; the job's
    overrides are in its ``.hydra/overrides.yaml`` either way.

    With ``sweep_dir``: a job whose name an earlier job of the same sweep took (their overrides
    differ only in keys left out of ``override_dirname``, such as ``trainer.threads``) gets
    ``<name>.same-as-job<first>`` instead, a folder of its own in which :func:`claim` refuses it
    (``error.json``), so it never writes into (nor Hydra over) the first job's folder. The names
    are remembered in the resolving process: the basic and the batched launcher resolve every
    job's in one process; a launcher that resolves them in separate processes (joblib) leaves the
    second job to the claim of the shared folder, refused too."""
    name = "" if name is None else str(name)
    short = _short(name, num)
    if sweep_dir is None:
        return short
    key = (os.path.abspath(str(sweep_dir)), name)
    first = _SUBDIRS.setdefault(key, int(num))
    if first == int(num):
        return short
    base = name.rsplit("/", 1)
    leaf = f"{base[-1] or f'job{num}'}{SAME_AS}{first}"
    if len(leaf.encode()) > NAME_MAX:
        leaf = f"job{num}-{hashlib.sha1(name.encode()).hexdigest()[:10]}{SAME_AS}{first}"
    return "/".join([_short(base[0], num), leaf]) if len(base) == 2 else leaf


OmegaConf.register_new_resolver("ur10fd_subdir", sweep_subdir, replace=True)


def _same_as(out_dir: Path) -> Optional[int]:
    """The job whose folder name this job's folder repeats (:func:`sweep_subdir`), or None."""
    m = re.search(re.escape(SAME_AS) + r"(\d+)$", Path(out_dir).name)
    return int(m.group(1)) if m else None


# ---- what the project prints can be pasted -------------------------------------------------
def _reads_back(text: str) -> bool:
    """Whether Hydra's override parser reads ``k=<text>`` back as the string ``text``."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        ov = OverridesParser.create().parse_override(f"k={text}")
    except HydraException:
        return False
    return not ov.is_sweep_override() and isinstance(ov.value(), str) and ov.value() == text


def hydra_value(text) -> str:
    """``text`` (a path) written as an override value that Hydra reads back as this string: as it
    is where it reads so, else in double quotes (the quote and the backslashes before one escaped,
    and ``${`` escaped from interpolation), e.g. ``"/runs/seed=1,freq=50/checkpoints/last.pt"``:
    Hydra reads ``=``, ``,``, ``~``, ``#``, spaces or non-ASCII letters in an unquoted value
    otherwise, or not at all."""
    text = str(text)
    if "${" not in text and _reads_back(text):
        return text
    body = re.sub(r'(\\*)("|\Z)', lambda m: m.group(1) * 2 + ('\\"' if m.group(2) else ""), text)
    # OmegaConf reads "\\${" as one backslash and an interpolation: double the backslashes before "${" too
    body = re.sub(r"(\\*)\$\{", lambda m: m.group(1) * 2 + "\\${", body)
    return '"' + body + '"'


def override_arg(key: str, value) -> str:
    """``key=value`` as one shell word that pastes into bash (or zsh) and that Hydra reads back
    with ``value`` whole: ``resume=/a/b/last.pt`` as it is, ``'resume="/a/seed=1,freq=50/last.pt"'``
    where the value needs Hydra's quotes (:func:`hydra_value`). Every override hint the project
    prints is written by this."""
    return shlex.quote(f"{key}={hydra_value(value)}")


def _unquoted_hint(text: str, reason: str) -> Optional[str]:
    """The one line for an override Hydra cannot read (``reason``) whose value looks like a path
    or a plain string given unquoted (no Hydra syntax: brackets, braces, quotes), or None."""
    key, sep, value = text.partition("=")
    if not sep or not value or not re.fullmatch(r"[+~]{0,2}[\w./@-]+", key) or any(c in value for c in "[]{}()'\""):
        return None
    chars = sorted({c for c in value if not (c.isascii() and (c.isalnum() or c in "/-_.+:$%*@?|\\"))})
    what = " and ".join(repr(c) for c in chars) if chars else "this value"
    if any(not c.isprintable() for c in value):  # a line break or tab: no quoted form is one line
        return (f"{text!r}: Hydra cannot read {what} in a value ({reason}): a value holds no line breaks or other "
                "control characters; remove them")
    return (f"{text}: Hydra cannot read {what} in an unquoted value ({reason}): quote it, "
            f"{override_arg(key.lstrip('+~'), value)}")


def _expose_batched_launcher() -> None:
    """Make ``hydra/launcher=batched`` found from any folder, in an editable install too.

    Hydra 1.3 finds launchers by walking the folders of the ``hydra_plugins`` namespace package
    (``pkgutil.walk_packages(hydra_plugins.__path__)``). A setuptools editable install (PEP 660)
    maps ``hydra_plugins.ur10fd_batched_launcher`` by an import hook: the module imports, but
    the walk never lists it (its folder is not in ``hydra_plugins.__path__``; Hydra issue
    #3252), so outside the repository root (where the current folder on ``sys.path`` adds it)
    the plugin is not scanned and ``hydra/launcher/batched`` is not found. Here the folder the
    hook maps it to joins ``hydra_plugins.__path__`` when the walk would miss it; a regular
    install (the plugin in site-packages' ``hydra_plugins/``) and the repository root are
    untouched. Called when this module is imported, before any Hydra entry point starts."""
    import importlib.util

    try:
        import hydra_plugins

        spec = importlib.util.find_spec("hydra_plugins.ur10fd_batched_launcher")
    except (ImportError, ValueError):
        return
    if spec is None or not spec.origin:
        return
    portion = os.path.dirname(os.path.dirname(os.path.abspath(spec.origin)))
    if isinstance(hydra_plugins.__path__, _PluginPath) or portion in {os.path.abspath(p)
                                                                       for p in hydra_plugins.__path__}:
        return
    hydra_plugins.__path__ = _PluginPath(hydra_plugins.__path__, portion)


class _PluginPath:
    """``hydra_plugins.__path__`` as Python computes it (a namespace package's path follows
    ``sys.path``), plus the folder of ur10fd's plugin where it is missing."""

    def __init__(self, base, extra: str):
        self._base, self._extra = base, extra

    def _items(self) -> list:
        items = list(self._base)
        return items if self._extra in {os.path.abspath(p) for p in items} else [*items, self._extra]

    def __iter__(self):
        return iter(self._items())

    def __len__(self) -> int:
        return len(self._items())

    def __getitem__(self, index):
        return self._items()[index]

    def __contains__(self, item) -> bool:
        return item in self._items()

    def append(self, item) -> None:
        self._base.append(item)

    def __repr__(self) -> str:
        return f"_PluginPath({self._items()!r})"


_expose_batched_launcher()


# ---- run folders -----------------------------------------------------------------------------
class FolderRefused(ValueError):
    """The job may not run in this folder (one line)."""


_HELD: dict[str, int] = {}  # lock file -> descriptor, for the folders this process holds
_MOVED: Optional[Path] = None  # where RunFolders moved the earlier run of this run's folder


def _abs(path) -> Path:
    return Path(os.path.abspath(str(path)))


def _hold(folder: Path, name: str) -> bool:
    """Take the folder's lock (non-blocking); False if another process holds it. The lock file is
    removed when its holder lets go (:func:`_release`): a process that opened it just before
    finds, once it has the lock, that the name is no longer its file, and tries the new one."""
    path = str(folder / name)
    if path in _HELD:
        return True
    folder.mkdir(parents=True, exist_ok=True)
    for _ in range(16):
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                return False
        try:
            current = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            current = False
        if current:
            _HELD[path] = fd
            with contextlib.suppress(OSError):  # who holds it, for the refusal of the next (lock_holders)
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            return True
        os.close(fd)  # its holder removed it between our open and our lock
    return False


def lock_holders(folder, name: str = LOCK) -> list[int]:
    """The processes alive that wrote themselves into ``folder``'s lock ``name`` (its holder, and
    a sweep's workers: :func:`join_sweep`), first the holder."""
    pids: list[int] = []
    try:
        lines = (_abs(folder) / name).read_text().split("\n")
    except (OSError, UnicodeDecodeError):
        return pids
    for line in lines:
        if line.strip().isdigit() and int(line) not in pids and _alive(int(line)):
            pids.append(int(line))
    return pids


def _alive(pid: int) -> bool:
    if fcntl is None or pid <= 0:  # (not POSIX: os.kill would end the process)
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # another user's: alive
    return True


def _by(folder: Path, name: str) -> str:
    pids = lock_holders(folder, name)
    return f" (pid {', '.join(map(str, pids))})" if pids else ""


def _release(folder: Path, name: str = LOCK) -> None:
    """Let go of a lock this process holds and remove its file (a finished folder keeps no lock)."""
    path = str(_abs(folder) / name)
    fd = _HELD.pop(path, None)
    if fd is None:
        return
    try:
        if os.path.samestat(os.fstat(fd), os.stat(path)):
            os.unlink(path)  # still holding it: nobody can take the name's file meanwhile
    except OSError:
        pass
    os.close(fd)


def release_sweep(sweep_dir) -> None:
    """Let go of a sweep folder :class:`RunFolders` took (at the end of the sweep)."""
    _release(sweep_dir, SWEEP_LOCK)


_JOINED: list[int] = []  # the sweep lock descriptors a worker process holds until it ends (join_sweep)


def share_sweep(sweep_dir) -> bool:
    """The sweep folder this process holds (:class:`RunFolders`) made holdable by the sweep's
    worker processes too (:func:`join_sweep`; ``flock`` turned shared): the folder stays held, and
    a rerun into it refused, while any process of the sweep lives, a worker that outlived its
    parent included. False: this process does not hold it (no lock: nothing to share)."""
    path = str(_abs(sweep_dir) / SWEEP_LOCK)
    fd = _HELD.get(path)
    if fd is None or fcntl is None:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:  # (a conversion is not atomic: another took the folder in between)
        _HELD.pop(path, None)
        os.close(fd)
        raise FolderRefused(f"{_abs(sweep_dir)} is in use by a running sweep{_by(_abs(sweep_dir), SWEEP_LOCK)}: "
                            "give this one another hydra.sweep.dir (or leave it unset)") from None
    return True


def join_sweep(sweep_dir) -> bool:
    """In a worker process of a sweep: hold the sweep folder with its parent (:func:`share_sweep`)
    until this process ends, its pid written into the lock. False: the sweep is over or the folder
    is another's now (the parent is gone): the worker must not run."""
    if fcntl is None:
        return True
    path = str(_abs(sweep_dir) / SWEEP_LOCK)
    try:
        fd = os.open(path, os.O_RDWR | os.O_APPEND)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        if not os.path.samestat(os.fstat(fd), os.stat(path)):
            raise FileNotFoundError(path)
        os.write(fd, f"{os.getpid()}\n".encode())
    except OSError:
        os.close(fd)
        return False
    _JOINED.append(fd)
    return True


def _held(folder: Path, name: str = LOCK) -> bool:
    return str(_abs(folder) / name) in _HELD


def _remove_temps(folder: Path) -> None:
    """Remove the ``.*.tmp`` files of atomic writes (JSON in the folder, checkpoints below it)
    that a killed run left; only called while holding the folder."""
    for d in (folder, folder / "checkpoints"):
        if d.is_dir():
            for p in d.glob(".*.tmp"):
                if p.is_file():
                    p.unlink(missing_ok=True)


def _nonempty(p: Path) -> bool:
    return p.is_file() or (p.is_dir() and any(p.iterdir()))


def _run_results(folder: Path) -> list[str]:
    return [n for n in RESULTS if _nonempty(folder / n)]


def _job_dirs(sweep_dir: Path) -> list[Path]:
    return sorted({p.parent.parent for p in sweep_dir.rglob(".hydra/overrides.yaml")})


def _is_training_run(folder: Path) -> bool:
    if _nonempty(folder / "checkpoints") or _nonempty(folder / "tensorboard"):
        return True
    try:
        return "epochs_run" in json.loads((folder / "metrics.json").read_text())
    except (OSError, ValueError, TypeError):
        return False


def _logs(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.glob("*.log") if p.is_file())


def _earlier_run(folder: Path, sweep: bool, hydra_written: bool) -> tuple[list[str], bool]:
    """(the top-level entries of ``folder`` that belong to an earlier run, whether it trained)."""
    if not sweep:
        found = _run_results(folder)
        if not found and not hydra_written and (folder / ".hydra").is_dir():
            found = [".hydra"]  # a run that wrote nothing: still another run's config and log
        return found, _is_training_run(folder)
    jobs = _job_dirs(folder)
    for job in jobs:
        _remove_temps(job)
    tops = {job.relative_to(folder).parts[0] for job in jobs if job != folder}
    found = [n for n in SWEEP_RESULTS if (folder / n).exists()] + sorted(tops) + _run_results(folder)
    if not found and (folder / ".hydra").is_dir():
        found = [".hydra"]
    return found, any(_is_training_run(j) for j in jobs) or _is_training_run(folder)


def _move_aside(folder: Path, names: Sequence[str]) -> Path:
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    dest = folder.with_name(f"{folder.name}.prev-{stamp}")
    n = 1
    while dest.exists():
        dest, n = folder.with_name(f"{folder.name}.prev-{stamp}-{n}"), n + 1
    dest.mkdir()
    for name in names:
        os.replace(folder / name, dest / name)
    return dest


def _inside(path: Optional[str], folder: Path, names: Sequence[str]) -> Optional[Path]:
    """``path`` relative to ``folder`` if it lies in one of its entries ``names``."""
    if not path:
        return None
    p = _abs(path)
    try:
        rel = p.relative_to(folder)
    except ValueError:
        return None
    return rel if rel.parts and rel.parts[0] in names else None


def claim_folder(folder, prog: str, kind: str, overwrite: bool, *, sweep: bool = False, keep: Sequence[str] = (),
                 resume: Sequence[str] = ()) -> Optional[Path]:
    """Hold ``folder`` for a new ``kind`` job (``train``, ``evaluate``, ``monitor``, ``export``) or
    sweep, after removing stale temporary files. An earlier run in it is refused with a
    :class:`FolderRefused` unless ``overwrite``; then it is moved aside whole (but the entries
    ``keep``, the new run's ``.hydra`` and log) and the new place is returned (None: the folder
    was free). A non-training job never takes a training run's folder."""
    folder = _abs(folder)
    lock = SWEEP_LOCK if sweep else LOCK
    if not _hold(folder, lock):
        raise FolderRefused(f"{folder} is in use by {'a running sweep' if sweep else 'another running job'}"
                            f"{_by(folder, lock)}: give this one another "
                            f"{'hydra.sweep.dir' if sweep else 'hydra.run.dir'} (or leave it unset)")
    try:
        return _claim_held(folder, prog, kind, overwrite, sweep, keep, resume)
    except BaseException:
        _release(folder, lock)  # refused: the earlier run's folder is left as it was, no lock in it
        raise


def _claim_held(folder: Path, prog: str, kind: str, overwrite: bool, sweep: bool, keep: Sequence[str],
                resume: Sequence[str]) -> Optional[Path]:
    what = "sweep folder" if sweep else "folder"
    _remove_temps(folder)
    # with ``keep`` (from run_job) the .hydra in the folder is the new run's, not an earlier one's
    found, trained = _earlier_run(folder, sweep, hydra_written=bool(keep))
    if not found:
        return None
    if kind != "train" and trained:
        raise FolderRefused(f"{folder} holds a training run: {prog} writes into its own run folder, never into (nor "
                            f"moves) a training run's; leave {'hydra.sweep.dir' if sweep else 'hydra.run.dir'} unset "
                            "or give a new folder")
    if not overwrite:
        raise FolderRefused(f"{folder} holds an earlier {'sweep' if sweep else 'run'} ({', '.join(found)}): give "
                            f"another {'hydra.sweep.dir' if sweep else 'hydra.run.dir'}, or add overwrite=true to move "
                            f"it aside to {folder.name}.prev-<time>/")
    names = sorted(set(found) | {n for n in (".hydra", *_logs(folder)) if (folder / n).exists()} - set(keep))
    for r in resume:
        if _inside(r, folder, names) is not None and (sweep or keep):
            raise FolderRefused(f"{override_arg('resume', r)} lies in the earlier run of {folder} that overwrite=true "
                                f"would move aside: resume into another {what}")
    return _move_aside(folder, names)


def _override_values(overrides: Sequence[str], key: str) -> list:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides([o for o in overrides if o.lstrip("+~").startswith(key)])
    except Exception:  # noqa: BLE001 - Hydra parsed them already; be lenient here
        return []
    return [v for ov in parsed if ov.key_or_group == key and not ov.is_delete() for v in _values(ov)]


def _flag(config, key: str) -> bool:
    try:
        return bool(OmegaConf.select(config, key, default=False))
    except Exception:  # noqa: BLE001 - e.g. a swept value in the master config of a multirun
        return False


class RunFolders(Callback):
    """Hydra callback (``conf/hydra/default.yaml``): claims the run folder of a single run and the
    sweep folder of a multirun before Hydra writes anything into them (see the module's
    docstring); a refusal is one line on stderr and exit status 2."""

    def on_run_start(self, config: DictConfig, config_name: Optional[str] = None, **kwargs) -> None:
        global _ACTIVE
        _nothing_to_do(config, config_name)
        if _ACTIVE is None:  # from here a signal waits for run_job (moving a run aside is not cut short)
            _ACTIVE = JobSignals().install()
            _ACTIVE.prelude()
        self._claim(config, config_name, sweep=False)

    def on_multirun_start(self, config: DictConfig, config_name: Optional[str] = None, **kwargs) -> None:
        self._claim(config, config_name, sweep=True)
        # a new sweep in this folder (a rerun in the same process): its jobs' names start afresh (sweep_subdir)
        root = os.path.abspath(str(config.hydra.sweep.dir))
        for key in [k for k in _SUBDIRS if k[0] == root]:
            del _SUBDIRS[key]

    @staticmethod
    def _claim(config: DictConfig, config_name: Optional[str], sweep: bool) -> None:
        global _MOVED
        kind = config_name or str(OmegaConf.select(config, "hydra.job.name", default="train"))
        prog = f"ur10fd.{kind}"
        try:
            folder = _abs(config.hydra.sweep.dir if sweep else config.hydra.run.dir)
            resume = [str(v) for v in _override_values(list(config.hydra.overrides.task), "resume") if v]
            if not sweep and OmegaConf.select(config, "resume", default=None):
                resume = [str(config.resume)]
            dest = claim_folder(folder, prog, kind, _flag(config, "overwrite"), sweep=sweep, resume=resume)
        except FolderRefused as exc:
            print(f"{prog}: error: {cut_line(exc, PASTE_MAX, None)}", file=sys.stderr)
            sys.exit(2)
        except OSError as exc:
            print(f"{prog}: error: {cut_line(f'cannot use the run folder: {exc}', PASTE_MAX, None)}", file=sys.stderr)
            sys.exit(2)
        if dest is None:
            return
        if sweep:
            log.info("moved the earlier sweep of %s aside to %s", folder, dest)
            return
        _MOVED = dest  # run_job logs it, into the new run's log
        rel = _inside(resume[0], folder, [p.name for p in dest.iterdir()]) if resume else None
        if rel is not None:  # the checkpoint moved with its run: continue from its new place
            with read_write(config), open_dict(config):
                config.resume = str(dest / rel)


def _nothing_to_do(config: DictConfig, config_name: Optional[str]) -> None:
    """``python -m ur10fd.train resume=<a finished run's last.pt>`` with no epoch left to train:
    one line and exit status 0, before any folder is made
    (:func:`ur10fd.jobs.training.nothing_to_do`)."""
    if (config_name or OmegaConf.select(config, "hydra.job.name", default="")) != "train":
        return
    resume = OmegaConf.select(config, "resume", default=None)
    if not resume:
        return
    from ur10fd.jobs.training import nothing_to_do

    line = nothing_to_do(str(resume), list(config.hydra.overrides.task))
    if line is not None:
        print(f"ur10fd.train: {line}")
        sys.exit(0)


# ---- signals ---------------------------------------------------------------------------------
class Interrupted(BaseException):
    """SIGTERM / SIGINT stopped the job (a BaseException: no ``except Exception`` swallows it).
    ``epoch`` (the epochs done) and ``resume`` (a ``last.pt``, its ``resume_epoch``) are filled in
    by a training job."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.epoch: Optional[int] = None
        self.resume: Optional[Path] = None
        self.resume_epoch: Optional[int] = None


class SignalHandlers:
    """SIGTERM / SIGINT routed to ``self._handle`` from the main thread (:meth:`install`), the
    previous handlers put back by :meth:`restore`; a job's (:class:`JobSignals`) and a sweep
    launcher's (``ur10fd.jobs.batched_training.SweepSignals``)."""

    SIGNALS = (signal.SIGTERM, signal.SIGINT)
    _previous: dict

    def install(self):
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._handle)
        return self

    def restore(self) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame) -> None:
        raise NotImplementedError


class StartupSignals(SignalHandlers):
    """SIGTERM / SIGINT between the preflight and the first job (Hydra's start-up, a sweep's
    composition before its launcher takes the signals over, and after the last job): one line,
    ``<prog>: interrupted by SIGTERM outside a running job ...``, and exit 128 + the signal (nothing has been written by a job;
    the default action would kill the process without a word). A job's :class:`JobSignals` and a
    launcher's handlers replace these while they run and put them back after."""

    def __init__(self, prog: str) -> None:
        self.prog = prog
        self._previous: dict = {}

    def _handle(self, signum: int, frame) -> None:
        name = signal.Signals(signum).name
        print(f"{self.prog}: interrupted by {name} outside a running job (at start-up, or after the last job "
              "ended): no job's files were being written", file=sys.stderr, flush=True)
        sys.exit(128 + signum)


class JobSignals(SignalHandlers):
    """SIGTERM / SIGINT for one job: a signal raises :class:`Interrupted` at once, except inside
    :meth:`deferred` where it only sets :attr:`signum` (the trainer asks :meth:`requested` at each
    epoch boundary); a second signal always raises. While :attr:`closing`, signals are ignored."""

    def __init__(self) -> None:
        self.signum: Optional[int] = None
        self.closing = False
        self._defer = 0
        self._prelude = False
        self._previous: dict = {}

    def _handle(self, signum: int, frame) -> None:
        if self.closing:
            return
        second = self.signum is not None
        if not second:
            self.signum = signum
        if second and self._prelude:  # inside Hydra, before the job: no record to write, just stop
            print(f"ur10fd: interrupted by {signal.Signals(self.signum).name} before the job started", file=sys.stderr)
            sys.exit(128 + self.signum)
        if second or not self._defer:
            raise Interrupted(self.signum)

    def prelude(self) -> None:
        """Defer signals until :func:`run_job` starts (installed by :class:`RunFolders`)."""
        self._defer += 1
        self._prelude = True

    def start(self) -> None:
        """The job starts: end the prelude's deferral (a signal it caught stops the job now)."""
        if self._prelude:
            self._prelude = False
            self._defer -= 1
        if self.signum is not None:
            raise Interrupted(self.signum)

    def requested(self) -> bool:
        return self.signum is not None

    @contextlib.contextmanager
    def deferred(self) -> Iterator["JobSignals"]:
        self._defer += 1
        try:
            yield self
        finally:
            self._defer -= 1


_ACTIVE: Optional[JobSignals] = None


def job_signals() -> Optional[JobSignals]:
    """The running job's :class:`JobSignals` (None outside :func:`run_job`, e.g. in tests that
    call a job function directly: signals keep their usual meaning there)."""
    return _ACTIVE


# ---- the job ---------------------------------------------------------------------------------
def run_job(prog: str, work: Callable[[Path, list], dict], closing: Callable[[dict, Path], str]) -> Optional[dict]:
    """Run ``work(out_dir, overrides)`` in Hydra's output directory.

    The folder is claimed first (see the module's docstring: an earlier run is refused in one
    line with exit status 2 unless ``overwrite=true`` moves it aside; in a sweep its folder was
    claimed as a whole, and a job folder already holding a result is refused). A ``ValueError``
    (bad input) is one line on stderr; in a single run it exits with status 2, before any work.
    In a multirun a failing job writes ``error.json`` beside its log, is listed in the sweep
    summary, and the sweep goes on (the summary callback sets the exit status). SIGTERM / SIGINT:
    ``error.json`` with ``status: interrupted``, one line, exit status 128 + the signal's number.
    """
    global _ACTIVE
    claimed = claim(prog)
    if claimed is None:  # a sweep's job refused its folder: recorded, the sweep goes on
        return None
    out_dir, overrides, multirun = claimed
    stop = _ACTIVE = _ACTIVE or JobSignals().install()
    try:
        return _run(prog, work, closing, out_dir, overrides, multirun, stop)
    finally:
        stop.restore()
        _ACTIVE = None
        _release(out_dir)


def claim(prog: str) -> Optional[tuple[Path, list, bool]]:
    """Claim the current Hydra job's folder (see :func:`run_job`): its output folder, task
    overrides and whether it is a sweep's job. A refused folder is one line on stderr; in a single
    run it exits with status 2, in a sweep the job is recorded as refused (:func:`_refused`) and
    None is returned: the sweep's other jobs run, and the summary lists it."""
    hc = HydraConfig.get()
    out_dir = Path(hc.runtime.output_dir)
    overrides = list(hc.overrides.task)
    multirun = hc.mode == RunMode.MULTIRUN
    kind = prog.rpartition(".")[2]
    try:
        _claim_job_folder(out_dir, prog, kind, overrides, multirun, hc)
    except (FolderRefused, OSError) as exc:
        print(f"{prog}: error: {cut_line(exc, PASTE_MAX, None)}", file=sys.stderr)
        if not multirun:
            sys.exit(2)
        _release(out_dir)  # a lock this job took before the refusal: the folder (another job's) keeps none
        _refused(exc, out_dir, overrides, hc)
        return None
    _quiet_full_disk_logs()
    return out_dir, overrides, multirun


def _refused(exc: BaseException, out_dir: Path, overrides: list, hc) -> None:
    """Record a sweep's refused job: ``error.json`` (``status: refused``) in its folder if the
    folder is its own (:func:`sweep_subdir`'s ``.same-as-job<N>``), else
    ``<sweep>/refused/job<num>.json`` (the folder holds another job's run, which stays as it
    was). :func:`ur10fd.jobs.sweep.collect` lists both."""
    line = cut_line(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, PASTE_MAX, None)
    log.error("job refused: %s", line)
    record = {"status": "refused", "error": line, "overrides": overrides, "job": int(hc.job.num),
              "folder": str(_abs(out_dir))}
    try:
        if _same_as(out_dir) is not None and not _run_results(_abs(out_dir)):
            write_json(_abs(out_dir) / "error.json", record)
        else:
            where = _abs(hc.sweep.dir) / REFUSED
            where.mkdir(parents=True, exist_ok=True)
            write_json(where / f"job{int(hc.job.num)}.json", record)
    except OSError as err:  # the record cannot be written: the line above and the log still say it
        log.error("cannot record the refused job: %s", err)


def release(out_dir: Path) -> None:
    """Let go of a folder :func:`claim` took."""
    _release(out_dir)


@contextlib.contextmanager
def job_prelude() -> Iterator[JobSignals]:
    """Until :func:`run_job` or :func:`signals` starts the job, a signal waits (and then stops the
    job before its first epoch, recorded), as :class:`RunFolders` arranges for a single run: a
    launcher's task from its start (``hydra/launcher=batched``). Restored at the end if no job
    started."""
    global _ACTIVE
    own = _ACTIVE is None
    stop = _ACTIVE = _ACTIVE or JobSignals().install()
    if not stop._prelude:
        stop.prelude()
    try:
        yield stop
    finally:
        if own and _ACTIVE is stop:  # no job took it over (run_job and signals() restore it themselves)
            stop.restore()
            _ACTIVE = None


@contextlib.contextmanager
def signals() -> Iterator[JobSignals]:
    """The :class:`JobSignals` of a batch of jobs run in this process (a batched group): installed
    once, restored at the end."""
    global _ACTIVE
    stop = _ACTIVE = _ACTIVE or JobSignals().install()
    try:
        yield stop
    finally:
        stop.restore()
        _ACTIVE = None


def _claim_job_folder(out_dir: Path, prog: str, kind: str, overrides: list, multirun: bool, hc) -> None:
    global _MOVED
    if _held(out_dir):  # claimed by RunFolders.on_run_start, before Hydra wrote into it
        if _MOVED is not None:
            log.info("the earlier run of %s was moved aside to %s", out_dir, _MOVED)
            _MOVED = None
        return
    keep = [n for n in (hc.output_subdir, f"{hc.job.name}.log") if n]
    if multirun:
        first = _same_as(out_dir)
        if first is not None:
            keys = hc.job.config.override_dirname.exclude_keys
            left_out = sorted({o.split("=", 1)[0].lstrip("+~") for o in overrides} & set(keys))
            raise FolderRefused(
                f"job {hc.job.num} ({' '.join(overrides)}) is not run: its folder would be job {first}'s (their "
                f"overrides differ only in {', '.join(left_out) or 'keys'}, which the job folders' names leave out); "
                "to run both, add 'hydra.sweep.subdir=job${hydra.job.num}'")
        if not _hold(_abs(out_dir), LOCK):
            raise FolderRefused(f"{_abs(out_dir)} is in use by another running job{_by(_abs(out_dir), LOCK)}")
        found = _run_results(_abs(out_dir))
        if found:
            raise FolderRefused(f"{_abs(out_dir)} already holds a job's result ({', '.join(found)}): two jobs of "
                                "this sweep share the folder (their overrides differ only in keys left out of "
                                "hydra.job.override_dirname, such as resume or trainer.threads)")
        _remove_temps(_abs(out_dir))
        return
    overwrite = any(str(v).lower() == "true" for v in _override_values(overrides, "overwrite"))
    resume = [str(v) for v in _override_values(overrides, "resume") if v]
    dest = claim_folder(out_dir, prog, kind, overwrite, keep=keep, resume=resume)
    if dest is not None:
        log.info("the earlier run of %s was moved aside to %s", out_dir, dest)


def _run(prog, work, closing, out_dir: Path, overrides: list, multirun: bool, stop: JobSignals) -> Optional[dict]:
    try:
        stop.start()
        result = work(out_dir, overrides)
    except Interrupted as exc:
        stop.closing = True  # a third signal cannot cut the record short
        interrupted(prog, exc, out_dir, overrides)
        sys.exit(128 + exc.signum)
    except Exception as exc:  # noqa: BLE001 - the job boundary: record it, keep the sweep alive
        failed(prog, exc, out_dir, overrides, multirun)
        if not multirun:
            if disk_full(exc):
                sys.exit(1)  # said in one line: not the program's fault, no traceback
            if not isinstance(exc, ValueError) and len(str(exc)) > RECORD_MAX // 2:
                sys.exit(1)  # a traceback would repeat a message of any size: error.json keeps it (bounded)
            if not isinstance(exc, ValueError):
                raise  # not a user error: show the traceback
            sys.exit(2)
        return None
    if stop.signum is not None:
        log.warning("%s arrived after the last epoch: the run's outputs were completed",
                    signal.Signals(stop.signum).name)
    print(f"{prog}: {closing(result, out_dir)}")
    return result


# ---- bounded error lines; a full disk -------------------------------------------------------------
#: the longest one-line error the entry points print (characters, before the note of what was cut)
LINE_MAX = 400
#: the longest line of a refused command line or folder (characters): long enough for the two paths
#: of a hint (resume=..., a folder) whole, so a hint made of the user's own paths still pastes
PASTE_MAX = 2 * 4096 + LINE_MAX
#: error.json's budget for the texts of an error (characters): the message and the traceback get half each
RECORD_MAX = 64 * 1024


def cut_line(text, limit: int = LINE_MAX, full: Optional[str] = "error.json") -> str:
    """``text`` as printed: whole up to ``limit`` characters, else its first ``limit`` and
    ``... (N characters cut; the full text in <full>)`` (``full=None``: where nothing keeps it)."""
    text = str(text)
    if len(text) <= limit:
        return text
    where = f"; the full text in {full}" if full else ""
    return f"{text[:limit]}... ({len(text) - limit} characters cut{where})"


def _bounded(text: str, limit: int) -> str:
    """``text`` for error.json: whole up to ``limit`` characters, else its head and tail around
    ``... (N characters cut) ...``."""
    if len(text) <= limit:
        return text
    half = limit // 2
    return f"{text[:half]}\n... ({len(text) - 2 * half} characters cut) ...\n{text[-half:]}"


#: the errors of a write the disk had no room for
DISK_FULL = {errno.ENOSPC: "no space left on device", errno.EDQUOT: "disk quota exceeded"}


def disk_full(exc: Optional[BaseException]) -> bool:
    """Whether ``exc`` is an ``OSError`` ENOSPC or EDQUOT (a full disk, a spent quota)."""
    return isinstance(exc, OSError) and exc.errno in DISK_FULL


def _disk_full_line(prog: str, exc: OSError, out_dir: Path) -> str:
    """The one line of a job the disk stopped: the file it was writing (``exc.filename``; else the
    folder) and the resume point ``exc.resume`` (set by the training job) if there is one."""
    where = exc.filename if exc.filename else f"into {_abs(out_dir)}"
    resume = getattr(exc, "resume", None)
    last = Path(out_dir) / "checkpoints" / "last.pt"
    if resume is None and prog.endswith(".train") and last.is_file():  # e.g. a batched group's member
        resume = _abs(last)  # written whole or not at all (ur10fd.io.checkpoint.save_atomic)
    if resume is not None:
        then = f"resume with {override_arg('resume', resume)}"
    else:
        then = "run again (nothing to resume)" if prog.endswith(".train") else "run again"
    return f"{DISK_FULL[exc.errno]} writing {where}: free space and {then}"


def _handle_log_error(default, record) -> None:
    if disk_full(sys.exc_info()[1]):
        return  # a log file on a full disk: the record is lost; the job ends in its one line
    default(record)


def _quiet_full_disk_logs() -> None:
    """The job's log files (Hydra's ``<job>.log``) drop a record the disk has no room for instead
    of printing a ``--- Logging error ---`` traceback for each one; other logging errors as ever."""
    for h in logging.getLogger().handlers:
        if isinstance(h, logging.FileHandler) and not getattr(h, "_ur10fd_quiet", False):
            h.handleError = functools.partial(_handle_log_error, h.handleError)
            h._ur10fd_quiet = True


def _record(out_dir: Path, record: dict) -> bool:
    """``error.json``, best effort: a folder or disk that cannot take it is logged, never raised
    (the job's one line is its record then); returns whether it was written."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        write_json(out_dir / "error.json", record)
        return True
    except Exception as err:  # noqa: BLE001 - the failure handler never fails
        with contextlib.suppress(Exception):
            log.error("cannot write %s: %s", out_dir / "error.json", cut_line(err, full=None))
        return False


def failed(prog: str, exc: BaseException, out_dir: Path, overrides: list, multirun: bool = True) -> str:
    """``error.json`` (with the traceback) and the one line of a failed job; returns the line.

    The line is the error's first line cut to :data:`LINE_MAX` characters; ``error.json`` keeps it
    as ``error``, the whole message as ``message`` (when the line is not all of it) and the
    traceback, each within half of :data:`RECORD_MAX`. A full disk (ENOSPC, EDQUOT) is the line
    ``no space left on device writing <file>: free space and resume with resume=<last.pt>``.
    Never raises: ``error.json`` is written if the disk allows (its temporary file removed if not)."""
    try:
        if disk_full(exc):
            full = _disk_full_line(prog, exc, out_dir)
            message = f"{type(exc).__name__}: {exc}"
        else:
            message = str(exc)
            full = f"{type(exc).__name__}: {message}" if not isinstance(exc, ValueError) else message
            full = full.splitlines()[0] if full else type(exc).__name__
        one_line = cut_line(full, 3 * 4096 if disk_full(exc) else LINE_MAX)  # paths only: the hint stays whole
        record = {"status": "failed", "error": one_line}
        if disk_full(exc) or one_line != full or "\n" in message.strip():  # what the line leaves out
            record["message"] = _bounded(message, RECORD_MAX // 2)
        if disk_full(exc):
            resume = getattr(exc, "resume", None)
            record.update(resume=None if resume is None else str(resume), resume_epoch=getattr(exc, "resume_epoch", None))
        tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        record.update(overrides=[cut_line(o, 4096, None) for o in overrides], traceback=_bounded(tb, RECORD_MAX // 2))
    except Exception:  # noqa: BLE001 - an exception that cannot even be shown: its type
        one_line = type(exc).__name__
        record = {"status": "failed", "error": one_line, "overrides": list(overrides)}
    _record(Path(out_dir), record)
    print(f"{prog}: error: {one_line}", file=sys.stderr)
    with contextlib.suppress(Exception):
        log.error("job failed: %s", one_line)  # the job's log ends with why it stopped
    return one_line


def interrupted(prog: str, exc: Interrupted, out_dir: Path, overrides: list) -> None:
    """``error.json`` and the one line of an interrupted job."""
    name = signal.Signals(exc.signum).name
    if exc.epoch is None:
        where = "before the first epoch" if prog.endswith(".train") else ""
    else:
        where = f"at epoch {exc.epoch}"
    if exc.resume is not None:
        then = f"resume with {override_arg('resume', exc.resume)}"
        if exc.resume_epoch is not None and exc.resume_epoch != exc.epoch:
            then += f" (epoch {exc.resume_epoch})"
    else:
        then = "nothing to resume" if prog.endswith(".train") else "no result written"
    _record(Path(out_dir), {
        "status": "interrupted", "signal": name, "error": f"interrupted by {name}", "epoch": exc.epoch,
        "resume": None if exc.resume is None else str(exc.resume), "resume_epoch": exc.resume_epoch,
        "overrides": overrides})
    log.warning("interrupted by %s%s; %s", name, " " + where if where else "", then)
    print(f"{prog}: interrupted by {name}{' ' + where if where else ''}; {then}", file=sys.stderr)


#: Hydra's flags that print something and run no job.
_INFO_FLAGS = frozenset({"--help", "-h", "--hydra-help", "--info", "-i", "--cfg", "-c", "--shell-completion", "-sc"})


def preflight(prog: str, args: list[str], config_name: str, check: Callable[[DictConfig], None]) -> None:
    """Check the command-line overrides before Hydra starts: config-group choices, keys, types and
    ranges of every value (every value of a sweep too), then ``check`` on the composed config of
    each value. The first problem exits with status 2 and one line naming the key and what is
    allowed. ``--help``, ``--hydra-help``, ``--info`` and ``--cfg`` run no job: Hydra answers
    them without the checks (a required key such as ``checkpoint`` may be missing)."""
    info = [a for a in args if a.split("=", 1)[0] in _INFO_FLAGS]
    modes = [a for a in args if a in ("-m", "--multirun", "-r", "--run")]
    if info and modes:  # Hydra raises a traceback for this pair
        print(f"{prog}: error: {info[0]} prints the config and runs nothing: give it without {modes[0]} "
              f"(e.g. {prog.replace('ur10fd.', 'python -m ur10fd.')} {' '.join(a for a in args if a not in modes)})",
              file=sys.stderr)
        sys.exit(2)
    if info:
        return
    try:
        check_overrides(args, config_name, check)
    except ValueError as exc:
        print(f"{prog}: error: {cut_line(exc, PASTE_MAX, None)}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:  # Ctrl-C while the overrides are checked: nothing has started
        print(f"{prog}: interrupted by SIGINT before the job started", file=sys.stderr)
        sys.exit(130)
    StartupSignals(prog).install()  # until a job or a launcher takes the signals over


def _values(ov) -> list:
    from hydra.errors import HydraException

    from hydra.core.override_parser.types import Override

    try:  # a sweep's elements as plain values ('a','b' are QuotedStrings until converted)
        return [Override._convert_value(v) for v in ov.sweep_iterator()] if ov.is_sweep_override() else [ov.value()]
    except HydraException as exc:  # e.g. interval(50,800): a sweeper's search space, not a list of values
        raise ValueError(f"{ov.input_line}: {str(exc).splitlines()[0]} (ur10fd checks sweeps of listed values: "
                         "freq=50,200,800)") from None


def _text(key: str, value) -> str:
    from hydra.core.override_parser.types import Override

    return f"{key}={Override._get_value_element_as_str(value)}"


def check_overrides(args: list[str], config_name: str, check: Optional[Callable[[DictConfig], None]] = None) -> None:
    """Raise a one-line ``ValueError`` for the first override of ``args`` that the config
    ``config_name`` does not allow (see :func:`preflight`)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    from ur10fd.resources import conf_dir

    root = conf_dir()
    groups = {p.name: sorted(f.stem for f in p.glob("*.yaml")) for p in root.iterdir() if p.is_dir()}
    texts = [a for a in args if not a.startswith("-") and ("=" in a or a.startswith("~"))]
    parser = OverridesParser.create()
    parsed = []
    for text in texts:
        try:
            parsed.append(parser.parse_override(text))
        except HydraException as exc:
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
            reason = next((ln for ln in lines[1:] if not ln.startswith("See ")), lines[0] if lines else "")
            raise ValueError(_unquoted_hint(text, reason) or f"{text}: {reason}") from None
    launchers = sorted({f.stem for f in (root / "hydra" / "launcher").glob("*.yaml")}
                       | {"basic", "batched", "joblib", "submitit_local", "submitit_slurm"})
    multirun = any(a in ("-m", "--multirun") for a in args)
    for ov in parsed:
        raw = ov.input_line.partition("=")[2]
        if ov.is_sweep_override() and "," in raw and os.path.exists(raw):  # a path with ',' read as a sweep
            raise ValueError(f"{ov.input_line}: Hydra reads ',' in an unquoted value as a sweep of values; this is one "
                             f"path: quote it, {override_arg(ov.key_or_group, raw)}")
        if ov.is_delete():
            raise ValueError(f"{ov.input_line} is not allowed: the config has a fixed set of keys (set {ov.key_or_group}=... "
                             "to change a value)")
        if ov.is_sweep_override() and not multirun and not ov.key_or_group.startswith("hydra"):
            raise ValueError(f"{ov.input_line} is a sweep: run it with -m (python -m ur10fd.<entry> -m {ov.input_line})")
    group_ovs, key_ovs = [], []
    for ov in parsed:
        key = ov.key_or_group
        if key == "hydra/launcher":
            for v in _values(ov):
                if v not in launchers:
                    raise ValueError(f"hydra/launcher={v} is not allowed: must be one of {', '.join(launchers)}")
            continue
        if key.startswith("hydra") or ov.is_delete():
            continue
        if ov.is_add():
            raise ValueError(f"+{key} is not allowed: the config has a fixed set of keys (write {key}=... for a "
                             "key it has; `python -m ... --cfg job` lists them)")
        if key in groups:
            for v in _values(ov):
                if v not in groups[key] and not (key == "experiment" and v is None):
                    raise ValueError(f"{key}={v} is not allowed: must be one of {', '.join(groups[key])}")
            group_ovs.append(ov)
        else:
            key_ovs.append(ov)
    first = {ov.key_or_group: _text(ov.key_or_group, _values(ov)[0]) for ov in group_ovs + key_ovs}
    base = _base_config(config_name, tuple(first[ov.key_or_group] for ov in group_ovs))
    for ov in key_ovs:
        _check_key(base, ov.key_or_group, _values(ov))
    # every value of every override, the others at their first value, composed and checked whole:
    # Hydra composes once per choice of the config groups; a plain key's value is set on a copy of
    # that (as Hydra applies it, after the defaults), so a long sweep of seeds costs no compositions
    firsts = {ov.key_or_group: _values(ov)[0] for ov in key_ovs}
    runs = [(tuple(first[ov.key_or_group] for ov in group_ovs), firsts)]
    for ov in group_ovs:
        for v in _values(ov)[1:]:
            runs.append((tuple(_text(o.key_or_group, v) if o is ov else first[o.key_or_group] for o in group_ovs),
                         firsts))
    for ov in key_ovs:
        for v in _values(ov)[1:]:
            runs.append((runs[0][0], {**firsts, ov.key_or_group: v}))
    for group_texts, keys in runs:
        cfg = _base_config(config_name, group_texts).copy()
        try:
            for key, v in keys.items():
                OmegaConf.update(cfg, key, v, merge=True)
        except Exception as exc:  # noqa: BLE001 - as a composition's error: one line naming the overrides
            texts = [*group_texts, *(_text(k, v) for k, v in keys.items())]
            raise ValueError(f"{' '.join(texts)}: {str(exc).splitlines()[0]}") from None
        if check is not None:
            check(cfg)


@functools.lru_cache(maxsize=32)
def _base_config(config_name: str, group_overrides: tuple[str, ...]) -> DictConfig:
    """The config the key overrides are checked against (composed once per group choice)."""
    from ur10fd.config.compose import compose_config

    return _compose(compose_config, config_name, list(group_overrides))


def _compose(compose_config, config_name: str, overrides: list[str]) -> DictConfig:
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        return compose_config(config_name, overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        cause = exc.__cause__ or exc
        raise ValueError(f"{' '.join(overrides)}: {str(cause).splitlines()[0]}") from None


def _check_key(base: DictConfig, key: str, values: list) -> None:
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from ur10fd.config.schema import check_value

    parent, _, leaf = key.rpartition(".")
    node = OmegaConf.select(base, parent) if parent else base
    if not OmegaConf.is_dict(node) or leaf not in node.keys():
        known = ", ".join(sorted(k for k in node.keys() if k != "hydra")) if OmegaConf.is_dict(node) else ""
        raise ValueError(f"unknown key {key!r}; allowed{' under ' + parent if parent else ''}: {known}")
    for v in values:
        trial = base.copy()
        try:
            OmegaConf.update(trial, key, v, merge=True)
            value = OmegaConf.select(trial, key)
        except OmegaConfBaseException as exc:
            raise ValueError(f"{key}={v!r} is not allowed: {str(exc).splitlines()[0]}") from None
        check_value(key, value)
