"""Hardening, second round (issue 23): D9 error lines bounded, D18 a full disk during training,
D19 exported files carry a digest, D20 the exported TorchScript answers without grad.

- D9: a bag whose ``frame_id`` is 1 MB (the probe's was 50 MB) stops the monitor with one line of
  at most a few hundred characters that says where the full text is, and an ``error.json`` that is
  bounded too; :func:`ur10fd.jobs.entry.failed` and ``preflight`` cut their lines the same way; a
  huge error that is not a ValueError is one line too (its traceback, bounded, in ``error.json``).
- D18: the disk fills during a training job run in this process (``ur10fd.train.main``). Writes
  under the run folder go to ``/dev/full`` from a chosen moment on (the file is made, its data
  cannot be written: ENOSPC, as on a full disk), or ``torch.save`` raises ENOSPC / EDQUOT. The job
  ends in one line naming the file and the resume point, no traceback, exit status 1; the folder is
  as after a kill (``last.pt`` whole, no temporary file, no partial figure); the hinted resume
  completes the run once there is space; ``error.json`` is written where the disk allows it.
- D19: ``export.json`` holds each exported file's SHA-256; the project's loaders of the files
  (:func:`ur10fd.io.export.load_torchscript`, :func:`~ur10fd.io.export.onnx_session`, the export's
  own check) refuse a file that differs in one bit, in one line naming it and both digests; an
  exported file given as ``checkpoint=`` is refused naming the checkpoint it was exported from.
- D20: the TorchScript file's outputs do not require grad (``.numpy()`` works outside
  ``torch.no_grad()``), and exporting leaves the diagnoser's own model as it was.

Tiny configs (50 Hz, a few epochs, no TensorBoard) keep the file under ~40 s."""

import builtins
import errno
import hashlib
import io
import json
import logging
import os
import shlex
import shutil
from pathlib import Path

import pytest
import torch

from ur10fd.config.schema import register_schema
from ur10fd.io import checkpoint
from ur10fd.jobs import entry

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")  # torch.jit is deprecated in torch 2.13

from entry_points import main_in_process  # noqa: E402

register_schema()

#: a tiny training job: 50 Hz, a checkpoint every epoch, no early stop, no TensorBoard, no figures
TINY = ["freq=50", "trainer.max_epochs=4", "trainer.patience=100", "trainer.checkpoint_every=1",
        "trainer.figures=false", "trainer.tensorboard=false", "trainer.progress=none"]


def error_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ": error: " in ln]


def temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


# ---- D9: error lines are bounded ---------------------------------------------------------------
def test_d9_a_megabyte_frame_id_gives_one_short_line_and_a_bounded_error_json(tmp_path, robot):
    from ur10fd.io.rosbag import DEFAULT_POSE_TOPICS, simulate_bag
    from ur10fd.sim.faults import FaultSpec
    from ur10fd.sim.plant import Plant
    from ur10fd.sim.trajectory import make_trajectory

    frame = "f" * 1_000_000
    bag = simulate_bag(tmp_path / "bag", Plant(robot, FaultSpec(offset_deg=0.5)),
                       make_trajectory("linear", duration_s=0.06), 50, 3, pose_type="PoseStamped", parent_frame=frame)
    run = tmp_path / "run"
    code, out, err = main_in_process("ur10fd.monitor", [
        "checkpoint=study", f"log={bag}", f"recording.bag.pose_topic={DEFAULT_POSE_TOPICS['PoseStamped']}",
        "scopes=false", f"hydra.run.dir={run}"])
    assert code == 2, err[:2000]
    assert len(err) < 2000, f"{len(err)} characters on stderr"
    (line,) = error_lines(err)
    assert "is not recording.bag.parent_frame='base'" not in line  # cut inside the frame's name
    assert line.startswith("ur10fd.monitor: error: ") and "frame 'fff" in line
    assert line.endswith("characters cut; the full text in error.json)") and len(line) <= 600
    cut = int(line.rsplit("... (", 1)[1].split()[0])
    record = json.loads((run / "error.json").read_text())
    assert (run / "error.json").stat().st_size <= entry.RECORD_MAX + 16 * 1024
    assert record["status"] == "failed" and record["error"] == line.split(": error: ", 1)[1]
    kept = line.split(": error: ", 1)[1].rsplit("... (", 1)[0]
    assert record["message"].startswith(kept) and len(kept) + cut > len(frame)
    assert "characters cut" in record["message"] and len(record["message"]) <= entry.RECORD_MAX // 2 + 200


