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
    """``t_s, p_0, ..., p_{C-1}, predicted, decision``, one row per sample; a
    :class:`~ur10fd.online.streaming.StreamDiagnoser`'s trace adds ``joint_prob_<j>``,
    ``offset_deg_<j>`` (those its model answers) and ``joint_decision_<j>`` (its per-joint
    decisions) for j = 1..dof (and has no ``p_`` columns if its model answers no posteriors)."""
    if tr.joint_prob is None and tr.offset_deg is None and tr.joint_decision is None:
        C = tr.posteriors.shape[1]
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t_s", *[f"p_{c}" for c in range(C)], "predicted", "decision"])
            for k in range(tr.t_s.shape[0]):
                w.writerow([repr(float(tr.t_s[k])), *[repr(float(v)) for v in tr.posteriors[k]],
                            int(tr.predicted[k]), int(tr.decision[k])])
        return
    _write_answers_csv(path, tr)


def _extra_columns(tr: Trace) -> list[tuple[str, np.ndarray, bool]]:
    dof = tr.q_cmd_rad.shape[1]
    cols = []
    for name, data, is_int in (("joint_prob", tr.joint_prob, False), ("offset_deg", tr.offset_deg, False),
                               ("joint_decision", tr.joint_decision, True)):
        if data is not None:
            cols += [(f"{name}_{j + 1}", data[:, j], is_int) for j in range(dof)]
    return cols


def _write_answers_csv(path: Path, tr: Trace) -> None:
    C = tr.posteriors.shape[1]
    extra = _extra_columns(tr)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", *[f"p_{c}" for c in range(C)], "predicted", "decision", *[c[0] for c in extra]])
        for k in range(tr.t_s.shape[0]):
            w.writerow([repr(float(tr.t_s[k])), *[repr(float(v)) for v in tr.posteriors[k]],
                        int(tr.predicted[k]), int(tr.decision[k]),
                        *[int(col[k]) if is_int else repr(float(col[k])) for _, col, is_int in extra]])


