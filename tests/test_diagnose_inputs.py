"""Diagnoser.check_inputs and the chunked Diagnoser.diagnose / outputs on a user's motion (issue 23 D10-D15).

Chunking (``ur10fd.io.checkpoint.DIAGNOSE_CHUNK``) changes nothing beyond rounding: per-sample
models, the shipped window model, a TCN, an edge-padded window model and a GRU (whose hidden state
has to be carried); every refusal is one ``ValueError`` line naming the value and, in a later
chunk, the right row; N = 0 gives empty answers of the right width; inputs are never written to
(read-only numpy arrays, float32, non-contiguous and negative-stride inputs work).

The motions are small (a few hundred samples) and built from the arm's FK of joint angles within
its limits: a smooth random walk with a 0.5 deg offset on one joint from halfway on."""

import copy
import dataclasses
import math
import warnings

import numpy as np
import pytest
import torch

from ur10fd import _checks
from ur10fd.io import checkpoint
from ur10fd.io.checkpoint import load_diagnoser
from ur10fd.learn.models import build_model
from ur10fd.learn.sequence import GRUModel

#: samples of a motion: prime, so that no chunk size below divides it (a short last chunk)
N = 337
#: samples of a motion diagnosed one sample a chunk (prime, longer than the receptive fields below)
N_ONE = 61
#: chunk sizes: one sample, shorter than the receptive fields of the window / TCN models (so a
#: chunk's context reaches back over several chunks), longer than them
CHUNKS = (1, 7, 50)
#: the row a bad value is put at, in a later chunk (not the first) when the chunk is 50
ROW = 137
LATER_CHUNK = 50


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Many tiny ops (chunks of one sample): one intra-op thread (the machine's few cores are shared
    with other processes, and every op of a multi-threaded loop waits for them); restored after."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


@pytest.fixture(scope="module")
def models():
    """The shipped models, and random sequence models on ``workspace_seq``'s features and scaler
    (evidence, 30 columns): a GRU (no shipped model is one), a TCN, an edge-padded window MLP."""
    out = {name: load_diagnoser(name) for name in ("study", "workspace", "workspace_multi", "workspace_seq")}
    base = out["workspace_seq"]
    F, C = len(base.feature_names), len(base.class_names)
    for name, kind, kw in (("gru", "gru", dict(hidden_size=16, num_layers=2)),
                           ("tcn", "tcn", dict(channels=8, kernel_size=3, dilations=[1, 2, 4])),
                           ("window_edge", "window_mlp", dict(window=12, hidden=[16], padding="edge"))):
        torch.manual_seed(0)
        out[name] = dataclasses.replace(base, model=build_model(kind, F, C, **kw).eval(), source=f"random {name}")
    return out


@pytest.fixture(scope="module")
def boxes():
    """The joint box each model's motions are drawn in (None: the arm's limits within +-pi)."""
    return {"study": study_box()}


def study_box():
    """(lower, upper) rad of the study's linear trajectory: the study model was trained there (its
    min-max scaler clips, and outside the box its outputs barely move)."""
    from ur10fd.sim.trajectory import make_trajectory

    _, q = make_trajectory("linear").sample(50.0)
    return q.min(0).values, q.max(0).values