def test_d9_failed_and_preflight_cut_their_lines(tmp_path, capsys):
    from ur10fd.config.schema import validate

    exc = RuntimeError("x" * 300_000 + "\nthe second line")
    line = entry.failed("ur10fd.test", exc, tmp_path / "job", ["seed=1"])
    printed = capsys.readouterr().err.strip()
    assert printed == f"ur10fd.test: error: {line}" and len(line) <= 500
    assert line.startswith("RuntimeError: xxx") and line.endswith(
        f"... ({len('RuntimeError: ') + 300_000 - entry.LINE_MAX} characters cut; the full text in error.json)")
    size = (tmp_path / "job" / "error.json").stat().st_size
    record = json.loads((tmp_path / "job" / "error.json").read_text())
    assert size <= entry.RECORD_MAX + 16 * 1024 and len(record["traceback"]) <= entry.RECORD_MAX // 2 + 200
    assert record["message"].startswith("xxx") and record["message"].endswith("the second line")
    # a short error is left whole, and error.json has no second copy of it
    assert entry.failed("ur10fd.test", ValueError("bad value"), tmp_path / "short", []) == "bad value"
    assert "message" not in json.loads((tmp_path / "short" / "error.json").read_text())
    capsys.readouterr()
    with pytest.raises(SystemExit) as stop:
        entry.preflight("ur10fd.train", ["seed=" + "7x" * 100_000], "train", validate)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    # the user's own command line: long enough for two whole paths (a hint still pastes), never more
    assert err.startswith("ur10fd.train: error: seed=") and len(err) <= entry.PASTE_MAX + 100
    assert err.endswith("characters cut)")


def test_d9_a_huge_non_value_error_is_one_line_without_a_traceback(tmp_path, monkeypatch):
    """A job's error that is not a ValueError shows its traceback, but not one that would repeat
    a message of any size: the line says where the (bounded) text is."""
    from ur10fd.jobs import training

    def broken(cfg):
        raise RuntimeError("y" * 200_000)

    monkeypatch.setattr(training, "build_scenario", broken)
    code, out, err = main_in_process("ur10fd.train", TINY + [f"hydra.run.dir={tmp_path / 'run'}"])
    assert code == 1 and len(err) < 2000 and "Traceback" not in err, err[:2000]
    (line,) = error_lines(err)
    assert line.startswith("ur10fd.train: error: RuntimeError: yyy") and line.endswith("the full text in error.json)")
    record = json.loads((tmp_path / "run" / "error.json").read_text())
    assert "RuntimeError" in record["traceback"] and len(record["traceback"]) <= entry.RECORD_MAX // 2 + 200


# ---- D18: a full disk during training -----------------------------------------------------------
class FullDisk:
    """Once ``on``: every file opened for writing under ``root`` is made (empty) but its data go to
    ``/dev/full``, so its writes fail with ENOSPC as on a full disk (``open``, ``Path.write_*``,
    ``os.fdopen`` of ``mkstemp``'s descriptor: everything the job writes with)."""

    def __init__(self, root: Path, monkeypatch):
        self.root, self.on, self.refused = str(root), False, []
        self._full = None
        real = io.open

        def fake_open(file, mode="r", *args, **kw):
            f = real(file, mode, *args, **kw)
            if self.on and any(c in mode for c in "wax+"):
                try:
                    name = os.readlink(f"/proc/self/fd/{f.fileno()}")
                except (OSError, ValueError, AttributeError):
                    return f
                if name.startswith(self.root + os.sep):
                    full = os.open("/dev/full", os.O_WRONLY)
                    os.dup2(full, f.fileno())
                    os.close(full)
                    self.refused.append(name)
            return f

        monkeypatch.setattr(io, "open", fake_open)
        monkeypatch.setattr(builtins, "open", fake_open)

    def fill(self) -> None:
        """The disk is full from now on: new writes fail, and so do those of the log files already
        open under ``root`` (Hydra's ``train.log``)."""
        self.on = True
        for h in logging.getLogger().handlers:
            if isinstance(h, logging.FileHandler) and h.stream is not None and \
                    h.baseFilename.startswith(self.root + os.sep):
                h.stream.flush()
                full = os.open("/dev/full", os.O_WRONLY)
                os.dup2(full, h.stream.fileno())
                os.close(full)
                self.refused.append(h.baseFilename)