def read_trace_csv(path: Path) -> dict:
    """``trace.csv`` back as arrays: t_s (N,), posteriors (N, C), predicted (N,), decision (N,), and
    where the trace has them ``joint_prob``, ``offset_deg`` (N, dof) float and ``joint_decision``
    (N, dof) int."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], np.array(rows[1:], dtype=np.float64)
    C = sum(1 for h in head if h.startswith("p_"))
    out = {"header": head, "t_s": body[:, 0], "posteriors": body[:, 1:1 + C],
           "predicted": body[:, 1 + C].astype(np.int64), "decision": body[:, 2 + C].astype(np.int64)}
    for name in ("joint_prob", "offset_deg", "joint_decision"):
        idx = [i for i, h in enumerate(head) if h.startswith(name + "_")]
        if idx:
            out[name] = body[:, idx].astype(np.int64) if name == "joint_decision" else body[:, idx]
    return out


def scopes_figure(tr: Trace, onset_s: Optional[float], title: str = "", gaps=()):
    """The study's three scopes (Figs. 8-10): joint angles, normalised features, posteriors, over
    time, with the onset marked and the decision drawn under the posteriors. A trace with other
    answers (:func:`answers_figure`) gets a panel per answer."""
    if tr.joint_prob is not None or tr.offset_deg is not None or tr.posteriors.shape[1] == 0:
        return answers_figure(tr, onset_s, title, gaps)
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


def answers_figure(tr: Trace, onset_s: Optional[float], title: str = "", gaps=()):
    """The scopes of a :class:`~ur10fd.online.streaming.StreamDiagnoser`'s trace: commanded joint
    angles, normalised features, then one panel per answer: the posteriors (the class decision
    dashed), each joint's probability of being faulty, each joint's offset estimate (deg); the
    per-joint decisions as bars on the panel of their score (right axis: the joint)."""
    from ur10fd.io import plots  # Agg backend

    plt = plots.plt
    panels = ["q", "features"] + [a for a in ("posteriors", "joint_prob", "offset_deg") if a in tr.answers]
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.6 * len(panels) + 1.2), sharex=True)
    t = tr.t_s
    dof = tr.q_cmd_rad.shape[1]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, panel in zip(axes, panels):
        if panel == "q":
            for j in range(dof):
                ax.plot(t, np.degrees(tr.q_cmd_rad[:, j]), lw=1.2, label=f"q{j + 1}")
            ax.set_ylabel("commanded joint angle (deg)")
            ax.legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, 1.25), frameon=False)
        elif panel == "features":
            for i, name in enumerate(tr.feature_names):
                ax.plot(t, tr.scaled[:, i], lw=1.0, label=name)
            ax.set_ylabel("normalised feature")
            ax.legend(fontsize=6, ncol=9, loc="upper center", bbox_to_anchor=(0.5, 1.3), frameon=False)
        elif panel == "posteriors":
            names = tr.class_names or [str(c) for c in range(tr.posteriors.shape[1])]
            for c in range(tr.posteriors.shape[1]):
                ax.plot(t, tr.posteriors[:, c], lw=1.2, label=names[c])
            ax.set_ylabel("posterior")
            ax.set_ylim(-0.05, 1.05)
            ax.legend(fontsize=7, ncol=7, loc="upper center", bbox_to_anchor=(0.5, 1.25), frameon=False)
            ad = ax.twinx()
            ad.step(t, tr.decision, where="post", color="k", lw=0.8, ls="--")
            ad.set_ylabel("decision (- -)")
            ad.set_ylim(-2.5, tr.posteriors.shape[1] - 0.5)
        else:
            data = getattr(tr, panel)
            for j in range(dof):
                ax.plot(t, data[:, j], lw=1.2, color=colors[j % len(colors)], label=f"joint{j + 1}")
            if panel == "joint_prob":
                ax.set_ylabel("P(joint faulty)")
                ax.set_ylim(-0.05, 1.05)
            else:
                ax.set_ylabel("offset estimate (deg)")
                ax.axhline(0.0, color="0.6", lw=0.6)
            ax.legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, 1.25), frameon=False)
            if tr.joint_decision is not None and tr.joint_score == panel:
                ad = ax.twinx()
                for j in range(dof):
                    on = np.where(tr.joint_decision[:, j] == 1, j + 1.0, np.nan)
                    ad.step(t, on, where="post", color=colors[j % len(colors)], lw=4, alpha=0.5)
                ad.set_ylim(0.3, dof + 0.7)
                ad.set_yticks(range(1, dof + 1))
                ad.set_ylabel("declared faulty (joint)")
    axes[-1].set_xlabel("time (s)")
    if onset_s is not None and t[0] <= onset_s <= t[-1]:
        for ax in axes:
            ax.axvline(onset_s, color="r", lw=1.0, ls=":")
        axes[-1].annotate(f" onset {onset_s:g} s", (onset_s, 0.7), xycoords=("data", "axes fraction"), color="r",
                          fontsize=8, ha="left", va="center")
    for a, b in gaps:
        for ax in axes:
            ax.axvspan(a, b, color="0.85", zorder=0)
        axes[-1].annotate(f" gap {b - a:.3g} s", (a, 0.9), xycoords=("data", "axes fraction"), fontsize=8, color="0.4")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


class LiveView:
    """A matplotlib window redrawn every ``every`` samples with the three scopes so far."""

    def __init__(self, tr_shape: tuple[int, int, int], every: int = 20, third: str = "posteriors"):
        import matplotlib
        import matplotlib.pyplot as plt

        if matplotlib.get_backend().lower() in ("agg", "pdf", "svg", "ps", "cairo", "template"):
            raise ValueError(f"live=true needs an interactive matplotlib backend, got {matplotlib.get_backend()!r} "
                             "(no display?); run with live=false (the default) or set MPLBACKEND")
        self.plt, self.every = plt, int(every)
        self.third = third  # the third scope: posteriors, joint_prob or offset_deg (the trace's array)
        plt.ion()
        self.fig, self.axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        dof, F, C = tr_shape
        self.lines = [[ax.plot([], [], lw=1)[0] for _ in range(m)] for ax, m in zip(self.axes, (dof, F, C))]
        self.title = self.fig.suptitle("")

    def __call__(self, k: int, tr: Trace) -> None:
        if k % self.every and k + 1 != tr.t_s.shape[0]:
            return
        t = tr.t_s[:k + 1]
        for lines, data in zip(self.lines, (np.degrees(tr.q_cmd_rad), tr.scaled, getattr(tr, self.third))):
            for i, ln in enumerate(lines):
                ln.set_data(t, data[:k + 1, i])
        for ax in self.axes:
            ax.relim()
            ax.autoscale_view()
        if tr.joint_decision is not None:
            declared = [j + 1 for j in np.nonzero(tr.joint_decision[k] == 1)[0]]
            self.title.set_text(f"t = {t[-1]:.2f} s   joints declared faulty {declared or 'none'}")
        else:
            self.title.set_text(f"t = {t[-1]:.2f} s   predicted {tr.predicted[k]}   decision {tr.decision[k]}")
        self.fig.canvas.draw_idle()
        self.plt.pause(0.001)


