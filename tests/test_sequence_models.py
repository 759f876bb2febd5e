"""Causal sequence models (ur10fd.learn.sequence): gru, tcn and window_mlp are causal, their streams
equal the batched outputs, both forms export, the sizes follow the constructor, bad values are refused."""

import warnings

import pytest
import torch

from ur10fd.config.components import build, component_schema
from ur10fd.learn.models import MODELS, build_model
from ur10fd.learn.sequence import SEQUENCE_MODELS, TCN, export_onnx, receptive_field, script, stream_sequence

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit:DeprecationWarning")

#: (name, kwargs): every model, with the variants whose code paths differ
CASES = [
    ("gru", dict(hidden_size=16)),
    ("gru", dict(hidden_size=12, num_layers=2, dropout=0.2)),
    ("tcn", dict(channels=8, kernel_size=3, dilations=[1, 2, 4])),  # a 1x1 residual projection in block 1
    ("tcn", dict(channels=5, kernel_size=2, dilations=[1, 3], activation="tanh", input_map=False)),  # F == channels
    ("window_mlp", dict(window=6, hidden=[16, 8])),
    ("window_mlp", dict(window=4, hidden=[8], padding="edge", dropout=0.1)),
    ("window_mlp", dict(window=1, hidden=[8])),
]
IDS = [f"{n}-{i}" for i, (n, _) in enumerate(CASES)]
F_IN, C_OUT = 5, 3


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Step loops of tiny ops: one intra-op thread (two cores shared by other processes make every
    op of a multi-threaded loop wait); restored for the other test files."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def make(name, kw, F=F_IN, C=C_OUT, seed=0):
    torch.manual_seed(seed)
    return build_model(name, F, C, **kw).eval()


def inputs(B=3, T=40, F=F_IN, seed=1):
    g = torch.Generator().manual_seed(seed)
    return torch.rand(B, T, F, generator=g) * 2 - 0.5  # beyond [0, 1]: the map and the pads see any value


def test_registered_with_a_yaml_each():
    from ur10fd.resources import conf_dir

    assert set(SEQUENCE_MODELS) <= set(MODELS.names())
    for name in SEQUENCE_MODELS:
        text = (conf_dir() / "model" / f"{name}.yaml").read_text()
        assert f"- {name}_schema" in text and "- _self_" in text


@pytest.mark.parametrize("name, kw", CASES, ids=IDS)
def test_shapes_follow_the_constructor(name, kw):
    for F, C in ((F_IN, C_OUT), (18, 7)):
        m = make(name, kw, F, C)
        y = m(inputs(2, 9, F))
        assert y.shape == (2, 9, C) and y.dtype == torch.float32
        s = m.streaming()
        s.reset(2)
        assert s.step(inputs(2, 9, F)[:, 0]).shape == (2, C)
        assert m.in_features == F and m.n_classes == C


@pytest.mark.parametrize("name, kw", CASES, ids=IDS)
def test_causal(name, kw):
    m = make(name, kw)
    x = inputs(T=30)
    with torch.no_grad():
        y = m(x)
        for k in (0, 7, 29):
            x2 = x.clone()
            x2[:, k] += 3.0
            y2 = m(x2)
            assert torch.equal(y2[:, :k], y[:, :k]), f"an output before step {k} moved"
            assert (y2[:, k] - y[:, k]).abs().max() > 1e-4  # the perturbation is seen at k (the test can fail)


BOUNDED = [(c, i) for c, i in zip(CASES, IDS) if c[0] != "gru"]


@pytest.mark.parametrize("name, kw", [c for c, _ in BOUNDED], ids=[i for _, i in BOUNDED])
def test_receptive_field_is_exact(name, kw):
    """An output sees exactly the last receptive_field samples: the oldest of them moves it, the one
    before does not."""
    m = make(name, kw)
    R = m.receptive_field
    if name == "tcn":
        k, d = kw["kernel_size"], kw["dilations"]
        assert R == 1 + 2 * (k - 1) * sum(d) == receptive_field(k, d)
    else:
        assert R == kw["window"]
    T = R + 12
    x = inputs(B=2, T=T)
    k = T - 1
    with torch.no_grad():
        y = m(x)
        inside, outside = x.clone(), x.clone()
        inside[:, k - R + 1] += 3.0
        outside[:, k - R] += 3.0
        assert (m(inside)[:, k] - y[:, k]).abs().max() > 1e-5
        assert torch.equal(m(outside)[:, k], y[:, k])