def fill_at_epoch(monkeypatch, disk: FullDisk, epoch: int) -> None:
    """The disk fills as epoch ``epoch`` ends (before its checkpoint is written)."""
    from ur10fd.learn.trainer import Trainer

    real = Trainer.end_epoch

    def end_epoch(self, *args, **kw):
        if self.epoch + 1 == epoch:
            disk.fill()
        return real(self, *args, **kw)

    monkeypatch.setattr(Trainer, "end_epoch", end_epoch)


def assert_as_after_a_kill(run: Path, epoch: int) -> dict:
    last = checkpoint.load(run / "checkpoints" / "last.pt")  # whole: its digest verified
    assert last["trainer"]["epoch"] == epoch
    assert temporaries(run) == [], temporaries(run)
    assert not (run / "metrics.json").exists()
    return last


def test_d18_disk_full_at_a_checkpoint_is_one_line_and_the_hint_resumes(tmp_path, monkeypatch):
    run = tmp_path / "run"
    disk = FullDisk(run, monkeypatch)
    fill_at_epoch(monkeypatch, disk, 3)
    code, out, err = main_in_process("ur10fd.train", TINY + [f"hydra.run.dir={run}"])
    assert disk.refused, "the disk never filled"
    assert code == 1 and "Traceback" not in err, err[-3000:]
    last = run / "checkpoints" / "last.pt"
    (line,) = error_lines(err)
    assert line == (f"ur10fd.train: error: no space left on device writing {last}: free space and resume with "
                    f"{entry.override_arg('resume', last)}")
    assert_as_after_a_kill(run, 2)
    assert not (run / "error.json").exists()  # the disk is full: the line is the record
    # space again: the hint, pasted, completes the run
    monkeypatch.undo()
    hint = shlex.split(line.rsplit("resume with ", 1)[1])
    code, out, err = main_in_process("ur10fd.train", hint + ["trainer.progress=none", f"hydra.run.dir={tmp_path / 'on'}"])
    assert code == 0, err[-3000:]
    assert json.loads((tmp_path / "on" / "metrics.json").read_text())["epochs_run"] == 4


@pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning")  # TensorBoard's thread: quiet
def test_d18_disk_full_writing_the_figures_leaves_no_partial_figure(tmp_path, monkeypatch):
    from ur10fd.io import plots

    run = tmp_path / "run"
    disk = FullDisk(run, monkeypatch)
    real = plots.save

    def save(fig, path):
        disk.fill()  # the disk fills as the first figure is written
        return real(fig, path)

    monkeypatch.setattr(plots, "save", save)
    args = [a for a in TINY if not a.startswith(("trainer.figures", "trainer.tensorboard", "trainer.max_epochs"))]
    code, out, err = main_in_process("ur10fd.train", args + ["trainer.figures=true", "trainer.tensorboard=true",
                                                             "trainer.max_epochs=2", f"hydra.run.dir={run}"])
    assert code == 1 and "Traceback" not in err, err[-3000:]
    (line,) = error_lines(err)
    assert line.startswith(f"ur10fd.train: error: no space left on device writing {run / 'figures'}/")
    assert line.endswith(f"free space and resume with {entry.override_arg('resume', run / 'checkpoints' / 'last.pt')}")
    assert_as_after_a_kill(run, 2)
    assert checkpoint.load(run / "checkpoints" / "best.pt")["weights"] == "best"
    assert [p.name for p in (run / "figures").iterdir()] == []  # no partial figure
    assert not (run / "error.json").exists()


