"""Figures (matplotlib, headless): confusion matrix, one-vs-rest ROC curves, training curves,
reliability diagram."""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence


def _plt():
    """pyplot on the headless Agg backend, imported when a figure is first drawn (a second of
    start-up that a refused command or a job without figures never needs)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def confusion_figure(cm: Sequence[Sequence[int]], names: Sequence[str], title: str = "Confusion matrix"):
    n = len(names)
    fig, ax = _plt().subplots(figsize=(1.0 + 0.75 * n, 0.8 + 0.7 * n))
    ax.imshow(cm, cmap="Blues")
    peak = max(max(r) for r in cm) or 1
    for i in range(n):
        for j in range(n):
            ax.text(j, i, str(int(cm[i][j])), ha="center", va="center", fontsize=8,
                    color="white" if cm[i][j] > peak / 2 else "black")
    ax.set_xticks(range(n), names, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(n), names, fontsize=8)
    ax.set_xlabel("predicted class")
    ax.set_ylabel("true class")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def roc_figure(fpr: Sequence, tpr: Sequence, names: Sequence[str], aucs: Optional[Sequence[float]] = None,
               title: str = "One-vs-rest ROC"):
    fig, ax = _plt().subplots(figsize=(5.5, 4.5))
    for k, name in enumerate(names):
        label = name if aucs is None else f"{name} (AUC {aucs[k]:.4f})"
        ax.plot(fpr[k].numpy(), tpr[k].numpy(), label=label, lw=1.2)
    ax.plot([0, 1], [0, 1], "k:", lw=0.8)
    ax.set_xlabel("false positive rate")
    ax.set_ylabel("true positive rate")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def curves_figure(history: Sequence[dict], best_epoch: Optional[int] = None, kept: str = "best epoch"):
    """Training and validation loss, validation accuracy, per epoch; ``best_epoch``: the epoch
    whose weights the run kept, marked on both panels (a dashed line labelled ``kept``)."""
    epochs = [h["epoch"] for h in history]
    fig, (a1, a2) = _plt().subplots(1, 2, figsize=(9, 3.5))
    a1.plot(epochs, [h["train_loss"] for h in history], label="train")
    a1.plot(epochs, [h["val_loss"] for h in history], label="validation")
    a1.set_xlabel("epoch")
    a1.set_ylabel("cross-entropy")
    a1.set_yscale("log")
    a2.plot(epochs, [100 * h["val_accuracy"] for h in history], label="validation")
    a2.set_xlabel("epoch")
    a2.set_ylabel("accuracy (%)")
    mark_epoch(fig, best_epoch, kept)
    fig.tight_layout()
    return fig


def reliability_figure(curves: dict, title: str = "Reliability"):
    """A reliability diagram: per confidence bin (``ur10fd.learn.metrics.reliability``'s ``bins``)
    the accuracy against the mean confidence, its horizontal bar the bin's confidence range, one
    line per entry of ``curves`` (label -> its reliability dict, e.g. ``calibrated`` and
    ``uncalibrated``; the ECE in the legend), and the diagonal of perfect calibration."""
    fig, ax = _plt().subplots(figsize=(5.0, 4.5))
    ax.plot([0, 1], [0, 1], "k:", lw=0.8, label="perfectly calibrated")
    lows = [1.0]
    for (label, rel), marker in zip(curves.items(), "os^dv"):
        bins = rel.get("bins") or []
        if not bins:
            continue
        conf = [b["confidence"] for b in bins]
        acc = [b["accuracy"] for b in bins]
        err = [[c - b["lo"] for c, b in zip(conf, bins)], [b["hi"] - c for c, b in zip(conf, bins)]]
        ece = rel.get("ece")
        text = f"{label} (ECE {100 * ece:.2f} %)" if isinstance(ece, float) and ece == ece else label
        ax.errorbar(conf, acc, xerr=err, marker=marker, ms=4, lw=1.2, elinewidth=0.6, capsize=0, label=text)
        lows.append(min(min(b["lo"] for b in bins), min(acc)))
    lo = max(0.0, min(lows) - 0.02)
    ax.set_xlim(lo, 1.0 + 0.005 * (1.0 - lo))
    ax.set_ylim(lo, 1.0 + 0.005 * (1.0 - lo))
    binning = next((r.get("binning") for r in curves.values()), "")
    n_bins = next((r.get("n_bins") for r in curves.values()), "")
    ax.set_xlabel("confidence (largest posterior); bar: the bin's range")
    ax.set_ylabel("accuracy")
    ax.set_title(f"{title} ({n_bins} {str(binning).replace('_', '-')} bins)")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig


#: The resolution of every saved figure (and of its TensorBoard image).
DPI = 110


def mark_epoch(fig, epoch: Optional[int], label: str = "best epoch") -> None:
    """A dashed vertical line at ``epoch`` on each of the figure's first two panels (their legends
    redrawn); nothing for None."""
    for ax in fig.axes[:2]:
        if epoch is not None:
            ax.axvline(epoch, color="0.4", ls="--", lw=1.0, label=f"{label} ({epoch})")
        ax.legend()


def png_bytes(fig) -> tuple[bytes, tuple[int, int]]:
    """The figure as PNG bytes at :data:`DPI` and their (width, height) in pixels, rendered once
    per figure (kept on it for :func:`save`)."""
    cached = getattr(fig, "_ur10fd_png", None)
    if cached is None:
        import io

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI)
        png = buf.getvalue()
        width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")  # the IHDR chunk
        cached = fig._ur10fd_png = (png, (width, height))
    return cached


def save(fig, path: Path) -> None:
    """The figure as a PNG at ``path``, written atomically (a full disk leaves no partial figure
    and no temporary file: :func:`ur10fd.io.jsonio.write_atomic`); the figure is closed either way."""
    from ur10fd.io.jsonio import write_atomic

    try:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, png_bytes(fig)[0])
    finally:
        _plt().close(fig)


def __getattr__(name: str):
    """``plots.plt``: pyplot (:func:`_plt`), imported on first use."""
    if name == "plt":
        return _plt()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
