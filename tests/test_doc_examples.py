"""Every example of the README and docs/ runs as written (issue 21, item 2).

The test reads every fenced ``bash`` and ``python`` block of ``README.md`` and ``docs/*.md`` and
runs each shell command, and each Python block, in a fresh temporary folder (its working
directory) with this interpreter, one at a time. A stale path, a renamed key or a changed flag
fails the example that shows it, named by ``file:line``.

What the test changes, and nothing else:

* **Placeholders** (:data:`PLACEHOLDERS`): text that stands for something you have, such as
  ``outputs/.../checkpoints/best.pt`` or ``PATH/gru.pt``, is replaced by a file the test made
  first. **Input files** (:data:`INPUT_FILES`) that an example names, such as ``run.csv`` or
  ``rosbag2_dir``, are made in the example's folder under that name, so the command runs verbatim.
  Files of the repository an example reads by a relative path (:data:`REPO_FILES`) are copied from
  the repository to the same path, so a moved file fails.
* **The interpreter**: ``python`` or ``.venv/bin/python`` at the start of a command is this
  interpreter (the repository's ``.venv``).
* **Cost-limiting overrides** (:func:`cost_overrides`), appended at the end of a command (a later
  Hydra override wins): ``ur10fd.train`` gets ``trainer.max_epochs=1`` (a resume: the tiny run's
  epochs + 1), ``trainer.figures=false trainer.tensorboard=false`` and, with
  ``data.source=on_the_fly``, ``data.batches_per_epoch=2``; ``ur10fd.evaluate`` gets
  ``figures=false`` and, on a named held-out test set, ``test_motions=1``; ``ur10fd.bench`` gets
  ``--quick`` and, without ``--sections``, ``--sections fk``; the monitor gets nothing. They change
  how long a command takes, not which keys, flags, files or models it shows. Runs land in the
  example's own folder (its working directory), so no ``hydra.run.dir`` is needed. Each failure
  message prints the exact argv that ran (``pytest -rP`` prints it for passes too).
* **Run folders**: a placeholder is filled whatever its form, so a folder an example names
  (``resume=outputs/train/<date>/<time>-<id>/...``, ``tensorboard --logdir multirun/...``), run or
  not, is checked apart to have the form of the folders the examples' runs made.
* **Names a Python block assumes** (:data:`ASSUMED_NAMES`), such as ``q_cmd`` and ``pose``: a
  preamble, marked as the test's, is put before the block, defining only the names the block uses
  without defining them.

Not run, each with its reason (:data:`SKIPPED_COMMANDS`): ``make`` targets (they build the
repository's own ``.venv`` or run the suite), ``tensorboard`` (it serves until killed), a SLURM
sweep (it needs a cluster) and ``bash experiments/*.sh`` (hours). A block opts out with a comment
line ``# doc-example: skip (reason)``; a command that is documented as a refusal ends with the
comment ``# doc-example: refused`` and must exit 2 with one line on stderr. A command identical
to an earlier one (after placeholders are filled) is not run twice. Blocks in other languages
(``mermaid``, output listings) and lines starting with ``#`` (comments and quoted output) are not
commands; an ``export NAME=value`` line is not an example either: the block's later commands run
with that variable set.
"""

from __future__ import annotations

import ast
import builtins
import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
TIMEOUT_S = 600
SKIP_MARK = re.compile(r"^\s*#\s*doc-example:\s*skip\s*(.*)$")
REFUSED_MARK = "doc-example: refused"


# --------------------------------------------------------------------------------------------
# Extracting the examples
# --------------------------------------------------------------------------------------------
@dataclass
class Example:
    page: str  # e.g. docs/monitor.md
    line: int  # 1-based line of the command (bash) or of the block's first line (python)
    kind: str  # bash | python
    text: str  # one command (continuations joined) or the whole Python block
    skip: Optional[str] = None  # why it is not run
    refused: bool = False  # documented as a refusal: exit 2, one line
    env: dict = field(default_factory=dict)  # the block's `export NAME=value` lines before it

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"