@pytest.mark.parametrize("code_", [errno.ENOSPC, errno.EDQUOT])
def test_d18_a_failing_checkpoint_write_records_error_json(tmp_path, monkeypatch, code_):
    """``torch.save`` raises (the disk of the checkpoints full, the run folder's not): the line,
    and an ``error.json`` that says where to resume; the first checkpoint's failure: nothing to resume."""
    calls = []
    real = torch.save

    def save(obj, f, *args, **kw):
        calls.append(1)
        if len(calls) >= 2:
            raise OSError(code_, os.strerror(code_))
        return real(obj, f, *args, **kw)

    monkeypatch.setattr(torch, "save", save)
    run = tmp_path / "run"
    code, out, err = main_in_process("ur10fd.train", TINY + [f"hydra.run.dir={run}"])
    assert code == 1 and "Traceback" not in err, err[-3000:]
    last = run / "checkpoints" / "last.pt"
    what = "no space left on device" if code_ == errno.ENOSPC else "disk quota exceeded"
    (line,) = error_lines(err)
    assert line == f"ur10fd.train: error: {what} writing {last}: free space and resume with " \
                   f"{entry.override_arg('resume', last)}"
    assert_as_after_a_kill(run, 1)
    record = json.loads((run / "error.json").read_text())
    assert record["status"] == "failed" and record["error"] == line.split(": error: ", 1)[1]
    assert record["resume"] == str(last) and record["resume_epoch"] == 1


def test_d18_the_failure_handler_never_raises(tmp_path, monkeypatch, capsys):
    def full(*args, **kw):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(entry, "write_json", full)
    exc = OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "metrics.json"))
    line = entry.failed("ur10fd.train", exc, tmp_path, [])
    assert line == f"no space left on device writing {tmp_path / 'metrics.json'}: free space and run again " \
                   "(nothing to resume)"
    assert capsys.readouterr().err.strip() == f"ur10fd.train: error: {line}"
    (tmp_path / "file").write_text("")
    assert entry.failed("ur10fd.train", ValueError("bad"), tmp_path / "file" / "sub", []) == "bad"  # no folder
    assert capsys.readouterr().err.strip() == "ur10fd.train: error: bad"


