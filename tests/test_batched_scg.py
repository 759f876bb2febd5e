"""Batched MATLAB trainscg (ur10fd.learn.batched_scg): K members trained as one computation follow
each member's own unbatched TrainSCG run (the project's Trainer), a stopped member does not move,
a member's state goes in and out as TrainSCG's state dict.

SCG is very sensitive to rounding (its curvature is a finite difference of gradients 5e-5 apart;
on these nets a 1e-16 difference in a gradient is 1e-9 in the weights after some 10 to 30
epochs), so the long comparisons use a closure that computes each member exactly as the
unbatched Trainer does (:func:`_member_closure`): what is compared is then the optimiser, bit for
bit. The batched hand-written gradient (``BatchedFeedForward.closure``) is compared over the first
epochs, before the rounding has grown.
"""

import copy

import pytest
import torch
from batched_data import N_TRAIN, N_VAL  # noqa: F401
from batched_data import flat as _flat
from batched_data import member_data as _data

from ur10fd.learn.batched import BatchedFeedForward
from ur10fd.learn.batched_scg import BatchedTrainSCG
from ur10fd.learn.data import FixedBatches
from ur10fd.learn.models import build_model
from ur10fd.learn.optim import TrainSCG, traingdx, trainscg
from ur10fd.learn.tasks import get_task
from ur10fd.learn.trainer import Trainer

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.script_method` is deprecated:DeprecationWarning")

SEEDS = (0, 1, 2, 3)
INITS = ("torch", "torch", "torch", "nguyen_widrow")  # the last member as MATLAB's initnw
BRANCHES = ("probe", "nonpositive", "success", "failure", "restart", "lowered", "raised")


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _members(dtype=torch.float64, seeds=SEEDS):
    out = []
    for s, init in zip(seeds, INITS):
        torch.manual_seed(s)  # as the training job: the model is built right after torch.manual_seed(cfg.seed)
        out.append(build_model("bpnn", 6, 7, init=init).to(dtype))
    return out


def _stacked(n: int = 4):
    data = [_data(k) for k in range(n)]
    return torch.stack([d[0] for d in data]), torch.stack([d[1] for d in data])


def _loss_fn(loss_scale: float):
    task = get_task("fault_class")
    return task.loss if loss_scale == 1.0 else (lambda out, y: task.loss(out, y) * loss_scale)


def _member_closure(bm: BatchedFeedForward, loss_scale: float = 1.0):
    """A batched closure computing every member as the Trainer's closure computes its unbatched job
    (its own FeedForward, autograd, the task's loss times loss_scale)."""
    shadows = [bm.member(k) for k in range(bm.n_members)]
    loss_fn = _loss_fn(loss_scale)
    data = [_data(k) for k in range(bm.n_members)]

    def closure():
        losses, grads = [], []
        for k, m in enumerate(shadows):
            with torch.no_grad():
                torch.nn.utils.vector_to_parameters(bm.flat[k].clone(), m.parameters())
            m.zero_grad(set_to_none=False)
            with torch.enable_grad():
                loss = loss_fn(m(data[k][0]), data[k][1])
                loss.backward()
            losses.append(loss.detach())
            grads.append(torch.cat([p.grad.reshape(-1) for p in m.parameters()]))
        return torch.stack(losses), torch.stack(grads)

    return closure


def _alone(member, optimizer, k: int, epochs: int, loss_scale: float = 1.0):
    """Member k trained by itself with the project's Trainer (full batch, no early stop): its
    TrainSCG loss (float64, not the Trainer's float32-rounded log) and weights after every epoch."""
    X, y, Xv, yv = _data(k)
    perfs, weights = [], []

    def on_epoch(record):
        perfs.append(optimizer.state["scg"]["perf"])
        weights.append(_flat(member))

    tr = Trainer(member, optimizer, FixedBatches(X, y, 7, batch_size=None), Xv, yv, epochs, epochs + 1,
                 on_epoch=on_epoch, loss_scale=loss_scale)
    tr.fit()
    assert tr.epoch == epochs
    return perfs, torch.stack(weights)


def _run(opt: BatchedTrainSCG, closure, epochs: int, active_for=lambda e: None):
    """Per-epoch losses (E, K), weights (E, K, P) and the number of members each branch took."""
    perfs, weights, counts = [], [], dict.fromkeys(BRANCHES, 0)
    for e in range(epochs):
        perfs.append(opt.step(closure, active_for(e)))
        weights.append(opt.model.flat.clone())
        for name in BRANCHES:
            counts[name] += int(opt.branches[name].sum())
    return torch.stack(perfs), torch.stack(weights), counts


def _same_member_state(a: dict, b: dict) -> None:
    sa, sb = a["state"]["scg"], b["state"]["scg"]
    assert sa.keys() == sb.keys()
    for key, v in sa.items():
        if isinstance(v, torch.Tensor):
            assert v.dtype == sb[key].dtype and torch.equal(v, sb[key]), key
        else:
            assert type(v) is type(sb[key]) and v == sb[key], key
    assert a["param_groups"] == b["param_groups"]


# --------------------------------------------------------------------------------------------
# (1) every member as if alone
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("loss_scale,epochs", [pytest.param(1.0, 400, marks=pytest.mark.slow), (1 / 7, 150)])
def test_trainscg_training_equals_each_member_alone(loss_scale, epochs):
    """400 epochs pass the restart to steepest descent at epoch P = 371; every branch of trainscg
    is taken (and taken alike: the trajectories agree at every epoch)."""
    members = _members()
    bm = BatchedFeedForward.from_members(members)
    opt = BatchedTrainSCG(bm)
    perfs, weights, counts = _run(opt, _member_closure(bm, loss_scale), epochs)
    assert all(counts[n] > 0 for n in BRANCHES if n != "restart" or epochs > bm.n_params), counts
    # the hand-written batched gradient: the same trajectory until the rounding has grown
    fast = BatchedFeedForward.from_members(members)
    X, y = _stacked()
    f_perfs, f_weights, _ = _run(BatchedTrainSCG(fast), fast.closure(X, y, loss_scale), 6)
    for k, m in enumerate(members):
        ref = trainscg(m.parameters())
        r_perfs, r_weights = _alone(m, ref, k, epochs, loss_scale)
        err_w = float((weights[:, k] - r_weights).abs().max())
        err_p = max(abs(float(p) - r) for p, r in zip(perfs[:, k], r_perfs))
        assert err_w <= 1e-9 and err_p <= 1e-9, (k, err_w, err_p)
        assert float((r_weights[-1] - r_weights[0]).abs().max()) > 0.1 and r_perfs[-1] < 0.5 * r_perfs[0]  # it trained
        # the exported state is the unbatched optimiser's own
        mine = opt.member_state_dict(k)
        assert mine["state"]["scg"]["epoch"] == ref.state["scg"]["epoch"] == epochs
        assert mine["state"]["scg"]["success"] == ref.state["scg"]["success"]
        for key in ("X", "gX", "dX"):
            assert float((mine["state"]["scg"][key] - ref.state["scg"][key]).abs().max()) <= 1e-9, key
        for key in ("lambdak", "lambdab", "deltak"):
            a, b = mine["state"]["scg"][key], ref.state["scg"][key]
            assert abs(a - b) <= 1e-9 * max(abs(b), 1e-300), key
        assert float((f_weights[:, k] - r_weights[:6]).abs().max()) <= 1e-9
        assert max(abs(float(p) - r) for p, r in zip(f_perfs[:, k], r_perfs)) <= 1e-9


def test_float32_group_equals_each_member_alone():
    """float32 weights, float64 SCG state (as TrainSCG keeps it)."""
    epochs = 40
    members = _members(torch.float32)
    bm = BatchedFeedForward.from_members(members)
    opt = BatchedTrainSCG(bm)
    perfs, weights, _ = _run(opt, _member_closure(bm), epochs)
    assert opt.X.dtype == torch.float64 and bm.flat.dtype == torch.float32
    for k, m in enumerate(members):
        r_perfs, r_weights = _alone(m, trainscg(m.parameters()), k, epochs)
        assert float((weights[:, k] - r_weights).abs().max()) <= 1e-9
        assert max(abs(float(p) - r) for p, r in zip(perfs[:, k], r_perfs)) <= 1e-9


# --------------------------------------------------------------------------------------------
# (2) a stopped member does not move; a member that has not started starts when it is active
# --------------------------------------------------------------------------------------------
def test_inactive_member_does_not_move():
    n0, n1, n2 = 5, 25, 25
    members = _members()
    X, y = _stacked()
    # reference: every member active throughout
    ref_bm = BatchedFeedForward.from_members(members)
    ref = BatchedTrainSCG(ref_bm)
    r_perfs, r_weights, _ = _run(ref, ref_bm.closure(X, y), n1 + n2)
    ref2 = BatchedTrainSCG(BatchedFeedForward.from_members(members))
    _run(ref2, ref2.model.closure(X, y), n1)
    # member 3 waits n0 epochs before it starts, member 2 stops after n1
    bm = BatchedFeedForward.from_members(members)
    opt = BatchedTrainSCG(bm)
    closure = bm.closure(X, y)
    start = bm.flat[3].clone()
    for e in range(n0):
        opt.step(closure, torch.tensor([True, True, True, False]))
        assert torch.equal(bm.flat[3], start) and not bool(opt.started[3]) and int(opt.epoch[3]) == 0
    for e in range(n0, n1):
        opt.step(closure)
    frozen = {name: getattr(opt, name)[2].clone() for name in ("X", "gX", "dX", "perf", "success", "lambdak",
                                                                "lambdab", "deltak", "epoch", "started")}
    frozen_flat = bm.flat[2].clone()
    mask = torch.tensor([True, True, False, True])
    for e in range(n2):
        perf = opt.step(closure, mask)
        assert torch.equal(bm.flat[2], frozen_flat) and float(perf[2]) == float(frozen["perf"])
        for name, v in frozen.items():
            assert torch.equal(getattr(opt, name)[2], v), name
    # member 2 is member 2 after n1 epochs; 0 and 1 went on undisturbed; 3 trained n1 + n2 - n0 epochs
    assert torch.equal(bm.flat[2], ref2.model.flat[2]) and torch.equal(opt.X[2], ref2.X[2])
    assert int(opt.epoch[2]) == n1 and int(opt.epoch[0]) == n1 + n2 and int(opt.epoch[3]) == n1 + n2 - n0
    for k in (0, 1):
        assert torch.equal(bm.flat[k], r_weights[-1, k]) and float(opt.perf[k]) == float(r_perfs[-1, k])
    assert torch.equal(bm.flat[3], r_weights[n1 + n2 - n0 - 1, 3])
    assert float((bm.flat[2] - r_weights[-1, 2]).abs().max()) > 1e-3  # the stop did something
    # every member stopped: nothing changes, and the losses come back as they were
    before = (bm.flat.clone(), opt.state_dict())
    perf = opt.step(closure, torch.zeros(4, dtype=torch.bool))
    assert torch.equal(bm.flat, before[0]) and torch.equal(perf, before[1]["perf"])
    after = opt.state_dict()
    assert all(torch.equal(after[n], before[1][n]) for n in after if isinstance(after[n], torch.Tensor))


# --------------------------------------------------------------------------------------------
# (3) a member out to an unbatched TrainSCG and back
# --------------------------------------------------------------------------------------------
def test_member_state_dict_round_trip():
    n1, n2, k = 30, 12, 1
    members = _members()
    bm = BatchedFeedForward.from_members(members)
    opt = BatchedTrainSCG(bm)
    closure = _member_closure(bm)
    # a fresh group exports TrainSCG's fresh state
    assert opt.member_state_dict(k) == trainscg(members[k].parameters()).state_dict()
    _run(opt, closure, n1)
    # jump member k's iteration count to just before P so that the continuation restarts the
    # search direction (a state TrainSCG itself would continue from just the same)
    sd = opt.member_state_dict(k)
    sd["state"]["scg"]["epoch"] = bm.n_params - 4
    opt.load_member_state_dict(k, copy.deepcopy(sd))
    _same_member_state(opt.member_state_dict(k), sd)
    model_sd = bm.member_state_dict(k)
    group_sd, group_flat = opt.state_dict(), bm.flat.clone()
    # unbatched: the exported weights and optimiser state, continued by the project's Trainer
    m = build_model("bpnn", 6, 7).double()
    m.load_state_dict(model_sd)
    ref = TrainSCG(m.parameters())
    ref.load_state_dict(copy.deepcopy(sd))
    r_perfs, r_weights = _alone(m, ref, k, n2)
    # batched: the same group going on
    perfs, weights, counts = _run(opt, closure, n2)
    assert counts["restart"] == 1  # member k's, at its epoch P
    assert float((weights[:, k] - r_weights).abs().max()) <= 1e-9
    assert max(abs(float(p) - r) for p, r in zip(perfs[:, k], r_perfs)) <= 1e-9
    assert opt.member_state_dict(k)["state"]["scg"]["epoch"] == ref.state["scg"]["epoch"] == bm.n_params + n2 - 4
    # the member alone in another group (other seeds), the others stopped: the same again
    other = BatchedFeedForward.from_members(_members(seeds=(7, 8, 9, 10)))
    o_opt = BatchedTrainSCG(other, sigma=1e-4, lambda_=1e-6)
    other.load_member_state_dict(k, model_sd)
    o_opt.load_member_state_dict(k, copy.deepcopy(sd))
    assert float(o_opt.sigma[k]) == 5e-5 and float(o_opt.lambda_[k]) == 5e-7
    only_k = torch.tensor([i == k for i in range(4)])
    _, o_weights, _ = _run(o_opt, _member_closure(other), n2, lambda e: only_k)
    assert float((o_weights[:, k] - r_weights).abs().max()) <= 1e-9
    # the whole group's state: a fresh optimiser loaded from it goes on as the group did
    again = BatchedFeedForward.from_members(members)
    again.flat.copy_(group_flat)
    a_opt = BatchedTrainSCG(again)
    a_opt.load_state_dict(group_sd)
    _, a_weights, _ = _run(a_opt, _member_closure(again), n2)
    assert torch.equal(a_weights, weights)
    # a member put back unstarted starts again from its weights
    opt.load_member_state_dict(k, trainscg(members[k].parameters()).state_dict())
    assert not bool(opt.started[k]) and int(opt.epoch[k]) == 0
    opt.step(closure)
    assert bool(opt.started[k]) and int(opt.epoch[k]) == 1 and int(opt.epoch[0]) == n1 + n2 + 1


# --------------------------------------------------------------------------------------------
# (4) refusals
# --------------------------------------------------------------------------------------------
def _one_line(excinfo) -> str:
    text = str(excinfo.value)
    assert "\n" not in text
    return text


def test_refusals():
    bm = BatchedFeedForward.from_members(_members())
    X, y = _stacked()
    bad = [
        (dict(sigma=[1e-5, 1e-5, 1e-5]), "sigma must be one number or 4"),
        (dict(lambda_=[1e-7] * 5), "lambda_ must be one number or 4"),
        (dict(sigma=float("nan")), "sigma must be finite"),
        (dict(lambda_=[1e-7, float("inf"), 1e-7, 1e-7]), "lambda_ must be finite"),
        (dict(sigma=0.0), "sigma must be > 0"),
        (dict(lambda_=[1e-7, -1e-7, 1e-7, 1e-7]), "lambda_ >= 0"),
    ]
    for kw, text in bad:
        with pytest.raises(ValueError, match=text) as e:
            BatchedTrainSCG(bm, **kw)
        _one_line(e)
    opt = BatchedTrainSCG(bm, sigma=[5e-5, 1e-4, 5e-5, 2e-5])
    with pytest.raises(ValueError, match="active must have 4") as e:
        opt.step(bm.closure(X, y), torch.tensor([True, False]))
    _one_line(e)
    with pytest.raises(ValueError, match=r"closure must return losses \(4,\) and gradients \(4, 371\)") as e:
        opt.step(lambda: (torch.zeros(4), torch.zeros(4, 5)))
    _one_line(e)
    opt.step(bm.closure(X, y))
    with pytest.raises(ValueError, match="member index") as e:
        opt.member_state_dict(4)
    _one_line(e)
    good = opt.member_state_dict(0)
    with pytest.raises(ValueError, match="member index") as e:
        opt.load_member_state_dict(-1, good)
    _one_line(e)
    m = _members()[0]
    states = [
        (traingdx(m.parameters()).state_dict(), "not a TrainSCG state dict"),
        ({"state": {}}, "not a TrainSCG state dict"),
        (trainscg(list(m.parameters())[:2]).state_dict(), "one member of this architecture"),
    ]
    wrong_x = copy.deepcopy(good)
    wrong_x["state"]["scg"]["X"] = torch.zeros(10, dtype=torch.float64)
    wrong_sigma = copy.deepcopy(good)
    wrong_sigma["param_groups"][0]["sigma"] = -1.0
    nan_lambda = copy.deepcopy(good)
    nan_lambda["state"]["scg"]["lambdak"] = float("nan")
    states += [(wrong_x, "X must be a tensor of 371"), (wrong_sigma, "sigma must be > 0"),
               (nan_lambda, "lambdak must be a number")]
    before = opt.state_dict()
    for sd, text in states:
        with pytest.raises(ValueError, match=text) as e:
            opt.load_member_state_dict(1, sd)
        _one_line(e)
    after = opt.state_dict()  # a refused state changed nothing
    assert all(torch.equal(after[n], before[n]) for n in after if isinstance(after[n], torch.Tensor))
    group = opt.state_dict()
    with pytest.raises(ValueError, match="kind must be 'trainscg'") as e:
        opt.load_state_dict({"kind": "traingdx"})
    _one_line(e)
    group["dX"] = group["dX"][:3]
    with pytest.raises(ValueError, match=r"dX must be a tensor of shape \(4, 371\)") as e:
        opt.load_state_dict(group)
    _one_line(e)