def test_gru_has_no_receptive_field_bound():
    m = make("gru", dict(hidden_size=8)).double()  # a random GRU forgets fast: float64 keeps the trace
    assert m.receptive_field is None
    x = inputs(B=1, T=30).double()
    with torch.no_grad():
        x2 = x.clone()
        x2[:, 0] += 3.0
        assert (m(x2)[:, -1] - m(x)[:, -1]).abs().max() > 0  # the first sample still reaches step 29


@pytest.mark.parametrize("name, kw", CASES, ids=IDS)
def test_stream_equals_batched(name, kw):
    m = make(name, kw)
    x = inputs(B=3, T=100, seed=3)
    s = m.streaming()
    with torch.no_grad():
        y = m(x)
        ys = stream_sequence(s, x)
        assert (ys - y).abs().max() <= 1e-6
        # reset starts over: a second pass (another batch size) is again the batched output
        ys1 = stream_sequence(s, x[1:2, :50])
        assert (ys1 - y[1:2, :50]).abs().max() <= 1e-6


@pytest.mark.parametrize("name, kw", [CASES[0], CASES[2], CASES[5]], ids=["gru", "tcn", "window_mlp"])
def test_stream_in_float64_and_after_a_weight_update(name, kw):
    m = make(name, kw).double()
    s = m.streaming()  # made after the conversion
    x = inputs(B=2, T=50, seed=4).double()
    with torch.no_grad():
        assert (stream_sequence(s, x) - m(x)).abs().max() <= 1e-12
        for p in m.parameters():  # in place, as an optimiser step: the stream shares the weights
            p.mul_(1.1)
        assert (stream_sequence(s, x) - m(x)).abs().max() <= 1e-12


def test_stream_ignores_dropout_as_eval_does():
    m = make("gru", dict(hidden_size=8, num_layers=2, dropout=0.5))
    x = inputs(B=2, T=20)
    s = m.streaming()
    m.train()
    with torch.no_grad():
        ys = stream_sequence(s, x)
        m.eval()
        assert (ys - m(x)).abs().max() <= 1e-6