def motion(robot, n=N, seed=0, joint=2, fault_deg=0.5, smooth=True, box=None):
    """(q_cmd_rad (n, dof), pose (n, 4, 4)) float64: commanded joints within the arm's limits (and
    within +-pi, so that in degrees they stay within one turn; within ``box`` if given), a smooth
    random walk (or independent draws); the pose the FK of the commanded joints with ``fault_deg``
    on ``joint`` from halfway."""
    g = torch.Generator().manual_seed(seed)
    lo, hi = robot.lower_rad.clamp(min=-math.pi), robot.upper_rad.clamp(max=math.pi)
    if box is not None:
        lo, hi = torch.maximum(lo, box[0]), torch.minimum(hi, box[1])
    if smooth:
        start = lo + (hi - lo) * torch.rand(robot.dof, generator=g, dtype=torch.float64)
        step = 0.02 * (hi - lo).clamp(max=1.0) * torch.randn(n, robot.dof, generator=g, dtype=torch.float64)
        q = start + step.cumsum(0)
    else:
        q = lo + (hi - lo) * torch.rand(n, robot.dof, generator=g, dtype=torch.float64)
    q = torch.minimum(torch.maximum(q, lo), hi)
    true = q.clone()
    true[n // 2:, joint] += math.radians(fault_deg)
    return q, robot.fk(true)


def refused(call, *pieces) -> str:
    """``call()`` raises a plain one-line ``ValueError`` containing every piece; its message."""
    with pytest.raises(ValueError) as info:
        call()
    msg = str(info.value)
    assert type(info.value) is ValueError, f"{type(info.value).__name__}: {msg}"
    assert "\n" not in msg and "\r" not in msg, msg
    for p in pieces:
        assert p in msg, f"{p!r} not in {msg!r}"
    return msg


# ---- chunking changes nothing ----------------------------------------------------------------
def rounding_envelope(d, q, P) -> float:
    """The rounding error of the model's own arithmetic on this motion, in the model's dtype: the
    largest |float32 evaluation - float64 evaluation| over every output, the network run on the
    scaled features of the whole motion as twins in float32 and float64 (the float32 twin's inputs
    rounded to float32 as the diagnoser rounds them for a float32 model: E includes that), scaled by eps(dtype) / eps(float32) (rounding
    errors are linear in the unit roundoff to first order: for the float64 study model this is
    the float32 error times 2^-29)."""
    X = d.features.compute(q, P, d.robot if d.features.needs_nominal else None)
    U = d.scaler(X)
    m32, m64 = copy.deepcopy(d.model).float(), copy.deepcopy(d.model).double()
    with torch.no_grad():
        run = (lambda m, u: m(u[None])[0]) if d.sequence else (lambda m, u: m(u))
        err = float((run(m32, U.float()).double() - run(m64, U)).abs().max())
    dtype = next(d.model.parameters()).dtype
    return err * torch.finfo(dtype).eps / torch.finfo(torch.float32).eps


@pytest.mark.parametrize("chunk", CHUNKS)
@pytest.mark.parametrize("name", ["study", "workspace", "workspace_multi", "workspace_seq", "gru", "tcn",
                                  "window_edge"])
def test_chunking_changes_nothing(name, chunk, models, boxes, monkeypatch):
    """The outputs and answers with ``DIAGNOSE_CHUNK = chunk`` equal those of one chunk (the whole
    motion) to ``tol = 8 E``, E the model's rounding envelope (:func:`rounding_envelope`). Not
    ``torch.equal``: neither is row-independent in floating point (a matrix product's blocking, the
    vectorised and scalar tails of FK / atan2 depend on the number of rows: even the float64 study
    model's outputs of chunks of 50 can differ from the whole motion's in the last bits). Why 8: the chunked
    and the whole evaluation are two roundings of the same function, each off by about E from it
    (x2, the triangle inequality), and E is the largest error of one rounding pattern measured on
    the whole network, not a worst-case bound, while the float64 features themselves carry a few
    ulps that chunking changes too (x4). A chunking bug (a lost GRU state, a window's context cut
    short, rows shifted) moves outputs by orders of magnitude more: checked below to exceed tol.
    The answers (softmax, sigmoid, identity: 1-Lipschitz in the max norm) are within the same tol
    (their own float64 rounding of a few ulps of values <= 1 is far below the slack softmax's
    Lipschitz constant 1/2 leaves)."""
    d = models[name]
    n = N if chunk > 1 else N_ONE  # one sample a chunk: a shorter motion (still longer than the receptive fields)
    q, P = motion(d.robot, n, box=boxes.get(name))
    assert n <= checkpoint.DIAGNOSE_CHUNK  # the reference below is one chunk
    whole, whole_ans = d.outputs(q, P), d.diagnose(q, P)
    tol = 8 * rounding_envelope(d, q, P)
    monkeypatch.setattr(checkpoint, "DIAGNOSE_CHUNK", chunk)
    out, ans = d.outputs(q, P), d.diagnose(q, P)
    assert out.dtype == torch.float64 and out.shape == whole.shape == (n, len(d.class_names))
    assert float((out - whole).abs().max()) <= tol, (float((out - whole).abs().max()), tol)
    if isinstance(whole_ans, dict):
        assert set(ans) == set(whole_ans) == set(d.answers)
        for k in whole_ans:
            assert ans[k].dtype == torch.float64 and ans[k].shape == whole_ans[k].shape
            assert float((ans[k] - whole_ans[k]).abs().max()) <= tol, k
    else:
        assert ans.shape == whole_ans.shape == (n, d.dof + 1)
        assert float((ans - whole_ans).abs().max()) <= tol
    # the test can fail: a row shift moves outputs by more than tol ...
    assert float((whole[1:] - whole[:-1]).abs().max()) > tol
    if d.sequence:
        # ... and so does a chunk started without the samples before it (a GRU's lost state, a
        # window or TCN cut at the chunk's start): here at a chunk start in the second half
        s = chunk * ((3 * n // 4) // chunk)
        assert d.model.receptive_field is None or s >= d.model.receptive_field
        assert 0 < s < n
        cold = d.logits(d.features.compute(q[s:], P[s:], d.robot)).double()
        assert float((cold[0] - whole[s]).abs().max()) > tol


def test_the_chunked_models_take_the_paths_they_test(models):
    """The sequence models above cover each branch of ``_output_chunks``: a GRU (state carried), and
    receptive fields longer than the chunks of 1 and 7 (context over several chunks) and shorter
    than the chunk of 50."""
    assert isinstance(models["gru"].model, GRUModel) and models["gru"].model.receptive_field is None
    for name in ("workspace_seq", "tcn", "window_edge"):
        span = models[name].model.receptive_field
        assert models[name].sequence and 7 < span < N_ONE, name
    assert models["tcn"].model.receptive_field < 50 and models["window_edge"].model.receptive_field < 50
    assert not models["study"].sequence and not models["workspace_multi"].sequence


# ---- refusals: one line, naming the value and its row ---------------------------------------------
@pytest.fixture(scope="module")
def study(models):
    return models["study"]


@pytest.fixture
def chunked(request, monkeypatch):
    """The chunk size of a refusal test: the default, or ``LATER_CHUNK`` (the bad row in a later chunk)."""
    if request.param is not None:
        monkeypatch.setattr(checkpoint, "DIAGNOSE_CHUNK", request.param)
    return request.param


BOTH = pytest.mark.parametrize("chunked", [None, LATER_CHUNK], indirect=True, ids=["one_chunk", "later_chunk"])


def first_outside(q, robot):
    """(row, joint) of the first commanded joint outside the arm's limits, computed here."""
    lo, hi = robot.lower_rad - _checks.JOINT_LIMIT_TOL_RAD, robot.upper_rad + _checks.JOINT_LIMIT_TOL_RAD
    bad = (q < lo) | (q > hi)
    k = int(bad.any(1).nonzero()[0])
    return k, int(bad[k].nonzero()[0])


@BOTH
def test_joints_in_degrees_are_refused_with_a_hint(study, chunked):
    q, P = motion(study.robot)
    qd = q.clone()
    qd[ROW:] = torch.rad2deg(q[ROW:])  # from ROW on in degrees (the pose still the FK of the radians)
    k, j = first_outside(qd, study.robot)
    assert k >= ROW and 2 * math.pi < float(qd[k:].abs().max()) <= 360  # in the hint's band
    refused(lambda: study.diagnose(qd, P), f"q_cmd_rad[{k}, {j}] = {float(qd[k, j]):.6g} rad is outside joint {j + 1}",
            f"{float(study.robot.upper_rad[j]):.6g}", "looks like degrees", "in rad")


@BOTH
def test_positions_in_mm_are_refused_with_a_hint(study, chunked):
    q, P = motion(study.robot)
    Pmm = P.clone()
    Pmm[ROW:, :3, 3] *= 1000  # from ROW on in mm
    reach = _checks.reach_bound_m(study.robot)
    r = torch.linalg.vector_norm(Pmm[:, :3, 3], dim=-1)
    k = int((r > _checks.REACH_MARGIN * reach).nonzero()[0])
    assert k == ROW and float(r[k]) > 100 * reach  # the hint's condition, so the test means what it says
    refused(lambda: study.diagnose(q, Pmm), f"pose[{k}]: position {float(r[k]):.4g} m from the robot base",
            f"{_checks.REACH_MARGIN:g} x the arm's reach of {reach:.4g} m", "'ur10'", "look like mm")
    refused(lambda: study.outputs(q, Pmm), f"pose[{k}]:", "look like mm")


@BOTH
def test_a_reflected_pose_is_refused(study, chunked):
    q, P = motion(study.robot)
    Pr = P.clone()
    Pr[ROW, :3, 2] *= -1  # z axis flipped: still orthonormal, det -1
    assert abs(float(torch.linalg.det(Pr[ROW, :3, :3])) + 1) < 1e-12
    refused(lambda: study.diagnose(q, Pr), f"pose[{ROW}] has a reflection", f"det = {-1.0:.3g}", "det +1")


@BOTH
def test_a_non_finite_value_is_refused_at_its_row(study, chunked):
    q, P = motion(study.robot)
    for bad, where in ((math.nan, (ROW, 2)), (math.inf, (ROW, 5)), (-math.inf, (N - 1, 0))):
        qb = q.clone()
        qb[where] = bad
        refused(lambda: study.diagnose(qb, P), f"q_cmd_rad has 1 non-finite values (first in row {where[0]})")
    Pb = P.clone()
    Pb[ROW + 60, 1, 3] = math.nan
    refused(lambda: study.diagnose(q, Pb), f"pose has 1 non-finite values (first in row {ROW + 60})")
    # float32 inputs: the same rows
    qf = q.float()
    qf[ROW, 0] = math.nan
    refused(lambda: study.diagnose(qf, P.float()), f"q_cmd_rad has 1 non-finite values (first in row {ROW})")


@BOTH
def test_the_count_of_non_finite_values_is_the_whole_inputs(study, chunked):
    """The count is of the whole input, not only of the chunk of its first row."""
    q, P = motion(study.robot)
    qb = q.clone()
    rows = [ROW, ROW + 1, N - 1]  # the last in another chunk when chunked
    for r in rows:
        qb[r, 1] = math.nan
    qb[ROW + 1, 3] = math.inf
    n_bad = int((~torch.isfinite(qb)).sum())
    assert n_bad == len(rows) + 1
    refused(lambda: study.diagnose(qb, P), f"q_cmd_rad has {n_bad} non-finite values (first in row {ROW})")


def test_q_and_pose_of_different_configurations_are_refused(study):
    """The poses of other joint angles (the motion's samples rolled by half of it): the median
    distance to the FK of the commanded joints, its limit, the worst sample are named."""
    q, _ = motion(study.robot, n=200, smooth=False)
    P = study.robot.fk(q.roll(100, 0))
    assert q.shape[0] <= _checks.CONSISTENCY_SAMPLES  # every sample is looked at: the median computed here is it
    dist = torch.linalg.vector_norm(study.robot.fk(q)[:, :3, 3] - P[:, :3, 3], dim=-1)
    med, worst = float(dist.median()), int(dist.argmax())
    limit = _checks.CONSISTENCY_FRACTION * _checks.reach_bound_m(study.robot)
    assert med > limit
    refused(lambda: study.diagnose(q, P), "q_cmd_rad and pose disagree", f"a median {med:.3g} m from the FK",
            f"over {limit:.3g} m", f"(worst: sample {worst})")
    # the same joints with a fault of a few degrees are no inconsistency
    true = q.clone()
    true[:, 1] += math.radians(3.0)
    assert study.diagnose(q, study.robot.fk(true)).shape == (200, 7)
    # more samples than are looked at: refused too
    q2, _ = motion(study.robot, n=3 * _checks.CONSISTENCY_SAMPLES + 1, seed=1, smooth=False)
    refused(lambda: study.diagnose(q2, study.robot.fk(q2.roll(q2.shape[0] // 2, 0))), "q_cmd_rad and pose disagree")


@pytest.mark.filterwarnings("ignore:Sparse CSR tensor support is in beta state")
def test_sparse_and_meta_tensors_are_refused(study):
    q, P = motion(study.robot, n=20)
    refused(lambda: study.diagnose(q.to_sparse(), P), "q_cmd_rad must be a dense tensor", "torch.sparse_coo",
            ".to_dense()")
    refused(lambda: study.diagnose(q.to_sparse_csr(), P), "q_cmd_rad must be a dense tensor", "torch.sparse_csr")
    refused(lambda: study.diagnose(q, P.to_sparse()), "pose must be a dense tensor", "torch.sparse_coo")
    refused(lambda: study.diagnose(q.to("meta"), P), "q_cmd_rad is a tensor on the meta device")
    refused(lambda: study.diagnose(q, P.to("meta")), "pose is a tensor on the meta device")
    refused(lambda: study.outputs(q, P, torch.empty(20, dtype=torch.float64, device="meta")),
            "t_s is a tensor on the meta device")


@pytest.mark.parametrize("make, pieces", [
    (lambda q, P: (q.to(torch.int64), P), ["q_cmd_rad must be float32 or float64", "torch.int64"]),
    (lambda q, P: (q > 0, P), ["q_cmd_rad must be float32 or float64", "torch.bool"]),
    (lambda q, P: (q.to(torch.complex128), P), ["q_cmd_rad must be float32 or float64", "torch.complex128"]),
    (lambda q, P: (q.half(), P), ["q_cmd_rad must be float32 or float64", "torch.float16"]),
    (lambda q, P: (q, P.to(torch.bfloat16)), ["pose must be float32 or float64", "torch.bfloat16"]),
    (lambda q, P: (q.numpy().astype(np.float16), P), ["q_cmd_rad must be float32 or float64", "numpy array of float16"]),
    (lambda q, P: (q, P.numpy().astype(np.int32)), ["pose must be float32 or float64", "numpy array of int32"]),
    (lambda q, P: (q.tolist(), P), ["q_cmd_rad must be a numpy array or a torch tensor", "got list"]),
    (lambda q, P: (q, 1.0), ["pose must be a numpy array or a torch tensor", "got float"]),
])
def test_a_wrong_type_or_dtype_is_refused(study, make, pieces):
    q, P = motion(study.robot, n=20)
    refused(lambda: study.diagnose(*make(q, P)), *pieces)


@pytest.mark.parametrize("call", ["diagnose", "outputs", "diagnose_t"])
def test_the_memory_budget_is_checked_before_any_work(study, monkeypatch, call):
    """The answers' bytes (8 per float64 value: answers and raw outputs for diagnose, the raw outputs
    for outputs, and 4 per sample for the times) against the budget: refused one byte over it,
    naming the samples and the sizes; accepted at it. The check comes first: the motion here is
    all NaN and would otherwise be refused for that."""
    q, P = motion(study.robot, n=50)
    t = torch.arange(50, dtype=torch.float64) / 200.0
    C = len(study.class_names)
    width = {"diagnose": 2 * C, "outputs": C, "diagnose_t": 2 * C + 4}[call]
    need = 50 * checkpoint._BYTES_PER_OUTPUT * width

    def run(qq, PP):
        fn = study.outputs if call == "outputs" else study.diagnose
        return fn(qq, PP, t) if call == "diagnose_t" else fn(qq, PP)

    budget = need - 1
    monkeypatch.setattr(_checks, "memory_budget_bytes", lambda: budget)
    refused(lambda: run(torch.full_like(q, math.nan), P), f"{study.source}: diagnose(): 50 samples need about "
            f"{need / 2 ** 30:.3g} GB, over the memory budget of {budget / 2 ** 30:.3g} GB", "split the motion")
    monkeypatch.setattr(_checks, "memory_budget_bytes", lambda: float(need))
    assert run(q, P).shape == (50, C)


def test_shapes_are_refused_before_the_budget(study, monkeypatch):
    monkeypatch.setattr(_checks, "memory_budget_bytes", lambda: 0.0)
    q, P = motion(study.robot, n=20)
    refused(lambda: study.diagnose(q[:, :5], P), "q_cmd_rad must have shape (N, 6) for this 6-joint model, got (20, 5)")
    refused(lambda: study.diagnose(q, P[:19]), "pose has 19 samples but q_cmd_rad 20")


# ---- N = 0 ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["study", "workspace_multi", "workspace_seq", "gru"])
def test_an_empty_motion_gives_empty_answers_of_the_right_width(name, models):
    """N = 0: the same answers (names, dtype, widths) as a 5-sample motion, with no rows."""
    d = models[name]
    q, P = motion(d.robot, n=5)
    five, five_out = d.diagnose(q, P), d.outputs(q, P)
    q0, P0 = q[:0], P[:0]
    out = d.outputs(q0, P0)
    assert out.dtype == torch.float64 and out.shape == (0, five_out.shape[1]) == (0, len(d.class_names))
    for args in ((q0, P0), (q0.numpy(), P0.float().numpy()), (q0, P0, torch.zeros(0, dtype=torch.float64))):
        got = d.diagnose(*args)
        if isinstance(five, dict):
            assert set(got) == set(five)
            for k in five:
                assert got[k].dtype == torch.float64 and got[k].shape == (0, five[k].shape[1]), k
        else:
            assert got.dtype == torch.float64 and got.shape == (0, five.shape[1]) == (0, d.dof + 1)
    refused(lambda: d.diagnose(q0[:, :5], P0), "q_cmd_rad must have shape (N, 6)")


# ---- inputs are not modified ------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["study", "workspace_seq"])
@pytest.mark.parametrize("chunk", [None, LATER_CHUNK])
def test_inputs_are_never_written_to(name, chunk, models, boxes, monkeypatch):
    """Tensors keep their values and their version counter (no in-place op on them, though
    check_inputs returns views of them); read-only numpy arrays work without a warning and give the
    same answers; so do non-contiguous and negative-stride inputs."""
    d = models[name]
    if chunk is not None:
        monkeypatch.setattr(checkpoint, "DIAGNOSE_CHUNK", chunk)
    q, P = motion(d.robot, box=boxes.get(name))
    ref = d.outputs(q, P)
    q_copy, P_copy = q.clone(), P.clone()
    versions = (q._version, P._version)
    vq, vP = d.check_inputs(q, P)
    assert vq.data_ptr() == q.data_ptr() and vP.data_ptr() == P.data_ptr()  # views: no copy of the motion
    d.diagnose(q, P)
    assert (q._version, P._version) == versions and torch.equal(q, q_copy) and torch.equal(P, P_copy)
    qn, Pn = q.numpy().copy(), P.numpy().copy()
    qn.flags.writeable = False
    Pn.flags.writeable = False
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "non-writable array" warning reaches the user
        got = d.outputs(qn, Pn)
        d.diagnose(qn, Pn)
    assert torch.equal(got, ref) and np.array_equal(qn, q_copy.numpy()) and np.array_equal(Pn, P_copy.numpy())
    # negative strides (a reversed array's reversal), Fortran order, a transposed tensor's transpose
    q_rev, P_rev = np.ascontiguousarray(qn[::-1]), np.ascontiguousarray(Pn[::-1])
    assert torch.equal(d.outputs(q_rev[::-1], P_rev[::-1]), ref)
    assert torch.equal(d.outputs(np.asfortranarray(qn), np.asfortranarray(Pn)), ref)
    qt = q.T.contiguous().T
    assert not qt.is_contiguous() and torch.equal(d.outputs(qt, P), ref)


@pytest.mark.parametrize("name", ["study", "workspace", "workspace_seq"])
def test_float32_inputs_are_accepted_as_their_float64_values(name, models, boxes, monkeypatch):
    """float32 inputs (torch or numpy) give exactly the answers of the same values in float64: they
    are converted a chunk at a time, and are left as they are."""
    d = models[name]
    q, P = motion(d.robot, box=boxes.get(name))
    q32, P32 = q.float(), P.float()
    ref = d.outputs(q32.double(), P32.double())
    ref_ans = d.diagnose(q32.double(), P32.double())
    versions = (q32._version, P32._version)
    assert torch.equal(d.outputs(q32, P32), ref)
    assert torch.equal(d.outputs(q32.numpy(), P32.numpy()), ref)
    ans = d.diagnose(q32, P32)
    if isinstance(ref_ans, dict):
        assert all(torch.equal(ans[k], ref_ans[k]) for k in ref_ans)
    else:
        assert ans.dtype == torch.float64 and torch.equal(ans, ref_ans)
    assert (q32._version, P32._version) == versions and q32.dtype == P32.dtype == torch.float32
    vq, _ = d.check_inputs(q32, P32)
    assert vq.dtype == torch.float32  # converted chunk by chunk, not all at once
    monkeypatch.setattr(checkpoint, "DIAGNOSE_CHUNK", LATER_CHUNK)  # chunked: within the rounding tolerance
    assert float((d.outputs(q32, P32) - ref).abs().max()) <= 8 * rounding_envelope(d, q32.double(), P32.double())
