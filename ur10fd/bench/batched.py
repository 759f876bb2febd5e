"""Batched training throughput (issue 13): K models of the study's 6-13-13-7 tanh net trained as
one computation, in model-samples per second, against K plain jobs measured in the same run.

- :func:`bench_batched`: the benchmark section. For K = 1, 8, 32 a full Adam step of
  :class:`ur10fd.learn.batched.BatchedFeedForward` + :class:`~ur10fd.learn.batched.BatchedAdam`
  (every member its own batch of 256), eager and compiled, against one plain job's step (the
  job's ``bpnn`` and the project's fused ``adam``), timed back to back in every repeat; rows of
  model-samples/s, the ratio to K plain jobs and to the same mode's K = 1.
- :func:`bench_formulations`: the measurement behind the implementation's choice: forward,
  forward + backward and full Adam step of each formulation (stacked weights with ``bmm`` batch-major
  and feature-major, ``einsum``, a block-diagonal dense GEMM, ``torch.func.stack_module_state`` +
  ``vmap``, the hand-written feature-major step, ``torch.compile`` of it, each with
  ``fast_tanh`` too), all in one run.

``python -m ur10fd.bench.batched [--formulations] [--quick] [--out FILE]`` prints the rows (and
writes them as JSON with ``--out``). Medians over repeats, warm-up calls excluded; every ratio is
the median of per-repeat ratios, both sides timed within the same repeat.
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path
from typing import Callable, Optional, Sequence

import torch
import torch.nn.functional as F

from ur10fd.bench.timing import _median, _say, ratio_median
from ur10fd.learn.batched import (
    BatchedAdam,
    BatchedFeedForward,
    adam_step,
    compile_adam_step,
    compile_loss_and_grad,
)
from ur10fd.learn.models import build_model
from ur10fd.learn.optim import build_optimizer

KS = (1, 8, 32)
BATCH = 256
PHASES = ("forward", "forward_backward", "step")


# --------------------------------------------------------------------------------------------
# Timing: per function its own inner count (each timing about target_s), all functions of a
# repeat back to back
# --------------------------------------------------------------------------------------------
def timed(fns: dict[str, Callable[[], object]], repeats: int, warmup: int = 3, target_s: float = 1e-2,
          shuffle: bool = True) -> dict[str, list[float]]:
    """Seconds per call of every function, every repeat timing each once (``inner`` calls chosen
    from a probe so one timing takes about ``target_s``), in an order shuffled per repeat (a
    fixed seed) so that no function always follows the same neighbour."""
    import random

    order = list(fns)
    rng = random.Random(0)
    inner = {}
    for k, f in fns.items():
        for _ in range(warmup):
            f()
        t0 = time.perf_counter()
        f()
        inner[k] = max(1, min(200, round(target_s / max(time.perf_counter() - t0, 1e-7))))
    out: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        if shuffle:
            rng.shuffle(order)
        for k in order:
            f, n = fns[k], inner[k]
            t0 = time.perf_counter()
            for _ in range(n):
                f()
            out[k].append((time.perf_counter() - t0) / n)
    return out


# --------------------------------------------------------------------------------------------
# Members and their data
# --------------------------------------------------------------------------------------------
def _members(K: int) -> list:
    out = []
    for s in range(K):
        torch.manual_seed(s)
        out.append(build_model("bpnn", 6, 7))
    return out


def _data(K: int, batch: int = BATCH, real: bool = True):
    """(K, B, 6) scaled features and (K, B) labels: each member its own batch of the study's
    200 Hz data (``real``), or uniform inputs with random labels."""
    g = torch.Generator().manual_seed(1)
    if real:
        from ur10fd.bench.sections import _scenario

        _, _, _, ds, (tr, _, _), scaler = _scenario()
        U, y = scaler(ds.X[tr]).to(torch.float32), ds.y[tr]
        idx = torch.stack([torch.randperm(len(y), generator=g)[:batch] for _ in range(K)])
        return U[idx], y[idx]
    return torch.rand(K, batch, 6, generator=g), torch.randint(0, 7, (K, batch), generator=g)


def _plain(member, X: torch.Tensor, y: torch.Tensor) -> dict[str, Callable[[], object]]:
    """One plain job: the job's bpnn, nn.CrossEntropyLoss, the project's (fused) adam."""
    model = copy.deepcopy(member)
    loss_fn = torch.nn.CrossEntropyLoss()
    return _autograd_phases(lambda: model(X), lambda out: loss_fn(out, y), list(model.parameters()))


# --------------------------------------------------------------------------------------------
# The formulations
# --------------------------------------------------------------------------------------------
def _stacked(members, layout: str) -> tuple[list, list]:
    """Leaf tensors: weights (K, in, out) for ``bm`` (batch-major, x @ W) or (K, out, in) for
    ``fm`` / ``einsum``; biases (K, out)."""
    Ws, bs = [], []
    for i in range(3):
        lin = [m.net[2 * i] for m in members]
        W = torch.stack([lin_k.weight.detach() for lin_k in lin])
        Ws.append((W.transpose(1, 2).contiguous() if layout == "bm" else W.clone()).requires_grad_(True))
        bs.append(torch.stack([lin_k.bias.detach() for lin_k in lin]).requires_grad_(True))
    return Ws, bs


def _autograd_phases(forward: Callable[[], torch.Tensor], loss_of: Callable[[torch.Tensor], torch.Tensor],
                     params: list, post_backward: Optional[Callable[[], None]] = None) -> dict:
    opt = build_optimizer("adam", params, lr=0.01)

    def fwd():
        with torch.no_grad():
            return forward()

    def fb():
        opt.zero_grad(set_to_none=True)
        loss = loss_of(forward())
        loss.backward()
        if post_backward is not None:
            post_backward()
        return loss

    def step():
        loss = fb()
        opt.step()
        return loss

    return {"forward": fwd, "forward_backward": fb, "step": step}


def _per_member_ce(logits_kbc: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Sum over members of each member's mean cross-entropy (no gradient mixes)."""
    K, B, C = logits_kbc.shape
    return F.cross_entropy(logits_kbc.reshape(K * B, C), y.reshape(K * B), reduction="sum") / B