def _blocks(text: str):
    """(language, first line number, lines) of each fenced block of a page's ``text``."""
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r"^\s*```(\S*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not re.match(r"^\s*```\s*$", lines[j]):
            j += 1
        yield m.group(1).lower(), i + 2, lines[i + 1:j]
        i = j + 1


def _strip_comment(command: str) -> tuple[str, str]:
    """The command without its trailing ``# comment`` (outside quotes), and the comment."""
    quote = None
    for k, ch in enumerate(command):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (k == 0 or command[k - 1].isspace()):
            return command[:k].rstrip(), command[k + 1:].strip()
    return command.rstrip(), ""


def _commands(first_line: int, lines: list[str]):
    """(line number, command, trailing comment) of each shell command of a block; backslash
    continuations are joined, comment lines and blank lines skipped."""
    k = 0
    while k < len(lines):
        start, text = k, lines[k]
        while text.rstrip().endswith("\\") and k + 1 < len(lines):
            k += 1
            text = text.rstrip()[:-1].rstrip() + " " + lines[k].strip()
        k += 1
        if not text.strip() or text.lstrip().startswith("#"):
            continue
        command, comment = _strip_comment(text.strip())
        yield first_line + start, command, comment


def examples_of(page: str, text: str) -> list[Example]:
    """The examples of one page (``page``: its name in the ids)."""
    out = []
    for lang, first, lines in _blocks(text):
        if lang not in ("bash", "sh", "shell", "console", "python", "py"):
            continue  # mermaid, output listings, file trees
        opt_out = next((m.group(1).strip(" ()") or "opted out" for m in map(SKIP_MARK.match, lines) if m), None)
        if lang in ("python", "py"):
            out.append(Example(page, first, "python", "\n".join(lines), skip=opt_out))
            continue
        env: dict = {}
        for line, command, comment in _commands(first, lines):
            m = re.fullmatch(r"export\s+(\w+)=(\S*)", command)
            if m:  # not an example: the block's later commands run with it
                env[m.group(1)] = shlex.split(m.group(2))[0] if m.group(2) else ""
                continue
            ex = Example(page, line, "bash", command, skip=opt_out, refused=REFUSED_MARK in comment, env=dict(env))
            if ex.skip is None:
                ex.skip = next((why for pat, why in SKIPPED_COMMANDS if re.search(pat, command)), None)
            out.append(ex)
    return out


def collect(pages=PAGES) -> list[Example]:
    out = [ex for page in pages for ex in examples_of(page.relative_to(REPO).as_posix(), page.read_text())]
    seen: dict[str, str] = {}
    for ex in out:  # the same command twice: run once
        if ex.kind == "bash" and ex.skip is None:
            try:
                key = " ".join(fill_placeholders(ex.text, None))
            except ValueError:  # unbalanced quotes: the test of this example says so
                continue
            if key in seen:
                ex.skip = f"the same command as {seen[key]}"
            else:
                seen[key] = ex.id
    return out


#: Commands not run, by pattern, and why.
SKIPPED_COMMANDS = [
    (r"^make\b", "a make target: builds the repository's own .venv, runs the suite or the full benchmark "
                 "(the python -m commands it wraps are examples of their own)"),
    (r"^tensorboard\b", "tensorboard serves until it is killed"),
    (r"hydra/launcher=slurm", "needs a SLURM cluster"),
    (r"^bash\s+experiments/", "an experiment script: hours of training"),
]


# --------------------------------------------------------------------------------------------
# Placeholders, input files, cost limits
# --------------------------------------------------------------------------------------------
TINY_EPOCHS = 3  # tests/conftest.py's tiny_checkpoint: a finished 3-epoch run at 50 Hz
STUDY_START = "[0,-90,90,0,0,0]"  # the study's path (ur10fd.sim.trajectory.SEED_START_DEG / SEED_END_DEG)
STUDY_END = "[30,-120,130,-30,40,30]"

#: Text that stands for something the reader has (a regular expression) -> what fills it
#: ({name}: a file :class:`Made` makes). Applied in this order.
PLACEHOLDERS = [
    # a training run's folder, as a run names it (outputs/[train/]<date>/<time>-<id>/) or elided
    (r"outputs/(?:[a-z]+/)?\d{4}-\d\d-\d\d/[0-9][\w-]*/", "{tiny_run}/"),
    (r"outputs/\.\.\./", "{tiny_run}/"),
    (r"PATH/gru(?:/best)?\.pt", "{gru}"),  # a GRU checkpoint: docs/models.md's model=gru ... command
    (r"PATH/multi(?:/best)?\.pt", "{multi}"),  # a task=fault_multilabel fault=multi one: docs/models.md
    (r"checkpoint=PATH\b", "checkpoint={tiny_run}/checkpoints/best.pt"),  # any checkpoint
    (r"trajectory\.start_deg=\[\.\.\.\]", f"trajectory.start_deg={STUDY_START}"),  # one value per joint
    (r"trajectory\.end_deg=\[\.\.\.\]", f"trajectory.end_deg={STUDY_END}"),
    (r"\bRUNS_DIR\b", "{runs_dir}"),  # a folder with runs below it
    (r"(?<![\w.])/tmp/bench\.json", "tmp/bench.json"),  # kept inside the example's folder
]


def substitute(text: str, made: Optional["Made"]) -> str:
    """``text`` with its placeholders filled (``made`` None: by ``{name}``, for comparing commands)."""
    for pattern, fill in PLACEHOLDERS:
        if re.search(pattern, text):
            value = fill if made is None else re.sub(r"\{(\w+)\}", lambda m: str(made.path(m.group(1))), fill)
            text = re.sub(pattern, lambda _: value, text)
    return text


#: Input files an example names -> what the test writes under that name in the example's folder.
INPUT_FILES = {
    "run.csv": "a ur_rtde log (commas): the study's path at 200 Hz, joint 3 0.5 deg from t = 2 s (simulate_log)",
    "robot_data.csv": "the same log as UR's RTDE client record.py writes it (spaces)",
    "rosbag2_dir": "a ROS 2 bag (sqlite3, /joint_states and /tf): the study's path at 200 Hz, joint 3 0.5 deg "
                   "from t = 1 s (simulate_bag)",
    "rosbag2_2024_05_01": "the same bag",
    "my_arm.urdf": "ROS-Industrial's UR10 URDF (tests/data/ur10_robot.urdf): base_link -> tool0",
    "my_robot_calibration.yaml": "a UR10e's factory calibration (draw_true_arm('ur10e').write)",
    "diagnoser.torchscript.pt": "python -m ur10fd.export checkpoint=study's TorchScript file",
    "diagnoser.onnx": "python -m ur10fd.export checkpoint=study's ONNX file",
}

#: Files of the repository an example reads by a relative path: copied to the same path.
REPO_FILES = ["tests/data/ur10_robot.urdf"]


def _python_argv0(word: str) -> bool:
    return word in ("python", "python3", ".venv/bin/python", ".venv/bin/python3")


def fill_placeholders(command: str, made: Optional["Made"]) -> list[str]:
    """The argv of ``command`` with its placeholders filled (``made`` None: left as names, for
    comparing commands)."""
    argv = shlex.split(substitute(command, made))
    if argv and _python_argv0(argv[0]):
        argv[0] = sys.executable
    return argv


def cost_overrides(argv: list[str]) -> list[str]:
    """What is appended to a command to keep it short (and only that)."""
    if len(argv) < 3 or argv[1] != "-m":
        return []
    module, args = argv[2], argv[3:]
    if module == "ur10fd.train":
        # one epoch (a resume continues the tiny run by one), no figures, no TensorBoard events
        epochs = TINY_EPOCHS + 1 if any(a.startswith("resume=") for a in args) else 1
        fresh = ["data.batches_per_epoch=2"] if "data.source=on_the_fly" in args else []  # of 20 drawn batches
        return [f"trainer.max_epochs={epochs}", "trainer.figures=false", "trainer.tensorboard=false", *fresh]
    if module == "ur10fd.evaluate":
        extra = ["test_motions=1"] if any(a.startswith("test_set=heldout") or a.startswith("test_set=shifted")
                                          for a in args) else []
        return ["figures=false", *extra]
    if module == "ur10fd.bench":
        extra = [] if "--quick" in args else ["--quick"]
        return extra + ([] if any(a.startswith("--sections") for a in args) else ["--sections", "fk"])
    return []


@dataclass
class Made:
    """The files the placeholders stand for, made once per session."""

    root: Path
    tiny_run: Path  # a TINY_EPOCHS-epoch 50 Hz training run (tests/conftest.py's tiny_checkpoint)
    _cache: dict = field(default_factory=dict)

    def path(self, name: str) -> Path:
        """A placeholder's file (made on first use)."""
        return {"tiny_run": lambda: self.tiny_run, "gru": lambda: self.gru, "multi": lambda: self.multi,
                "runs_dir": lambda: self.runs_dir}[name]()

    @property
    def runs_dir(self) -> Path:  # a folder with a run below it (python -m ur10fd.report RUNS_DIR)
        return self._once("runs_dir", lambda: shutil.copytree(self.tiny_run, self.root / "runs" / "tiny").parent)

    def _once(self, name, make):
        if name not in self._cache:
            self._cache[name] = make()
        return self._cache[name]

    @property
    def gru(self) -> Path:
        return self._once("gru", lambda: _train(self.root / "gru", [
            "model=gru", "data.window=50", "trajectory=random", "features=residual", "freq=125",
            "data.source=on_the_fly", "data.batches_per_epoch=2"]))

    @property
    def multi(self) -> Path:
        return self._once("multi", lambda: _train(self.root / "multi", [
            "task=fault_multilabel", "fault=multi", "trajectory=random", "features=residual", "freq=125"]))

    def input_file(self, name: str) -> Path:
        """The shared copy of an input file (:data:`INPUT_FILES`)."""
        return self._once(name, lambda: _make_input(self, name))


def _train(out: Path, overrides: list[str]) -> Path:
    from hydra import compose, initialize_config_dir

    from ur10fd import jobs
    from ur10fd.config.schema import register_schema
    from ur10fd.resources import conf_dir

    register_schema()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="train", overrides=[*overrides, "trainer.max_epochs=1", "trainer.figures=false",
                                                      "trainer.tensorboard=false", "trainer.progress=none"])
    jobs.train(cfg, out)
    return out / "checkpoints" / "best.pt"


def _make_input(made: Made, name: str) -> Path:
    from ur10fd import FaultSpec, make_trajectory
    from ur10fd.learn.data import default_robot
    from ur10fd.sim.plant import Plant

    d = made.root / "inputs"
    d.mkdir(exist_ok=True)
    if name in ("run.csv", "robot_data.csv"):
        from ur10fd.io.robot_log import simulate_log

        plant = Plant(default_robot(), FaultSpec(offset_deg=0.5, onset_s=2.0))
        return simulate_log(d / name, plant, make_trajectory("linear"), 200, 3,
                            delimiter="comma" if name == "run.csv" else "space")
    if name in ("rosbag2_dir", "rosbag2_2024_05_01"):
        from ur10fd.io.rosbag import simulate_bag

        plant = Plant(default_robot(), FaultSpec(offset_deg=0.5, onset_s=1.0))
        if name == "rosbag2_2024_05_01":
            return made.input_file("rosbag2_dir")
        # /joint_states and /tf (base -> tool0_controller), as ur_robot_driver's bag has them
        return simulate_bag(d / "rosbag", plant, make_trajectory("linear"), 200, 3, pose_type="TFMessage")
    if name == "my_arm.urdf":
        return shutil.copy(REPO / "tests" / "data" / "ur10_robot.urdf", d / name)
    if name == "my_robot_calibration.yaml":
        from ur10fd.sim.calibration import draw_true_arm

        return draw_true_arm("ur10e").write(d / name)
    if name in ("diagnoser.torchscript.pt", "diagnoser.onnx"):
        from ur10fd.jobs.exporting import export

        if not (d / "export" / name).is_file():
            export("study", d / "export")
        return d / "export" / name
    raise KeyError(name)


def prepare_folder(folder: Path, text: str, made: Made, also: Sequence[str] = ()) -> None:
    """Make the input files ``text`` names (and those in ``also``) under those names in ``folder``,
    and copy the repository files it names to the same paths."""
    words = set(re.findall(r"[\w.\-/]+", text))
    for name in INPUT_FILES:
        if name in words or name in also:
            src = made.input_file(name)
            (shutil.copytree if src.is_dir() else shutil.copy)(src, folder / name)
    for rel in REPO_FILES:
        if rel in text:
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(REPO / rel, folder / rel)  # a moved file fails here
    if "/tmp/bench.json" in text:
        (folder / "tmp").mkdir(exist_ok=True)


# --------------------------------------------------------------------------------------------
# Python blocks: the names a block assumes
# --------------------------------------------------------------------------------------------
_LOG = 'from ur10fd.io.robot_log import read_log\n_log = read_log("run.csv")  # INPUT_FILES["run.csv"]\n'
#: name -> (the lines that define it, input files they read). Only the names a block uses without
#: defining them are put in its preamble.
ASSUMED_NAMES = {
    "q_cmd": (_LOG + "q_cmd = _log.q_cmd_rad  # (N, 6) commanded joints, rad\n", ["run.csv"]),
    "pose": (_LOG + "pose = _log.pose  # (N, 4, 4) measured tool poses, m\n", ["run.csv"]),
    "t_s": (_LOG + "t_s = _log.t_s  # (N,) s\n", ["run.csv"]),
    "d": ('from ur10fd import load_diagnoser\nd = load_diagnoser("workspace")  # as the block before it\n', []),
    "features": ("import torch\nfrom ur10fd import seed_dataset\n"
                 "features = torch.as_tensor(seed_dataset(200, 0.5)[0])  # (7000, 6) float64 raw pose features\n",
                 ["diagnoser.torchscript.pt", "diagnoser.onnx"]),
}
PREAMBLE_START = "# ---- test_doc_examples preamble: names the example assumes (not part of the example) ----"
PREAMBLE_END = "# ---- the example, as written ----"


def free_names(source: str) -> list[str]:
    """Names ``source`` reads but never binds (nor imports), builtins left out, in first-use order."""
    tree = ast.parse(source)
    bound, used = set(dir(builtins)), []
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
            bound.add(node.id)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            bound.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            bound.add(node.name)
        elif isinstance(node, ast.arg):
            bound.add(node.arg)
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load) and node.id not in bound | set(used):
            used.append(node.id)
    return used


def preamble(source: str) -> tuple[str, list[str]]:
    names = [n for n in free_names(source) if n in ASSUMED_NAMES]
    lines, files, seen = [], [], set()
    for n in names:
        code, needs = ASSUMED_NAMES[n]
        for line in code.splitlines():
            if line not in seen:
                seen.add(line)
                lines.append(line)
        files += needs
    if not lines:
        return "", files
    return "\n".join([PREAMBLE_START, *lines, PREAMBLE_END, ""]), files


# --------------------------------------------------------------------------------------------
# The test
# --------------------------------------------------------------------------------------------
EXAMPLES = collect()


@pytest.fixture(scope="module")
def made(tmp_path_factory, tiny_checkpoint):
    return Made(tmp_path_factory.mktemp("doc_example_inputs"), tiny_checkpoint.parent.parent)


def _env():
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
    env.pop("PYTHONPATH", None)
    return env


def _report(argv, r) -> str:
    return (f"\n$ {shlex.join(argv)}\n(exit {r.returncode})\n--- stdout (tail) ---\n{r.stdout[-3000:]}"
            f"\n--- stderr (tail) ---\n{r.stderr[-3000:]}")


#: A run's (a sweep's) folder as an example names it: outputs/train/2026-12-12/10-00-00-123456-a1b2c3
RUN_FOLDER = re.compile(r"\b(?:outputs|multirun)/(?:[\w.-]+/)*?\d{4}-\d\d-\d\d/\d\d-\d\d-\d\d[\w-]*")
RUN_TIME = re.compile(r"\d\d-\d\d-\d\d[\w-]*")
#: The forms of the run folders the examples made (filled as they run).
OBSERVED_FOLDERS: set[str] = set()


def folder_form(path: str) -> str:
    """A run folder's form: its digits and hex digits as 0 (outputs/tr0in/0000-00-00/00-00-00-000000-000000)."""
    return re.sub(r"[0-9a-f]", "0", path)


@pytest.mark.parametrize("ex", EXAMPLES, ids=[e.id for e in EXAMPLES])
def test_doc_example_runs(ex: Example, made: Made, tmp_path: Path):
    if ex.skip:
        pytest.skip(ex.skip)
    env = {**_env(), **ex.env}
    if ex.kind == "python":
        pre, needs = preamble(ex.text)
        source = substitute(ex.text, made)
        prepare_folder(tmp_path, ex.text, made, also=needs)
        script = tmp_path / "example.py"
        script.write_text(pre + source + "\n")
        argv = [sys.executable, script.name]
    else:
        argv = fill_placeholders(ex.text, made)
        prepare_folder(tmp_path, ex.text, made)
        argv += cost_overrides(argv)
    r = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=TIMEOUT_S)
    print(_report(argv, r))  # shown by pytest -rP
    for top in ("outputs", "multirun"):  # the run folders it made, for the test below
        OBSERVED_FOLDERS.update(folder_form(d.relative_to(tmp_path).as_posix()) for d in (tmp_path / top).rglob("*")
                                if d.is_dir() and RUN_TIME.fullmatch(d.name))
    if ex.refused:
        lines = [x for x in r.stderr.splitlines() if x.strip()]
        assert r.returncode == 2 and len(lines) == 1, f"{ex.id} is documented as a refusal{_report(argv, r)}"
    else:
        shown = f"\n--- {script.name} ---\n{script.read_text()}" if ex.kind == "python" else ""
        assert r.returncode == 0, f"{ex.id} failed{shown}{_report(argv, r)}"


def test_run_folders_named_as_runs_make_them():
    """A run folder an example names, run or not (``resume=``, ``tensorboard --logdir``), has the
    form of the folders the examples' runs made above (a placeholder is filled, so the form is
    checked here)."""
    named = {(ex.id, m.group(0)) for ex in EXAMPLES for m in RUN_FOLDER.finditer(ex.text)}
    if not named:
        pytest.skip("no example names a run folder")
    for top in ("outputs", "multirun"):
        made_here = {f for f in OBSERVED_FOLDERS if f.startswith(top + "/")}
        if not made_here:
            continue  # only part of the examples ran (-k)
        for where, path in sorted(named):
            if path.startswith(top + "/"):
                assert folder_form(path) in made_here, (f"{where} names {path}, a form no run makes; runs make "
                                                        f"{sorted(made_here)}")


def test_examples_found():
    """The pages hold commands and Python blocks, each with its own id."""
    kinds = {e.kind for e in EXAMPLES}
    assert kinds == {"bash", "python"} and len(EXAMPLES) >= 40
    assert len({e.id for e in EXAMPLES}) == len(EXAMPLES)


PAGE = """# a page
```mermaid
flowchart LR
```
```bash
python -m ur10fd.monitor checkpoint=study joint=3   # a comment with a 'quote
# ur10fd.monitor: an output line, quoted
export UR10FD_X=1
python -m ur10fd.train -m freq=50,200 \\
    'joint=[2,5]'   # continued