def test_d18_json_and_figures_leave_no_temporary_file(tmp_path, monkeypatch):
    from ur10fd.io import plots
    from ur10fd.io.jsonio import write_json

    write_json(tmp_path / "a.json", {"ok": 1})
    (tmp_path / "f.png").write_bytes(b"old")
    disk = FullDisk(tmp_path, monkeypatch)
    disk.on = True
    with pytest.raises(OSError) as exc:
        write_json(tmp_path / "a.json", {"big": "x" * 100_000})
    assert exc.value.errno == errno.ENOSPC and exc.value.filename == str(tmp_path / "a.json")
    fig = plots.plt.figure()
    with pytest.raises(OSError) as exc:
        plots.save(fig, tmp_path / "f.png")
    assert exc.value.errno == errno.ENOSPC and exc.value.filename == str(tmp_path / "f.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "f.png"]  # no .tmp
    assert json.loads((tmp_path / "a.json").read_text()) == {"ok": 1} and (tmp_path / "f.png").read_bytes() == b"old"


# ---- D19: exported files carry a digest ----------------------------------------------------------
@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    from ur10fd.jobs.exporting import export

    out = tmp_path_factory.mktemp("export") / "x"
    return out, export("study", out)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _flip(path: Path, at: float = 0.5) -> None:
    data = bytearray(path.read_bytes())
    data[int(len(data) * at)] ^= 0x10
    path.write_bytes(bytes(data))


def test_d19_export_json_records_each_files_sha256(exported):
    from ur10fd.io.export import ONNX_NAME, TORCHSCRIPT_NAME

    out, info = exported
    meta = json.loads((out / "export.json").read_text())
    assert meta["sha256"] == info["sha256"] == {"torchscript": _sha(out / TORCHSCRIPT_NAME),
                                                "onnx": _sha(out / ONNX_NAME)}
    assert meta["check"]["onnx_posteriors"] <= meta["check"]["tolerance"]  # the check ran on the digested files


@pytest.mark.parametrize("name", ["diagnoser.onnx", "diagnoser.torchscript.pt"])
def test_d19_loaders_refuse_a_file_that_differs_by_one_bit(exported, tmp_path, name):
    import numpy as np

    from ur10fd.io.export import load_torchscript, onnx_session

    out, info = exported
    copy = tmp_path / "x"
    shutil.copytree(out, copy)
    X = torch.zeros(3, 6, dtype=torch.float64)
    ts, sess = load_torchscript(copy / "diagnoser.torchscript.pt"), onnx_session(copy / "diagnoser.onnx")
    with torch.no_grad():
        np.testing.assert_allclose(sess.run(["logits"], {"features": X.numpy()})[0], ts(X)[0].numpy(), atol=1e-12)
    expected = _sha(copy / name)
    _flip(copy / name)
    found = _sha(copy / name)
    load = onnx_session if name.endswith(".onnx") else load_torchscript
    with pytest.raises(ValueError) as err:
        load(copy / name)
    msg = str(err.value)
    assert "\n" not in msg and str(copy / name) in msg and expected in msg and found in msg
    assert "export.json" in msg
    # the export's own check refuses it too, before running it
    from ur10fd.io.checkpoint import load_diagnoser
    from ur10fd.io.export import verify

    with pytest.raises(ValueError, match=found):
        verify(load_diagnoser("study"), copy / "diagnoser.torchscript.pt", copy / "diagnoser.onnx", X,
               sha256=info["sha256"])


def test_d19_a_file_without_a_recorded_digest_is_refused(exported, tmp_path):
    from ur10fd.io.export import load_torchscript, onnx_session

    out, _ = exported
    copy = tmp_path / "x"
    shutil.copytree(out, copy)
    meta = json.loads((copy / "export.json").read_text())
    del meta["sha256"]
    (copy / "export.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"export\.json records no SHA-256 for diagnoser\.onnx .*export it again"):
        onnx_session(copy / "diagnoser.onnx")
    (copy / "export.json").unlink()
    with pytest.raises(ValueError, match=r"no export\.json beside it"):
        load_torchscript(copy / "diagnoser.torchscript.pt")
    # a digest given by hand: checked against the file
    load_torchscript(copy / "diagnoser.torchscript.pt", sha256=_sha(out / "diagnoser.torchscript.pt"))
    with pytest.raises(ValueError, match="does not match"):
        onnx_session(copy / "diagnoser.onnx", sha256="0" * 64)


@pytest.mark.parametrize("name", ["diagnoser.onnx", "diagnoser.torchscript.pt", "export.json"])
def test_d19_checkpoint_of_an_exported_file_names_the_checkpoint_it_came_from(exported, name):
    from ur10fd.io.checkpoint import load_diagnoser

    out, info = exported
    with pytest.raises(ValueError) as err:
        load_diagnoser(out / name)  # what checkpoint= of evaluate / monitor / export resolves
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"checkpoint={str(out / name)!r} is not allowed")
    assert f"(exported from {info['source']})" in msg and "give the .pt checkpoint" in msg


# ---- D20: the TorchScript file answers without grad -----------------------------------------------
def test_d20_torchscript_outputs_do_not_require_grad(exported):
    from ur10fd.io.checkpoint import load_diagnoser

    out, _ = exported
    ts = torch.jit.load(str(out / "diagnoser.torchscript.pt"))
    X = torch.zeros(4, 6, dtype=torch.float64)
    assert torch.is_grad_enabled()
    logits, post = ts(X)
    assert not logits.requires_grad and not post.requires_grad
    assert post.numpy().shape == (4, 7)
    assert all(not p.requires_grad for p in ts.parameters())
    d = load_diagnoser("study")
    with torch.no_grad():
        torch.testing.assert_close(logits, d.logits(X), rtol=0, atol=0)


def test_d20_export_leaves_the_diagnosers_model_as_it_was(tmp_path):
    from ur10fd.io.checkpoint import load_diagnoser
    from ur10fd.io.export import write_export

    d = load_diagnoser("study")
    before = [p.requires_grad for p in d.model.parameters()]
    write_export(d, tmp_path / "x")
    assert [p.requires_grad for p in d.model.parameters()] == before
    assert any(before)  # the check would be empty otherwise
