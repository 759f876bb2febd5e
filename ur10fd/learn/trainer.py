"""The training loop: the task's loss (cross-entropy for ``fault_class``) on batches from any
:class:`~ur10fd.learn.data.BatchSource`, validation every epoch, early stopping on the validation loss
with best-weights restore, exact resume.

Sequence models (``sequence=True``): a batch is windows ``X (B, T, F)`` with per-sample targets
``Y (B, T, ...)``; the model's outputs ``(B, T, C)`` and the targets are flattened over time
into the batch (:func:`flatten_time`: the loss is the task's mean over every scored sample), the
first ``warmup`` samples of every window left out of the loss (their state has seen fewer than
``warmup`` samples). Validation is every sample of whole held-out motions: ``X_val (M, N, F)``,
``y_val (M, N, ...)`` and ``val_mask (M, N)`` (False on padding), no warm-up."""

from __future__ import annotations

import copy
import math
import logging
import sys
import time
from typing import Callable, Optional

import torch
from torch import nn

log = logging.getLogger("ur10fd.train")


class Progress:
    """A one-line progress bar on a terminal; periodic log lines otherwise."""

    def __init__(self, total: int, mode: str = "auto", log_every: int = 50, stream=None,
                 headline: str = "val_acc", percent: bool = True):
        self.total, self.log_every = total, log_every
        self.headline, self.percent = headline, percent  # the validation figure's name and format
        self.stream = stream or sys.stderr
        if mode == "auto":
            mode = "bar" if getattr(self.stream, "isatty", lambda: False)() else "log"
        self.mode = mode
        self._last = 0.0

    def update(self, epoch: int, train_loss: float, val_loss: float, val_acc: float) -> None:
        shown = f"{100 * val_acc:.2f}%" if self.percent else f"{val_acc:.4g}"
        text = f"epoch {epoch}/{self.total}  loss {train_loss:.4g}  val_loss {val_loss:.4g}  {self.headline} {shown}"
        if self.mode == "bar":
            now = time.monotonic()
            if now - self._last < 0.1 and epoch < self.total:
                return
            self._last = now
            width = 24
            done = int(width * epoch / self.total)
            self.stream.write(f"\r[{'#' * done}{'.' * (width - done)}] {text}   ")
            self.stream.flush()
        elif self.mode == "log" and (epoch % self.log_every == 0 or epoch == 1):
            log.info(text)

    def close(self) -> None:
        if self.mode == "bar":
            self.stream.write("\n")
            self.stream.flush()