def form_bmm(members, X, y, layout: str = "bm") -> dict:
    """Stacked weights, autograd. ``bm``: batch-major ``baddbmm(b, h (K,B,in), W (K,in,out))``;
    ``fm``: feature-major ``baddbmm(b, W (K,out,in), h (K,in,B))``."""
    Ws, bs = _stacked(members, layout)
    gain, bias = members[0].in_gain, members[0].in_bias

    def forward():
        if layout == "bm":
            h = X * gain + bias
            for i in range(3):
                h = torch.baddbmm(bs[i].unsqueeze(1), h, Ws[i])
                h = torch.tanh(h) if i < 2 else h
            return h
        h = X.transpose(1, 2) * gain[:, None] + bias[:, None]
        for i in range(3):
            h = torch.baddbmm(bs[i].unsqueeze(-1), Ws[i], h)
            h = torch.tanh(h) if i < 2 else h
        return h.transpose(1, 2)

    return _autograd_phases(forward, lambda out: _per_member_ce(out, y), Ws + bs)


def form_einsum(members, X, y) -> dict:
    Ws, bs = _stacked(members, "einsum")
    gain, bias = members[0].in_gain, members[0].in_bias

    def forward():
        h = X * gain + bias
        for i in range(3):
            h = torch.einsum("kbi,koi->kbo", h, Ws[i]) + bs[i].unsqueeze(1)
            h = torch.tanh(h) if i < 2 else h
        return h

    return _autograd_phases(forward, lambda out: _per_member_ce(out, y), Ws + bs)


def form_blockdiag(members, X, y) -> dict:
    """One dense GEMM per layer: inputs (B, K*in) against a (K*in, K*out) weight whose
    off-diagonal blocks are zero (and stay zero: their gradient is masked, Adam leaves a zero
    gradient's entry where it is)."""
    K, B, _ = X.shape
    Xb = X.transpose(0, 1).reshape(B, K * 6).contiguous()
    yb = y.transpose(0, 1).reshape(B * K).contiguous()
    Ws, bs, masks = [], [], []
    for i in range(3):
        lin = [m.net[2 * i] for m in members]
        Ws.append(torch.block_diag(*[lk.weight.detach().t() for lk in lin]).requires_grad_(True))
        bs.append(torch.cat([lk.bias.detach() for lk in lin]).requires_grad_(True))
        masks.append(torch.block_diag(*[torch.ones_like(lk.weight.t()) for lk in lin]))
    gain = members[0].in_gain.repeat(K)
    bias = members[0].in_bias.repeat(K)

    def forward():
        h = Xb * gain + bias
        for i in range(3):
            h = torch.addmm(bs[i], h, Ws[i])
            h = torch.tanh(h) if i < 2 else h
        return h  # (B, K*7)

    def loss_of(out):
        return F.cross_entropy(out.reshape(B * K, 7), yb, reduction="sum") / B

    def mask_grads():
        for W, m in zip(Ws, masks):
            W.grad.mul_(m)

    return _autograd_phases(forward, loss_of, Ws + bs, mask_grads)


