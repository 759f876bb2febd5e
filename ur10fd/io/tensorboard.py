"""TensorBoard output of a run: per-epoch scalars, the hparams entry with the final metrics in the
same run (not a stray sub-run, as ``SummaryWriter.add_hparams`` makes), figures and PR curves."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import torch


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

            self.writer = SummaryWriter(log_dir=str(self.run_dir))

    def epoch(self, record: Mapping[str, float]) -> None:
        if not self.writer:
            return
        step = int(record["epoch"])
        self.writer.add_scalar("loss/train", record["train_loss"], step)
        self.writer.add_scalar("loss/val", record["val_loss"], step)
        self.writer.add_scalar("accuracy/val", record["val_accuracy"], step)
        self.writer.add_scalar("lr", record["lr"], step)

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

    def figure(self, tag: str, fig, step: int = 0) -> None:
        """The figure as the PNG :func:`ur10fd.io.plots.save` writes (rendered once: the bytes are
        kept on the figure, and ``save`` writes them instead of drawing it again)."""
        if self.writer:
            from tensorboard.compat.proto.summary_pb2 import Summary

            from ur10fd.io.plots import png_bytes

            png, (width, height) = png_bytes(fig)
            image = Summary.Image(height=height, width=width, colorspace=4, encoded_image_string=png)
            self.writer._get_file_writer().add_summary(Summary(value=[Summary.Value(tag=tag, image=image)]), step)

    def pr_curves(self, post: torch.Tensor, y: torch.Tensor, names: Sequence[str], step: int = 0) -> None:
        if not self.writer:
            return
        for k, name in enumerate(names):
            self.writer.add_pr_curve(f"pr/{name}", (y == k).int(), post[:, k].float(), global_step=step)

    def close(self) -> None:
        if self.writer:
            self.writer.flush()
            self.writer.close()
            self.writer = None