def flatten_time(outputs: torch.Tensor, targets: torch.Tensor, warmup: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """A sequence model's outputs (B, T, C) and targets (B, T, ...) as (B (T - warmup), C) and
    (B (T - warmup), ...): time flattened into the batch, the first ``warmup`` steps of every
    window dropped."""
    if warmup:
        outputs, targets = outputs[:, warmup:], targets[:, warmup:]
    return outputs.reshape(-1, outputs.shape[-1]), targets.reshape(-1, *targets.shape[2:])


class Trainer:
    """Trains ``model`` with ``optimizer`` on ``source``; validates on (X_val, y_val) every epoch.

    Stops after ``patience`` epochs without a validation-loss improvement or at ``max_epochs``,
    then restores the best-validation weights (``select="last"``: keeps the final weights, e.g.
    after a schedule annealed to its end when the validation set is noisy; patience still counts
    epochs without a better validation loss). ``on_epoch(record)`` is called after each epoch
    (loggers, checkpoints). ``should_stop()`` is asked at every epoch boundary, before an epoch
    starts (a signal handler's flag): when it is true :meth:`fit` returns at once with
    ``interrupted`` set, the state whole (an exact resume point).
    """

    def __init__(self, model: nn.Module, optimizer: torch.optim.Optimizer, source, X_val: torch.Tensor,
                 y_val: torch.Tensor, max_epochs: int, patience: int,
                 on_epoch: Optional[Callable[[dict], None]] = None, progress: Optional[Progress] = None,
                 loss_scale: float = 1.0, scheduler=None, task=None,
                 should_stop: Optional[Callable[[], bool]] = None, select: str = "best",
                 sequence: bool = False, warmup: int = 0, val_mask: Optional[torch.Tensor] = None):
        self.model, self.optimizer, self.source = model, optimizer, source
        self.sequence, self.warmup = bool(sequence), int(warmup)
        if self.sequence and (X_val.ndim != 3 or val_mask is None or tuple(val_mask.shape) != tuple(X_val.shape[:2])):
            raise ValueError("a sequence trainer validates on whole motions: X_val (M, N, F) and val_mask (M, N)")
        self.val_mask = val_mask
        dtype = next((p.dtype for p in model.parameters() if p.is_floating_point()), torch.float32)
        self.X_val, self.y_val = X_val.to(dtype), y_val  # the model's dtype (trainer.dtype; float32 by default)
        self.max_epochs, self.patience = int(max_epochs), int(patience)
        self.on_epoch, self.progress, self.scheduler = on_epoch, progress, scheduler
        self.should_stop = should_stop
        if select not in ("best", "last"):
            raise ValueError(f"trainer.select must be best or last, got {select!r}")
        self.select = select  # best: the best-validation weights are kept; last: the final ones
        # loss_scale = 1 / C is MATLAB's crossentropy normalisation (mean over all N*C elements);
        # it only changes the step sizes of optimisers that are not scale-invariant.
        if task is None:
            from ur10fd.learn.tasks import get_task

            task = get_task("fault_class")
        self.task = task
        self.loss_fn = task.loss if loss_scale == 1.0 else (lambda out, y: task.loss(out, y) * loss_scale)
        self.loss_scale = loss_scale
        self.sample_loss = self.loss_fn  # on (samples, C) outputs: validation's
        if self.sequence:  # a window batch: time flattened into the batch, the warm-up dropped
            flat = self.loss_fn
            self.loss_fn = lambda out, y: flat(*flatten_time(out, y, self.warmup))
        self.epoch = 0
        self.best_val_loss = float("inf")
        self.best_epoch = 0
        self.bad_epochs = 0
        self.best_model_state: Optional[dict] = None
        self.history: list[dict] = []
        self.stopped_early = False
        self.mid_epoch = False  # True while an epoch's updates are under way (its state is not whole)
        self.interrupted = False  # fit() returned because should_stop() said so (not saved in a checkpoint)

    # ----------------------------------------------------------------------------------------
    def train_epoch(self) -> float:
        self.model.train()
        total, count = 0.0, 0
        closure_opt = getattr(self.optimizer, "needs_closure", False)
        dtype = self.X_val.dtype
        for X, y in self.source:
            X = X.to(dtype)  # a no-op unless trainer.dtype is not the source's (float32)
            if closure_opt:
                def closure(X=X, y=y):
                    self.optimizer.zero_grad(set_to_none=False)
                    loss = self.loss_fn(self.model(X), y)
                    loss.backward()
                    return loss

                loss = self.optimizer.step(closure)
            else:
                self.optimizer.zero_grad(set_to_none=True)
                loss = self.loss_fn(self.model(X), y)
                loss.backward()
                self.optimizer.step()
            n = len(y) if not self.sequence else y.shape[0] * (y.shape[1] - self.warmup)  # the samples scored
            total += float(loss.detach()) / self.loss_scale * n
            count += n
        return total / max(count, 1)

    @torch.no_grad()
    def validate(self) -> tuple[float, float]:
        self.model.eval()
        logits = self.model(self.X_val)
        if self.sequence:  # every sample of the whole held-out motions (not the padding)
            logits, y = logits[self.val_mask], self.y_val[self.val_mask]
            return float(self.sample_loss(logits, y)) / self.loss_scale, self.task.headline(logits, y)
        loss = float(self.loss_fn(logits, self.y_val)) / self.loss_scale
        acc = self.task.headline(logits, self.y_val)
        return loss, acc

    def fit(self) -> None:
        t0 = time.perf_counter()
        self.interrupted = False
        while self.epoch < self.max_epochs and not self.stopped_early:
            if self.should_stop is not None and self.should_stop():  # an epoch boundary: the state is whole
                self.interrupted = True
                break
            lr = float(self.optimizer.param_groups[0]["lr"])
            self.mid_epoch = True
            train_loss = self.train_epoch()
            if self.scheduler is not None:
                self.scheduler.step()
            val_loss, val_acc = self.validate()
            self.end_epoch(train_loss, val_loss, val_acc, lr, t0)
        if self.progress is not None:
            self.progress.close()

    def end_epoch(self, train_loss: float, val_loss: float, val_acc: float, lr: float, t0: float) -> dict:
        """An epoch's bookkeeping once its updates are done (also called by a batched group for each
        member, :mod:`ur10fd.jobs.batched_training`): early stopping, the weights kept, the history
        record, progress, ``on_epoch``; raises if the losses are not finite. ``lr``: the learning
        rate the epoch ran with (recorded when a scheduler drives it)."""
        self.epoch += 1
        improved = val_loss < self.best_val_loss
        if improved:
            self.best_val_loss, self.bad_epochs = val_loss, 0
        else:
            self.bad_epochs += 1
        if improved or self.select == "last":  # the weights kept: the best so far, or the latest
            self.best_epoch = self.epoch
            self.best_model_state = copy.deepcopy(self.model.state_dict())
        self.stopped_early = self.bad_epochs >= self.patience
        record = {"epoch": self.epoch, "train_loss": train_loss, "val_loss": val_loss, "val_accuracy": val_acc,
                  "lr": lr if self.scheduler is not None else float(self.optimizer.param_groups[0]["lr"]),
                  "time_s": time.perf_counter() - t0}
        self.history.append(record)
        self.mid_epoch = False
        if self.progress is not None:
            self.progress.update(self.epoch, train_loss, val_loss, val_acc)
        if self.on_epoch is not None:
            self.on_epoch(record)
        if not (math.isfinite(train_loss) and math.isfinite(val_loss)):
            raise ValueError(f"training diverged at epoch {self.epoch} (training loss {train_loss}, validation "
                             f"loss {val_loss}): lower optim.lr")
        return record

    @property
    def done(self) -> bool:
        """No epoch is left: the budget is spent or the run stopped early."""
        return self.epoch >= self.max_epochs or self.stopped_early

    def restore_best(self) -> None:
        if self.best_model_state is not None:
            self.model.load_state_dict(self.best_model_state)

    # ----------------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"epoch": self.epoch, "best_val_loss": self.best_val_loss, "best_epoch": self.best_epoch,
                "bad_epochs": self.bad_epochs, "best_model_state": self.best_model_state,
                "history": self.history, "stopped_early": self.stopped_early}

    def load_state_dict(self, state: dict) -> None:
        self.epoch = int(state["epoch"])
        self.best_val_loss = float(state["best_val_loss"])
        self.best_epoch = int(state["best_epoch"])
        self.bad_epochs = int(state["bad_epochs"])
        self.best_model_state = state["best_model_state"]
        self.history = list(state["history"])
        self.stopped_early = bool(state.get("stopped_early", False))