def form_vmap(members, X, y) -> dict:
    """``torch.func.stack_module_state`` + ``functional_call`` under ``vmap`` (``vmap(grad)`` for
    the gradient), the project's fused Adam on the stacked parameters."""
    from torch.func import functional_call, grad_and_value, stack_module_state, vmap

    params, buffers = stack_module_state(members)
    base = copy.deepcopy(members[0]).to("meta")

    def one(p, b, x):
        return functional_call(base, (p, b), (x,))

    def loss_one(p, b, x, t):
        return F.cross_entropy(one(p, b, x), t)

    fwd_v = vmap(one)
    gv = vmap(grad_and_value(loss_one))
    opt = build_optimizer("adam", list(params.values()), lr=0.01)

    def fwd():
        with torch.no_grad():
            return fwd_v(params, buffers, X)

    def fb():
        grads, losses = gv(params, buffers, X, y)
        return grads, losses

    def step():
        grads, losses = fb()
        for name, p in params.items():
            p.grad = grads[name]
        opt.step()
        return losses

    return {"forward": fwd, "forward_backward": fb, "step": step}


def form_manual(members, X, y, fast_tanh: bool = False) -> dict:
    """The shipped implementation: :class:`BatchedFeedForward` (feature-major, hand-written
    backward) and :class:`BatchedAdam`."""
    model = BatchedFeedForward.from_members(members, fast_tanh=fast_tanh)
    opt = BatchedAdam(model, lr=0.01)
    return {"forward": lambda: model(X), "forward_backward": lambda: model.loss_and_grad(X, y),
            "step": lambda: adam_step(model, opt, X, y)}


def form_compiled(members, X, y, fast_tanh: bool = False) -> tuple[dict, float]:
    """The shipped compiled path: :func:`compile_adam_step` (step), :func:`compile_loss_and_grad`
    (forward + backward) and ``torch.compile`` of the forward; returns them and the compile time
    in seconds (the three first calls)."""
    model = BatchedFeedForward.from_members(members, fast_tanh=fast_tanh)
    opt = BatchedAdam(model, lr=0.01)
    fwd = torch.compile(model.forward, dynamic=False)
    lg = compile_loss_and_grad(model)
    step = compile_adam_step(model, opt)
    t0 = time.perf_counter()
    fwd(X)
    lg(X, y)
    step(X, y)
    compile_s = time.perf_counter() - t0
    if not (lg.compiled.compiled and step.compiled.compiled):
        raise RuntimeError("torch.compile failed; the steps fell back to eager")
    return {"forward": lambda: fwd(X), "forward_backward": lambda: lg(X, y), "step": lambda: step(X, y)}, compile_s


FORMULATIONS = {
    "bmm (batch-major, autograd)": lambda m, X, y: form_bmm(m, X, y, "bm"),
    "bmm (feature-major, autograd)": lambda m, X, y: form_bmm(m, X, y, "fm"),
    "einsum (autograd)": form_einsum,
    "block-diagonal GEMM (autograd)": form_blockdiag,
    "stack_module_state + vmap": form_vmap,
    "hand-written feature-major bmm (shipped eager)": form_manual,
    "hand-written, fast_tanh=True": lambda m, X, y: form_manual(m, X, y, fast_tanh=True),
}
COMPILED = {"torch.compile, fused backward (shipped, compile_adam_step)": False,
            "torch.compile, fused backward, fast_tanh=True": True}


