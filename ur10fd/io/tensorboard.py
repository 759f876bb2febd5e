"""TensorBoard output of a run: per-epoch scalars, the hparams entry with the final metrics in the
same run (not a stray sub-run, as ``SummaryWriter.add_hparams`` makes), figures and PR curves."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import functools

import torch


def _names_its_file(method):
    """An ``OSError`` of the writer (e.g. ENOSPC from its thread, which names no file) names the
    run's event file."""
    @functools.wraps(method)
    def wrapper(self, *args, **kw):
        writer = self.writer
        try:
            return method(self, *args, **kw)
        except OSError as exc:
            if exc.filename is None:
                exc.filename = _event_file(writer) or str(self.run_dir)
            raise
    return wrapper


def _event_file(writer) -> "str | None":
    try:
        return str(writer._get_file_writer().event_writer._file_name)
    except Exception:  # noqa: BLE001 - a writer of another version: the run's folder is named instead
        return None


class TensorBoardRun:
    """One TensorBoard run in ``log_dir / name`` (``name``: what ran, e.g.
    ``train-experiment=quick,freq=50``; TensorBoard names a run by its folder), or in ``log_dir``
    itself without a name."""

    def __init__(self, log_dir: Path, enabled: bool = True, name: str = ""):
        self.enabled = enabled
        self.writer = None
        self.run_dir = Path(log_dir) / name if name else Path(log_dir)
        if enabled:
            from torch.utils.tensorboard import SummaryWriter

            _quiet_writer_threads()
            self.writer = SummaryWriter(log_dir=str(self.run_dir))

    @_names_its_file
    def epoch(self, record: Mapping[str, float]) -> None:
        if not self.writer:
            return
        step = int(record["epoch"])
        self.writer.add_scalar("loss/train", record["train_loss"], step)
        self.writer.add_scalar("loss/val", record["val_loss"], step)
        self.writer.add_scalar("accuracy/val", record["val_accuracy"], step)
        self.writer.add_scalar("lr", record["lr"], step)

    @_names_its_file
    def hparams(self, hparams: Mapping[str, object], metrics: Mapping[str, float]) -> None:
        """Write the hparams plugin entry into this run's own event file."""
        if not self.writer:
            return
        from torch.utils.tensorboard.summary import hparams as hp_summary

        clean = {k: (v if isinstance(v, (int, float, str, bool)) else str(v)) for k, v in hparams.items()}
        exp, ssi, sei = hp_summary(clean, dict(metrics))
        fw = self.writer._get_file_writer()
        for s in (exp, ssi, sei):
            fw.add_summary(s)
        for k, v in metrics.items():
            self.writer.add_scalar(k, v, 0)

    @_names_its_file
    def figure(self, tag: str, fig, step: int = 0) -> None:
        """The figure as the PNG :func:`ur10fd.io.plots.save` writes (rendered once: the bytes are
        kept on the figure, and ``save`` writes them instead of drawing it again)."""
        if self.writer:
            from tensorboard.compat.proto.summary_pb2 import Summary

            from ur10fd.io.plots import png_bytes

            png, (width, height) = png_bytes(fig)
            image = Summary.Image(height=height, width=width, colorspace=4, encoded_image_string=png)
            self.writer._get_file_writer().add_summary(Summary(value=[Summary.Value(tag=tag, image=image)]), step)

    @_names_its_file
    def pr_curves(self, post: torch.Tensor, y: torch.Tensor, names: Sequence[str], step: int = 0) -> None:
        if not self.writer:
            return
        for k, name in enumerate(names):
            self.writer.add_pr_curve(f"pr/{name}", (y == k).int(), post[:, k].float(), global_step=step)

    @_names_its_file
    def close(self) -> None:
        """Flush and close the event file (a write that fails, e.g. on a full disk, is raised, and
        the writer is closed all the same)."""
        if self.writer:
            writer, self.writer = self.writer, None
            try:
                writer.flush()
            except BaseException:
                try:
                    writer.close()
                except Exception:  # noqa: BLE001 - the flush's error is the one to report
                    pass
                raise
            writer.close()


def _quiet_writer_threads() -> None:
    """TensorBoard writes its event file from a thread; a write that fails there (an ``OSError``:
    a full disk) ends the thread, which Python reports with a traceback on stderr, and the writer
    raises the same exception again in the job's thread at its next call, where the job reports it
    in one line. The thread's own report is left out (every other thread exception is reported as
    ever). Installed once per ``threading.excepthook`` in place."""
    import threading

    hook = threading.excepthook
    if getattr(hook, "_ur10fd_tensorboard", False):
        return

    def excepthook(args, _next=hook):
        if isinstance(args.exc_value, OSError) and type(args.thread).__name__ == "_AsyncWriterThread" \
                and type(args.thread).__module__.startswith("tensorboard."):
            return
        _next(args)

    excepthook._ur10fd_tensorboard = True
    threading.excepthook = excepthook
