"""Batched training (ur10fd.learn.batched): K members trained as one computation end where each
member trained alone ends (float64, the project's own Trainer and optimisers), a stopped member
does not move, members go in and out exactly."""

import copy

import pytest
import torch
from batched_data import N_TRAIN, N_VAL  # noqa: F401
from batched_data import flat as _flat
from batched_data import member_data as _data

from ur10fd.learn import batched
from ur10fd.learn.batched import (
    BatchedAdam,
    BatchedFeedForward,
    BatchedTrainGDX,
    adam_step,
    compile_adam_step,
)
from ur10fd.learn.data import FixedBatches
from ur10fd.learn.models import build_model
from ur10fd.learn.optim import adam, traingdx
from ur10fd.learn.trainer import Trainer

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.script_method` is deprecated:DeprecationWarning")

SEEDS = (0, 1, 2, 3)


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """Tiny tensors: one intra-op thread (as a training job's trainer.threads=1); with two, a busy
    neighbour on a 2-core machine makes every small operation wait for the second thread."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _members(seeds=SEEDS, dtype=torch.float64, **kw):
    out = []
    for s in seeds:
        torch.manual_seed(s)  # as the training job: the model is built right after torch.manual_seed(cfg.seed)
        out.append(build_model("bpnn", 6, 7, **kw).to(dtype))
    return out


def _alone(member, optimizer, k: int, epochs: int, batch_size):
    """Member k trained by itself with the project's Trainer (patience > epochs: no early stop)."""
    X, y, Xv, yv = _data(k)
    src = FixedBatches(X, y, 7, batch_size=batch_size, seed=SEEDS[k] + 1)
    tr = Trainer(member, optimizer, src, Xv, yv, epochs, epochs + 1)
    tr.fit()
    return tr


def _sources(batch_size):
    return [FixedBatches(*_data(k)[:2], 7, batch_size=batch_size, seed=s + 1) for k, s in enumerate(SEEDS)]


def _batched_epochs(bm, step, sources, epochs, active_for=lambda epoch: None):
    for epoch in range(epochs):
        for batches in zip(*sources):
            X = torch.stack([b[0] for b in batches])
            y = torch.stack([b[1] for b in batches])
            step(X, y, active_for(epoch))


# --------------------------------------------------------------------------------------------
# members in and out
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("init", ["torch", "nguyen_widrow"])
def test_from_members_member_round_trip_exact(dtype, init):
    members = _members(dtype=dtype, init=init)
    bm = BatchedFeedForward.from_members(members)
    assert bm.flat.shape == (len(SEEDS), sum(p.numel() for p in members[0].parameters())) and bm.dtype == dtype
    rng = torch.get_rng_state()
    for k, m in enumerate(members):
        assert torch.equal(bm.flat[k], _flat(m))
        back = bm.member(k)
        assert type(back) is type(m) and back.activation == m.activation
        a, b = back.state_dict(), m.state_dict()
        assert a.keys() == b.keys() and all(torch.equal(a[n], b[n]) and a[n].dtype == b[n].dtype for n in a)
    assert torch.equal(torch.get_rng_state(), rng)  # member() consumes no global random numbers
    # distinct seeds give distinct members; a member's own seed gives it back
    assert not torch.equal(bm.flat[0], bm.flat[1])
    # load_member_state_dict puts a member back in place
    other = BatchedFeedForward.from_members(_members(seeds=(9, 9, 9, 9), dtype=dtype, init=init))
    for k, m in enumerate(members):
        other.load_member_state_dict(k, m.state_dict())
    assert torch.equal(other.flat, bm.flat) and torch.equal(other.in_gain, bm.in_gain)


def test_forward_and_gradient_equal_each_member():
    members = _members()
    bm = BatchedFeedForward.from_members(members)
    g = torch.Generator().manual_seed(3)
    X = torch.rand(4, 50, 6, generator=g, dtype=torch.float64)
    y = torch.randint(0, 7, (4, 50), generator=g)
    logits = bm(X)
    losses, grad = bm.loss_and_grad(X, y, loss_scale=1 / 7)
    for k, m in enumerate(members):
        m.zero_grad()
        out = m(X[k])
        loss = torch.nn.functional.cross_entropy(out, y[k]) / 7
        loss.backward()
        assert torch.allclose(logits[k], out.detach(), rtol=0, atol=1e-14)
        assert abs(float(losses[k]) - float(loss.detach())) < 1e-14
        assert torch.allclose(grad[k], torch.cat([p.grad.reshape(-1) for p in m.parameters()]), rtol=0, atol=1e-14)
    # the autograd route (any activation / task loss) gives the same numbers
    l2, g2 = bm.loss_and_grad(X, y, loss_scale=1 / 7, loss_fn=torch.nn.functional.cross_entropy)
    assert torch.allclose(l2, losses, rtol=0, atol=1e-14) and torch.allclose(g2, grad, rtol=0, atol=1e-14)


@pytest.mark.parametrize("activation", ["sigmoid", "relu", "gelu", "fast_tanh"])
def test_other_activations_gradient(activation):
    members = _members(activation="tanh" if activation == "fast_tanh" else activation)
    bm = BatchedFeedForward.from_members(members, fast_tanh=activation == "fast_tanh")
    g = torch.Generator().manual_seed(4)
    X = torch.rand(4, 30, 6, generator=g, dtype=torch.float64)
    y = torch.randint(0, 7, (4, 30), generator=g)
    _, grad = bm.loss_and_grad(X, y)
    for k, m in enumerate(members):
        m.zero_grad()
        torch.nn.functional.cross_entropy(m(X[k]), y[k]).backward()
        assert torch.allclose(grad[k], torch.cat([p.grad.reshape(-1) for p in m.parameters()]), rtol=0, atol=1e-13)


# --------------------------------------------------------------------------------------------
# Adam
# --------------------------------------------------------------------------------------------
def test_adam_step_equals_torch_adam_per_member():
    """Per step, from the same state and gradient: member k's update is torch.optim.Adam's to 1e-12
    (per-member learning rates and weight decay; the project's fused adam)."""
    members = _members()
    bm = BatchedFeedForward.from_members(members)
    lrs, wds = [0.01, 0.003, 0.05, 0.02], [0.0, 1e-3, 0.0, 1e-2]
    opt = BatchedAdam(bm, lr=lrs, weight_decay=wds)
    refs = [adam(m.parameters(), lr=lr, weight_decay=wd) for m, lr, wd in zip(members, lrs, wds)]
    assert all(r.defaults.get("fused") for r in refs)  # the reference is the project's own (fused) Adam
    g = torch.Generator().manual_seed(7)
    for _ in range(25):
        grad = torch.randn(bm.flat.shape, generator=g, dtype=torch.float64)
        opt.step(grad)
        for k, (m, r) in enumerate(zip(members, refs)):
            off = 0
            for p in m.parameters():
                p.grad = grad[k, off:off + p.numel()].view_as(p).clone()
                off += p.numel()
            r.step()
            assert float((bm.flat[k] - _flat(m)).abs().max()) < 1e-12
        # keep the per-step comparison from one state: the batched weights become the reference's
        bm.flat.copy_(torch.stack([_flat(m) for m in members]))


def test_adam_training_equals_each_member_alone():
    epochs, bs = 60, 48  # 300 steps
    members = _members()
    bm = BatchedFeedForward.from_members(members)
    opt = BatchedAdam(bm, lr=0.01)
    _batched_epochs(bm, lambda X, y, a: adam_step(bm, opt, X, y, a), _sources(bs), epochs)
    for k, m in enumerate(members):
        tr = _alone(m, adam(m.parameters(), lr=0.01), k, epochs, bs)
        assert tr.epoch == epochs
        err = float((bm.flat[k] - _flat(m)).abs().max())
        assert err < 1e-9, (k, err)
        assert float((bm.flat[k] - _flat(_members()[k])).abs().max()) > 0.1  # it did train
        # the exported optimiser state is the unbatched optimiser's state
        ref = adam(m.parameters(), lr=0.01)
        ref.load_state_dict(opt.member_state_dict(k))
        ours = tr.optimizer.state_dict()["state"]
        for i, st in ref.state_dict()["state"].items():
            assert float(st["step"]) == float(ours[i]["step"]) == epochs * 5
            assert torch.allclose(st["exp_avg"], ours[i]["exp_avg"], rtol=0, atol=1e-9)
            assert torch.allclose(st["exp_avg_sq"], ours[i]["exp_avg_sq"], rtol=0, atol=1e-9)


def test_adam_stopped_member_does_not_move_and_resume_round_trip():
    bs, n1, n2 = 48, 10, 20
    members = _members()
    bm = BatchedFeedForward.from_members(members)
    opt = BatchedAdam(bm, lr=0.01)
    sources = _sources(bs)
    step = lambda X, y, a: adam_step(bm, opt, X, y, a)
    _batched_epochs(bm, step, sources, n1)
    frozen = (bm.flat[1].clone(), opt.exp_avg[1].clone(), opt.exp_avg_sq[1].clone(), float(opt.steps[1]))
    exported = (bm.member_state_dict(1), opt.member_state_dict(1))
    active = torch.tensor([True, False, True, True])
    _batched_epochs(bm, step, sources, n2, lambda e: active)
    assert torch.equal(bm.flat[1], frozen[0]) and torch.equal(opt.exp_avg[1], frozen[1])
    assert torch.equal(opt.exp_avg_sq[1], frozen[2]) and float(opt.steps[1]) == frozen[3] == n1 * 5
    assert float(opt.steps[0]) == (n1 + n2) * 5
    # the others went on as if alone for n1 + n2 epochs; member 1 is member 1 alone after n1
    for k, m in enumerate(members):
        _alone(m, adam(m.parameters(), lr=0.01), k, n1 if k == 1 else n1 + n2, bs)
        assert float((bm.flat[k] - _flat(m)).abs().max()) < 1e-9
    # the stopped member's exported state resumes unbatched exactly where batched would go on
    m1 = bm.member(1)
    m1.load_state_dict(exported[0])
    ref = adam(m1.parameters(), lr=0.01)
    ref.load_state_dict(exported[1])
    fresh = BatchedFeedForward.from_members(_members())
    fopt = BatchedAdam(fresh, lr=0.01)
    fresh.load_member_state_dict(1, exported[0])
    fopt.load_member_state_dict(1, exported[1])
    X, y = _data(1)[:2]
    for i in range(5):
        ref.zero_grad(set_to_none=True)
        torch.nn.functional.cross_entropy(m1(X[i * bs:(i + 1) * bs]), y[i * bs:(i + 1) * bs]).backward()
        ref.step()
        Xb = X[i * bs:(i + 1) * bs].expand(4, bs, 6)
        adam_step(fresh, fopt, Xb, y[i * bs:(i + 1) * bs].expand(4, bs), torch.tensor([False, True, False, False]))
    assert float((fresh.flat[1] - _flat(m1)).abs().max()) < 1e-12


# --------------------------------------------------------------------------------------------
# traingdx
# --------------------------------------------------------------------------------------------
GDX = dict(lr=[0.01, 0.02, 0.005, 0.015], momentum=[0.9, 0.8, 0.9, 0.9])


def _gdx_batched(bm, opt, epochs, active_for=lambda e: None):
    data = [_data(k) for k in range(len(SEEDS))]
    X = torch.stack([d[0] for d in data])
    y = torch.stack([d[1] for d in data])
    closure = bm.closure(X, y)
    perfs = [opt.step(closure, active_for(e)) for e in range(epochs)]
    return perfs


def test_traingdx_training_equals_each_member_alone():
    epochs = 300
    members = _members()
    bm = BatchedFeedForward.from_members(members)
    opt = BatchedTrainGDX(bm, **GDX)
    perfs = _gdx_batched(bm, opt, epochs)
    for k, m in enumerate(members):
        ref = traingdx(m.parameters(), lr=GDX["lr"][k], momentum=GDX["momentum"][k])
        tr = _alone(m, ref, k, epochs, None)
        err = float((bm.flat[k] - _flat(m)).abs().max())
        assert err < 1e-9, (k, err)
        st = ref.state["gdx"]
        # the step-rejection and learning-rate logic ran, and ran alike
        assert st["rejected"] > 0 and st["accepted"] > 0
        assert (int(opt.rejected[k]), int(opt.accepted[k])) == (st["rejected"], st["accepted"])
        assert abs(float(opt.lr[k]) - ref.param_groups[0]["lr"]) <= 1e-9 * ref.param_groups[0]["lr"]
        assert abs(float(perfs[-1][k]) - st["perf"]) < 1e-12
        # (the Trainer logs TrainGDX's loss through a default-dtype tensor: float32-rounded)
        assert abs(float(perfs[-1][k]) - tr.history[-1]["train_loss"]) < 1e-6 * st["perf"]
        # the exported state is the unbatched optimiser's
        exp = traingdx(m.parameters())
        exp.load_state_dict(opt.member_state_dict(k))
        assert exp.state["gdx"]["rejected"] == st["rejected"] and exp.param_groups[0]["momentum"] == GDX["momentum"][k]
        for p in m.parameters():
            assert torch.allclose(exp.state[p]["dX"], ref.state[p]["dX"], rtol=0, atol=1e-9)


def test_traingdx_stopped_member_does_not_move():
    n1, n2 = 40, 60
    members = _members()
    bm = BatchedFeedForward.from_members(members)
    mask = torch.tensor([True, True, False, True])
    opt = BatchedTrainGDX(bm, **GDX)
    _gdx_batched(bm, opt, n1)
    snap = dict(flat=bm.flat[2].clone(), lr=float(opt.lr[2]), dX=opt.dX[2].clone(), grad=opt.grad[2].clone(),
                perf=float(opt.perf[2]))
    _gdx_batched(bm, opt, n2, lambda e: mask)
    assert torch.equal(bm.flat[2], snap["flat"]) and float(opt.lr[2]) == snap["lr"]
    assert torch.equal(opt.dX[2], snap["dX"]) and torch.equal(opt.grad[2], snap["grad"])
    assert float(opt.perf[2]) == snap["perf"] and int(opt.accepted[2] + opt.rejected[2]) == n1
    for k, m in enumerate(members):
        _alone(m, traingdx(m.parameters(), lr=GDX["lr"][k], momentum=GDX["momentum"][k]), k,
               n1 if k == 2 else n1 + n2, None)
        assert float((bm.flat[k] - _flat(m)).abs().max()) < 1e-9


# --------------------------------------------------------------------------------------------
# torch.compile
# --------------------------------------------------------------------------------------------
def test_compiled_adam_step_equals_each_member_alone():
    """The compiled step (fused reductions in the backward) trains as each member alone; one
    compile (some 10 s with an empty inductor cache, 2 to 4 s with a warm one). Its masked call
    is compiled and checked in the slow test below."""
    bs, epochs = 48, 20
    members = _members()
    bm = BatchedFeedForward.from_members(members)
    opt = BatchedAdam(bm, lr=0.01)
    step = compile_adam_step(bm, opt)
    _batched_epochs(bm, step, _sources(bs), epochs)
    assert step.compiled.compiled is True  # it did compile (this CPU has inductor)
    assert float(opt.steps[0]) == epochs * 5
    for k, m in enumerate(members):
        _alone(m, adam(m.parameters(), lr=0.01), k, epochs, bs)
        assert float((bm.flat[k] - _flat(m)).abs().max()) < 1e-9
    # another group in the same process (the launcher's case) reuses the compiled graph with its
    # own tensors and learning rates, not the first group's
    other = BatchedFeedForward.from_members(_members(seeds=(5, 6, 7, 8)))
    eager = copy.deepcopy(other)
    o_c, o_e = BatchedAdam(other, lr=[0.02, 0.01, 0.005, 0.03]), BatchedAdam(eager, lr=[0.02, 0.01, 0.005, 0.03])
    step2 = compile_adam_step(other, o_c)
    _batched_epochs(other, step2, _sources(bs), 2)
    _batched_epochs(eager, lambda X, y, a: adam_step(eager, o_e, X, y, a), _sources(bs), 2)
    assert step2.compiled.compiled is True
    assert float((other.flat - eager.flat).abs().max()) < 1e-12 and not torch.equal(other.flat, bm.flat)


@pytest.mark.slow
def test_compiled_step_survives_more_variants_than_dynamo_default():
    """A sweep's process sees many (batch shape, masked or not) variants: more than dynamo's
    default recompile limit (8) must still compile, not fail mid-training."""
    a = BatchedFeedForward.from_members(_members(seeds=(0, 1), dtype=torch.float32))
    b = copy.deepcopy(a)
    oa, ob = BatchedAdam(a), BatchedAdam(b)
    step = compile_adam_step(b, ob)
    X, y = torch.stack([_data(k)[0] for k in range(2)]), torch.stack([_data(k)[1] for k in range(2)])
    for n in range(20, 25):  # 5 batch shapes x masked or not: 10 variants
        for active in (None, torch.tensor([True, False])):
            step(X[:, :n], y[:, :n], active)
            adam_step(a, oa, X[:, :n], y[:, :n], active)
    assert step.compiled.compiled is True
    assert float((a.flat - b.flat).abs().max()) < 1e-5
    assert float(ob.steps[1]) == 5 and float(ob.steps[0]) == 10  # the masked calls left member 1 alone


@pytest.mark.slow
def test_compiled_traingdx_closure_equals_eager():
    from ur10fd.learn.batched import compile_loss_and_grad

    a, b = (BatchedFeedForward.from_members(_members()) for _ in range(2))
    oa, ob = BatchedTrainGDX(a, **GDX), BatchedTrainGDX(b, **GDX)
    _gdx_batched(a, oa, 150)
    fn = compile_loss_and_grad(b)
    data = [_data(k) for k in range(len(SEEDS))]
    X, y = torch.stack([d[0] for d in data]), torch.stack([d[1] for d in data])
    for _ in range(150):
        ob.step(lambda: fn(X, y))
    assert fn.compiled.compiled is True and torch.equal(oa.rejected, ob.rejected)
    assert float((a.flat - b.flat).abs().max()) < 1e-9


def test_compile_failure_falls_back_to_eager(monkeypatch, caplog):
    def broken_compile(fn, **kw):
        def run(*a):
            raise RuntimeError("no C++ compiler here")
        return run

    monkeypatch.setattr(batched.torch, "compile", broken_compile)
    monkeypatch.setattr(batched, "_CORES", {})  # nothing compiled earlier in this session
    monkeypatch.setattr(batched, "_SEEN", set())
    a, b = (BatchedFeedForward.from_members(_members()) for _ in range(2))
    oa, ob = BatchedAdam(a), BatchedAdam(b)
    step = compile_adam_step(b, ob)
    X, y = torch.stack([_data(k)[0][:48] for k in range(4)]), torch.stack([_data(k)[1][:48] for k in range(4)])
    with caplog.at_level("WARNING", logger="ur10fd.train"):
        for _ in range(3):
            assert torch.equal(step(X, y), adam_step(a, oa, X, y))
    assert step.compiled.compiled is False and "no C++ compiler here" in caplog.text
    assert torch.equal(a.flat, b.flat)


# --------------------------------------------------------------------------------------------
# float32 and refusals
# --------------------------------------------------------------------------------------------
def test_float32_group_tracks_the_unbatched_runs():
    """float32 (the default) is chaotic over long runs; over 50 Adam steps the members stay within
    float32 rounding of the unbatched runs."""
    epochs, bs = 10, 48
    members = _members(dtype=torch.float32)
    bm = BatchedFeedForward.from_members(members)
    opt = BatchedAdam(bm, lr=0.01)
    _batched_epochs(bm, lambda X, y, a: adam_step(bm, opt, X, y, a), _sources(bs), epochs)
    for k, m in enumerate(members):
        _alone(m, adam(m.parameters(), lr=0.01), k, epochs, bs)
        assert float((bm.flat[k] - _flat(m)).abs().max()) < 1e-4


def test_refusals():
    a = _members(seeds=(0,))[0]
    with pytest.raises(ValueError, match="one architecture"):
        BatchedFeedForward.from_members([a, build_model("bpnn", 6, 7, hidden=(13, 12)).double()])
    with pytest.raises(ValueError, match="dtype"):
        BatchedFeedForward.from_members([a, copy.deepcopy(a).float()])
    with pytest.raises(ValueError, match="dropout"):
        BatchedFeedForward.from_members([build_model("mlp", 6, 7, hidden=(8,), dropout=0.1)])
    with pytest.raises(ValueError, match="at least one"):
        BatchedFeedForward.from_members([])
    bm = BatchedFeedForward.from_members([a, a])
    with pytest.raises(ValueError, match="inputs must be"):
        bm(torch.zeros(3, 5, 6, dtype=torch.float64))
    with pytest.raises(ValueError, match="lr must be one number or 2"):
        BatchedAdam(bm, lr=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="active must have 2"):
        BatchedAdam(bm).step(torch.zeros_like(bm.flat), torch.tensor([True]))
    with pytest.raises(ValueError, match="member index"):
        bm.member(2)


def test_bench_batched_rows():
    """The benchmark section runs and its rows are sane (a smoke run: no compile, 2 repeats)."""
    from ur10fd.bench.batched import batched_table, bench_batched

    rows = bench_batched(ks=(1, 2), repeats=2, compile=False)
    assert [(r["mode"], r["K"]) for r in rows] == [("eager", 1), ("eager", 2)]
    for r in rows:
        assert r["model_samples_per_s"] > 0 and r["ratio_vs_plain_jobs"] > 0 and r["step_ms"] > 0
        rate = r["K"] * r["batch"] / (r["step_ms"] / 1e3)
        assert abs(r["model_samples_per_s"] - rate) < 1e-6 * rate
    assert rows[0]["ratio_vs_batched_k1"] == 1.0
    assert "| eager | 2 |" in batched_table(rows)
