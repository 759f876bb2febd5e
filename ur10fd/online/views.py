"""What the monitor shows and writes: trace.csv, the study's scopes (Figs. 8-10), a live view."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Optional

import numpy as np

from ur10fd.online.stream import Trace


# --------------------------------------------------------------------------------------------
# Outputs: trace.csv, scopes.png, live view
# --------------------------------------------------------------------------------------------
def write_trace_csv(path: Path, tr: Trace) -> None:
    """``t_s, p_0, ..., p_{C-1}, predicted, decision``, one row per sample."""
    C = tr.posteriors.shape[1]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", *[f"p_{c}" for c in range(C)], "predicted", "decision"])
        for k in range(tr.t_s.shape[0]):
            w.writerow([repr(float(tr.t_s[k])), *[repr(float(v)) for v in tr.posteriors[k]],
                        int(tr.predicted[k]), int(tr.decision[k])])


def read_trace_csv(path: Path) -> dict:
    """``trace.csv`` back as arrays: t_s (N,), posteriors (N, C), predicted (N,), decision (N,)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], np.array(rows[1:], dtype=np.float64)
    C = sum(1 for h in head if h.startswith("p_"))
    return {"header": head, "t_s": body[:, 0], "posteriors": body[:, 1:1 + C],
            "predicted": body[:, 1 + C].astype(np.int64), "decision": body[:, 2 + C].astype(np.int64)}


def scopes_figure(tr: Trace, onset_s: Optional[float], title: str = "", gaps=()):
    """The study's three scopes (Figs. 8-10): joint angles, normalised features, posteriors, over
    time, with the onset marked and the decision drawn under the posteriors."""
    from ur10fd.io import plots  # Agg backend

    plt = plots.plt
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    t = tr.t_s
    a0, a1, a2 = axes
    for j in range(tr.q_cmd_rad.shape[1]):
        a0.plot(t, np.degrees(tr.q_cmd_rad[:, j]), lw=1.2, label=f"q{j + 1}")
    a0.set_ylabel("commanded joint angle (deg)")
    a0.legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, 1.18), frameon=False)
    for i, name in enumerate(tr.feature_names):
        a1.plot(t, tr.scaled[:, i], lw=1.2, label=name)
    a1.set_ylabel("normalised feature")
    a1.set_ylim(-0.05, 1.05)
    a1.legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, 1.18), frameon=False)
    names = tr.class_names or [str(c) for c in range(tr.posteriors.shape[1])]
    for c in range(tr.posteriors.shape[1]):
        a2.plot(t, tr.posteriors[:, c], lw=1.2, label=names[c])
    a2.set_ylabel("posterior")
    a2.set_ylim(-0.05, 1.05)
    a2.set_xlabel("time (s)")
    a2.legend(fontsize=7, ncol=7, loc="upper center", bbox_to_anchor=(0.5, -0.25))
    ad = a2.twinx()
    ad.step(t, tr.decision, where="post", color="k", lw=0.8, ls="--", label="decision")
    ad.set_ylabel("decision (- -)")
    ad.set_ylim(-2.5, tr.posteriors.shape[1] - 0.5)  # -2: a diagnosis failure (non-finite posteriors)
    if onset_s is not None and t[0] <= onset_s <= t[-1]:
        for ax in axes:
            ax.axvline(onset_s, color="r", lw=1.0, ls=":")
        a2.annotate(f" onset {onset_s:g} s", (onset_s, 0.7), xycoords=("data", "axes fraction"), color="r",
                    fontsize=8, ha="left", va="center")
    for a, b in gaps:  # a log's time without samples: nothing was diagnosed there
        for ax in axes:
            ax.axvspan(a, b, color="0.85", zorder=0)
        a2.annotate(f" gap {b - a:.3g} s", (a, 0.9), xycoords=("data", "axes fraction"), fontsize=8, color="0.4")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


class LiveView:
    """A matplotlib window redrawn every ``every`` samples with the three scopes so far."""

    def __init__(self, tr_shape: tuple[int, int, int], every: int = 20):
        import matplotlib
        import matplotlib.pyplot as plt

        if matplotlib.get_backend().lower() in ("agg", "pdf", "svg", "ps", "cairo", "template"):
            raise ValueError(f"live=true needs an interactive matplotlib backend, got {matplotlib.get_backend()!r} "
                             "(no display?); run with live=false (the default) or set MPLBACKEND")
        self.plt, self.every = plt, int(every)
        plt.ion()
        self.fig, self.axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        dof, F, C = tr_shape
        self.lines = [[ax.plot([], [], lw=1)[0] for _ in range(m)] for ax, m in zip(self.axes, (dof, F, C))]
        self.title = self.fig.suptitle("")

    def __call__(self, k: int, tr: Trace) -> None:
        if k % self.every and k + 1 != tr.t_s.shape[0]:
            return
        t = tr.t_s[:k + 1]
        for lines, data in zip(self.lines, (np.degrees(tr.q_cmd_rad), tr.scaled, tr.posteriors)):
            for i, ln in enumerate(lines):
                ln.set_data(t, data[:k + 1, i])
        for ax in self.axes:
            ax.relim()
            ax.autoscale_view()
        self.title.set_text(f"t = {t[-1]:.2f} s   predicted {tr.predicted[k]}   decision {tr.decision[k]}")
        self.fig.canvas.draw_idle()
        self.plt.pause(0.001)