def bench_formulations(ks: Sequence[int] = KS, repeats: int = 61, compile: bool = True, batch: int = BATCH,
                       real_data: bool = True) -> list[dict]:
    """Rows (formulation, K, phase): ms per call, model-samples/s, ratio to K plain jobs (the
    plain job's same phase, same repeat); the compiled rows also carry ``compile_s``."""
    rows = []
    for K in ks:
        members = _members(K)
        X, y = _data(K, batch, real_data)
        fns: dict[tuple[str, str], Callable] = {}
        for ph, f in _plain(members[0], X[0], y[0]).items():
            fns[("plain job", ph)] = f
        for name, make in FORMULATIONS.items():
            for ph, f in make(members, X, y).items():
                fns[(name, ph)] = f
        compile_s: dict[str, float] = {}
        compile_err = None
        if compile:
            for cname, fast in COMPILED.items():
                try:
                    comp, compile_s[cname] = form_compiled(members, X, y, fast)
                except Exception as exc:  # a CPU / toolchain without inductor: reported, not fatal
                    compile_err = f"{type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''}"
                    break
                for ph, f in comp.items():
                    fns[(cname, ph)] = f
        t = timed({f"{a}|{b}": f for (a, b), f in fns.items()}, repeats)
        for (name, ph) in fns:
            ts = t[f"{name}|{ph}"]
            base = t[f"plain job|{ph}"]
            row = {"formulation": name, "K": K, "phase": ph, "batch": batch, "repeats": repeats,
                   "ms": 1e3 * _median(ts), "model_samples_per_s": K * batch / _median(ts),
                   "ratio_vs_plain": 1.0 if name == "plain job" else K * ratio_median(base, ts)}
            if name in compile_s:
                row["compile_s"] = compile_s[name]
            rows.append(row)
        if compile_err:
            rows.append({"formulation": "torch.compile", "K": K, "phase": "all", "error": compile_err})
        _say(f"formulations K={K}: done")
    return rows


# --------------------------------------------------------------------------------------------
# The benchmark section
# --------------------------------------------------------------------------------------------
def bench_batched(ks: Sequence[int] = KS, repeats: int = 101, batch: int = BATCH, compile: bool = True) -> list[dict]:
    """Batched training throughput rows, one per (mode, K): a full Adam step of the shipped
    batched implementation (K members, each its own batch), ``mode`` ``eager``
    (:func:`adam_step`), ``compiled`` (:func:`compile_adam_step`) or ``compiled, fast_tanh``
    (the same with ``fast_tanh=True``; both when ``compile`` and it compiles), against one plain
    job's step timed in the same repeats. A failed compile adds one ``{"mode": "compiled",
    "error": ...}`` row instead.
    ``ratio_vs_plain_jobs`` = model-samples/s over K plain jobs' (K x one plain job's);
    ``ratio_vs_batched_k1`` = over the same mode at K = 1 (when K = 1 is among ``ks``)."""
    Kmax = max(ks)
    members = _members(Kmax)
    X, y = _data(Kmax, batch)
    fns = {"plain": _plain(members[0], X[0], y[0])["step"]}
    compile_s: dict[tuple, float] = {}
    compile_err = None
    for K in ks:
        Xk, yk = X[:K].contiguous(), y[:K].contiguous()
        fns[f"eager K={K}"] = form_manual(members[:K], Xk, yk)["step"]
        for mode, fast in (("compiled", False), ("compiled, fast_tanh", True)):
            if not compile or compile_err is not None:
                break
            model = BatchedFeedForward.from_members(members[:K], fast_tanh=fast)
            step = compile_adam_step(model, BatchedAdam(model, lr=0.01))
            t0 = time.perf_counter()
            step(Xk, yk)
            compile_s[(mode, K)] = time.perf_counter() - t0
            if not step.compiled.compiled:  # a CPU / toolchain without inductor: eager rows only, said so
                compile_err = "torch.compile failed (see the warning logged); compiled rows not measured"
                break
            fns[f"{mode} K={K}"] = (lambda s=step, a=Xk, b=yk: s(a, b))
    t = timed(fns, repeats)
    rows = []
    for mode in ("eager", "compiled", "compiled, fast_tanh"):
        for K in ks:
            key = f"{mode} K={K}"
            if key not in t:
                continue
            ts = t[key]
            row = {"mode": mode, "K": K, "batch": batch, "repeats": repeats, "step_ms": 1e3 * _median(ts),
                   "plain_step_ms": 1e3 * _median(t["plain"]),
                   "model_samples_per_s": K * batch / _median(ts),
                   "plain_model_samples_per_s": batch / _median(t["plain"]),
                   "ratio_vs_plain_jobs": K * ratio_median(t["plain"], ts)}
            if f"{mode} K=1" in t:
                row["ratio_vs_batched_k1"] = K * ratio_median(t[f"{mode} K=1"], ts)
            if (mode, K) in compile_s:
                row["compile_s"] = compile_s[(mode, K)]
            row["note"] = ("full step (loss, gradient, Adam) of ur10fd.learn.batched: BatchedFeedForward + BatchedAdam "
                           "via adam_step (eager) or compile_adam_step (compiled; compile_s = its first call, "
                           "near 0 when an earlier call in the process compiled the same shapes; fast_tanh: "
                           "tanh as 2 sigmoid(2z) - 1), "
                           "6-13-13-7 tanh bpnn, each member its own batch of the study's 200 Hz data; plain = one "
                           "job's step (bpnn, nn.CrossEntropyLoss, the project's fused adam), timed in the same "
                           "repeats, each timing about 10 ms of back-to-back calls")
            rows.append(row)
            _say(f"batched {mode} K={K}: {row['model_samples_per_s'] / 1e6:.2f} M model-samples/s, "
                 f"x{row['ratio_vs_plain_jobs']:.2f} K plain jobs")
    if compile_err is not None:
        rows.append({"mode": "compiled", "error": compile_err})
        _say(f"batched compiled: not measured ({compile_err})")
    return rows