python -m ur10fd.train freq=-5   # doc-example: refused
make bench
```
```python
# doc-example: skip (needs a display)
print(q_cmd)
```
```
an output listing
```
"""


def test_extraction_rules():
    ex = examples_of("p.md", PAGE)
    assert [(e.id, e.kind, e.text, e.skip is None, e.refused, e.env) for e in ex[:3]] == [
        ("p.md:6", "bash", "python -m ur10fd.monitor checkpoint=study joint=3", True, False, {}),
        ("p.md:9", "bash", "python -m ur10fd.train -m freq=50,200 'joint=[2,5]'", True, False, {"UR10FD_X": "1"}),
        ("p.md:11", "bash", "python -m ur10fd.train freq=-5", True, True, {"UR10FD_X": "1"}),
    ]
    assert ex[3].text == "make bench" and ex[3].skip.startswith("a make target")
    assert (ex[4].id, ex[4].kind, ex[4].skip) == ("p.md:15", "python", "needs a display")
    assert len(ex) == 5
    assert fill_placeholders(ex[1].text, None)[-1] == "joint=[2,5]"
    assert substitute("checkpoint=PATH/gru.pt checkpoint=PATH x=outputs/train/2026-12-12/10-00-00-1-a/c", None) == \
        "checkpoint={gru} checkpoint={tiny_run}/checkpoints/best.pt x={tiny_run}/c"
    assert free_names("import torch\nx = torch.zeros(3)\nprint(x, q_cmd, d.robot)") == ["q_cmd", "d"]
    assert cost_overrides([sys.executable, "-m", "ur10fd.monitor", "checkpoint=study"]) == []