@pytest.mark.parametrize("name, kw", CASES, ids=IDS)
def test_torchscript_round_trip(name, kw, tmp_path):
    m = make(name, kw)
    x = inputs(B=2, T=40, seed=5)
    script(m).save(str(tmp_path / "m.pt"))
    script(m.streaming()).save(str(tmp_path / "s.pt"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        lm, ls = torch.jit.load(str(tmp_path / "m.pt")), torch.jit.load(str(tmp_path / "s.pt"))
    with torch.no_grad():
        y = m(x)
        assert (lm(x) - y).abs().max() <= 1e-6
        assert (lm(x[:, :7]) - y[:, :7]).abs().max() <= 1e-6  # any length
        assert (stream_sequence(ls, x) - y).abs().max() <= 1e-6
        ls.reset(1)
        assert (ls(x[:1, 0]) - y[:1, 0]).abs().max() <= 1e-6  # forward is step
        with pytest.raises(Exception, match="step takes x of shape"):
            ls.step(x[:, 0])  # a batch of 2 after reset(1)


@pytest.mark.parametrize("name, kw", CASES[::2], ids=IDS[::2])
def test_onnx_round_trip(name, kw, tmp_path):
    pytest.importorskip("onnx")
    ort = pytest.importorskip("onnxruntime")
    m = make(name, kw)
    path = export_onnx(m, tmp_path / "m.onnx")
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert not m.training
    for B, T in ((1, 5), (4, 37)):  # dynamic batch and time
        x = inputs(B=B, T=T, seed=B)
        (out,) = sess.run(["outputs"], {"features": x.numpy()})
        with torch.no_grad():
            assert (torch.from_numpy(out) - m(x)).abs().max() <= 1e-5


def test_onnx_refuses_a_per_sample_model(tmp_path):
    pytest.importorskip("onnx")
    with pytest.raises(ValueError, match="sequence model"):
        export_onnx(build_model("mlp", 5, 3), tmp_path / "m.onnx")


def test_built_from_config_nodes():
    m = build("model", {"name": "tcn", "channels": 4, "kernel_size": 2, "dilations": [1, 2]}, 18, 7)
    assert isinstance(m, TCN) and m.receptive_field == 7 and m(torch.zeros(1, 3, 18)).shape == (1, 3, 7)
    fields = {f for f in component_schema("model", "gru").__dataclass_fields__}
    assert fields == {"name", "hidden_size", "num_layers", "dropout", "input_map"}
    assert "in_features" not in component_schema("model", "window_mlp").__dataclass_fields__
    with pytest.raises(ValueError, match=r"^model\.hidden_size must be an integer in \[1, 4096\], got 0$"):
        build("model", {"name": "gru", "hidden_size": 0}, 18, 7)


def test_declared_shapes_as_a_checkpoint_loads_them():
    """A checkpoint's model is built on the meta device first (ur10fd.io.checkpoint)."""
    from ur10fd.io.checkpoint import declared_shapes

    for name, kw in CASES:
        shapes, names = declared_shapes({"name": name, "kwargs": kw, "in_features": 18, "n_classes": 7, "state": {}})
        real = build_model(name, 18, 7, **kw).state_dict()
        assert shapes == {k: v.shape for k, v in real.items()} and names


REFUSED = [
    ("gru", dict(hidden_size=0), "hidden_size must be an integer in [1, 4096], got 0"),
    ("gru", dict(hidden_size=4097), "hidden_size must be an integer in [1, 4096]"),
    ("gru", dict(num_layers=0), "num_layers must be an integer in [1, 64], got 0"),
    ("gru", dict(dropout=1.0), "dropout must be in [0, 1), got 1.0"),
    ("gru", dict(input_map="yes"), "input_map must be true or false"),
    ("tcn", dict(kernel_size=1), "kernel_size must be an integer in [2, 100000], got 1"),
    ("tcn", dict(channels=0), "channels must be an integer in [1, 4096], got 0"),
    ("tcn", dict(dilations=[]), "dilations must hold 1 to 64 entries, got 0"),
    ("tcn", dict(dilations=[1, 0]), "dilations must be an integer in [1, 100000], got 0 (at [1])"),
    ("tcn", dict(dilations=3), "dilations must be a list of integers"),
    ("tcn", dict(activation="swish"), "activation must be one of"),
    ("tcn", dict(kernel_size=1000, dilations=[100, 100]), "receptive field of 399601 samples, over 100000"),
    ("window_mlp", dict(window=0), "window must be an integer in [1, 100000], got 0"),
    ("window_mlp", dict(window=2.5), "window must be an integer in [1, 100000], got 2.5"),
    ("window_mlp", dict(padding="reflect"), "padding must be one of zero, edge; got 'reflect'"),
    ("window_mlp", dict(hidden=[8, 0]), "hidden must be an integer in [1, 4096], got 0 (at [1])"),
    ("window_mlp", dict(window=100000, hidden=[4096]), "over MAX_PARAMETERS=10000000"),
]


@pytest.mark.parametrize("name, kw, msg", REFUSED, ids=[f"{n}-{sorted(k)[0]}" for n, k, _ in REFUSED])
def test_bad_hyper_parameters_are_one_line(name, kw, msg):
    with pytest.raises(ValueError) as exc:
        build_model(name, 18, 7, **kw)
    assert msg in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("name", SEQUENCE_MODELS)
def test_bad_sizes_and_inputs_are_one_line(name):
    for F, C, msg in ((0, 7, "in_features must be an integer"), (18, 0, "n_classes must be an integer")):
        with pytest.raises(ValueError, match=msg):
            build_model(name, F, C)
    m = build_model(name, 4, 3)
    with pytest.raises(ValueError, match=r"takes x of shape \(batch, time, 4\), got \[2, 4\]"):
        m(torch.zeros(2, 4))
    s = m.streaming()
    with pytest.raises(ValueError, match=r"step takes x of shape \(batch, in_features\) = \(1, 4\)"):
        s.step(torch.zeros(1, 5))
    with pytest.raises(ValueError, match="reset takes batch >= 1"):
        s.reset(0)


def test_a_sequence_model_without_a_streaming_form_is_refused_in_one_line():
    """Issue 19: the monitor's per-sample step of a sequence model that has no stream says so in one
    line, not a bare NotImplementedError."""
    import pytest as _pytest
    import torch as _torch

    from ur10fd.learn.sequence import SequenceModel
    from ur10fd.online.npstream import TorchStep

    class NoStream(SequenceModel):
        def __init__(self):
            super().__init__(4, 3, False)
            self.lin = _torch.nn.Linear(4, 3)

        def forward(self, x):
            return self.lin(self._mapped(x))

    with _pytest.raises(ValueError) as e:
        TorchStep(NoStream(), sequence=True)
    assert "has no streaming form" in str(e.value) and "\n" not in str(e.value)