# --------------------------------------------------------------------------------------------
def formulations_table(rows: list[dict]) -> str:
    lines = [("| formulation | K | forward ms | fwd+bwd ms | step ms | step model-samples/s | step x plain | "
              "fwd x plain | fwd+bwd x plain |"), "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    by = {}
    for r in rows:
        if "error" in r:
            continue
        by.setdefault((r["formulation"], r["K"]), {})[r["phase"]] = r
    for (name, K), ph in by.items():
        extra = f" (compile {ph['step']['compile_s']:.1f} s)" if ph["step"].get("compile_s") is not None else ""
        lines.append(f"| {name}{extra} | {K} | {ph['forward']['ms']:.3f} | {ph['forward_backward']['ms']:.3f} | "
                     f"{ph['step']['ms']:.3f} | {ph['step']['model_samples_per_s']:,.0f} | "
                     f"**{ph['step']['ratio_vs_plain']:.2f}** | {ph['forward']['ratio_vs_plain']:.2f} | "
                     f"{ph['forward_backward']['ratio_vs_plain']:.2f} |")
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['formulation']} | {r['K']} | failed: {r['error']} | | | | | | |")
    return "\n".join(lines)


def batched_table(rows: list[dict]) -> str:
    lines = ["| mode | K | step ms | model-samples/s | x K plain jobs | x same mode K=1 | compile s |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['mode']} | failed: {r['error']} | | | | | |")
            continue
        k1 = f"{r['ratio_vs_batched_k1']:.2f}" if "ratio_vs_batched_k1" in r else "-"
        cs = f"{r['compile_s']:.1f}" if "compile_s" in r else "-"
        lines.append(f"| {r['mode']} | {r['K']} | {r['step_ms']:.3f} | {r['model_samples_per_s']:,.0f} | "
                     f"**{r['ratio_vs_plain_jobs']:.2f}** | {k1} | {cs} |")
    ok = [r for r in rows if "error" not in r]
    if ok:
        lines.append(f"\nplain job step: {ok[0]['plain_step_ms']:.3f} ms ({ok[0]['plain_model_samples_per_s']:,.0f} "
                     "model-samples/s)")
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m ur10fd.bench.batched", description=__doc__.splitlines()[0])
    p.add_argument("--formulations", action="store_true", help="also compare the formulations (slow: compiles)")
    p.add_argument("--no-compile", action="store_true", help="leave torch.compile out")
    p.add_argument("--quick", action="store_true", help="few repeats (a smoke run, not a measurement)")
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads (default 1)")
    p.add_argument("--out", type=Path, default=None, help="write the rows as JSON here")
    a = p.parse_args(argv)
    if a.threads < 1:
        p.error(f"--threads must be >= 1, got {a.threads}")
    torch.set_flush_denormal(True)
    torch.set_num_threads(a.threads)
    from ur10fd.bench import machine_info

    res: dict = {"machine": machine_info(a.threads)}
    t0 = time.perf_counter()
    if a.formulations:
        res["formulations"] = bench_formulations(repeats=3 if a.quick else 61, compile=not a.no_compile)
        print(formulations_table(res["formulations"]) + "\n")
    res["batched"] = bench_batched(repeats=3 if a.quick else 101, compile=not a.no_compile)
    print(batched_table(res["batched"]))
    res["wall_s"] = time.perf_counter() - t0
    mi = res["machine"]
    print(f"\nmachine: {mi['cpu']}, torch {mi['torch']} on {mi['torch_threads']} thread(s), load average at start "
          f"{mi['load_average_at_start']}; {res['wall_s']:.0f} s")
    if a.out is not None:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
