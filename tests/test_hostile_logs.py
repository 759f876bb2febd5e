"""Hostile robot logs: whatever a log file holds, :func:`read_log` either parses it to a sane
:class:`RobotLog` or refuses it with a one-line ``ValueError`` naming the file, never another
exception; it reads a line at a time, refuses a wrong unit with the key to set, and records
gaps in time."""

import math
import re
import time
import tracemalloc
from pathlib import Path

import pytest
import torch
from hypothesis import event, given, settings

from fuzz import examples
from hypothesis import strategies as st

from ur10fd.io import robot_log
from ur10fd.io.robot_log import Gap, read_log, simulate_log
from ur10fd.sim.faults import FaultSpec
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

FUZZ = settings(max_examples=examples(60), deadline=None)


def _simulate(robot, path: Path, **kw) -> Path:
    return simulate_log(path, Plant(robot, FaultSpec(offset_deg=0.5)), make_trajectory("linear", duration_s=0.2), 50, 3,
                        **kw)


@pytest.fixture(scope="module")
def logs(robot, tmp_path_factory):
    """The good logs (comma and space), their bytes, and a scratch file for the mutants."""
    d = tmp_path_factory.mktemp("hostile")
    good = {name: _simulate(robot, d / f"good_{name}.csv", delimiter=name).read_bytes() for name in ("comma", "space")}
    return good, d / "mutant.csv"


@pytest.fixture
def good_log(robot, tmp_path):
    return _simulate(robot, tmp_path / "good.csv")


def outcome(path: Path, fmt=None) -> str:
    """'parsed' (a sane log) or 'refused' (a one-line ValueError naming the file); anything else
    fails the test."""
    try:
        rec = read_log(path, fmt)
    except ValueError as e:
        msg = str(e)
        assert type(e) is ValueError, f"{type(e).__name__}: {msg}"  # not UnicodeDecodeError & co
        assert str(path) in msg, msg
        assert len(msg.splitlines()) == 1 and "\n" not in msg and "\r" not in msg, msg
        assert len(msg) < 600, msg
        event(f"refused: {re.sub(r'(?<![a-z_])[-+]?[0-9][0-9.e+-]*', 'N', msg.split(': ', 1)[1])[:60]}")
        return "refused"
    assert len(rec) >= 2 and bool((torch.diff(rec.t_s) > 0).all())
    assert rec.pose.shape == (len(rec), 4, 4) and bool(torch.isfinite(rec.pose).all())
    assert bool((torch.linalg.vector_norm(rec.pose[:, :3, 3], dim=-1) <= robot_log.MAX_POSITION_M).all())
    R = rec.pose[:, :3, :3]
    assert torch.allclose(R @ R.transpose(-1, -2), torch.eye(3, dtype=R.dtype).expand_as(R), atol=1e-9)
    assert all(0 < g.index < len(rec) and g.length_s > 5 * rec.period_s for g in rec.gaps)
    event("parsed")
    return "parsed"


# ---- fuzzing ---------------------------------------------------------------------------------
def _line_bytes(n: int, alphabet: bytes) -> bytes:
    return (alphabet * (n // len(alphabet) + 1))[:n]


@st.composite
def byte_mutants(draw, good: bytes) -> bytes:
    """Byte flips, bit flips, inserted (often non-UTF-8) bytes, deletions, a truncation."""
    b = bytearray(good)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["flip", "bit", "insert", "high", "delete", "truncate"]))
        pos = draw(st.integers(0, max(len(b) - 1, 0)))
        if kind == "flip" and b:
            b[pos] = draw(st.integers(0, 255))
        elif kind == "bit" and b:
            b[pos] ^= 1 << draw(st.integers(0, 7))
        elif kind == "insert":
            b[pos:pos] = draw(st.binary(min_size=1, max_size=4))
        elif kind == "high":  # bytes that cannot start or continue UTF-8 where they land
            b[pos:pos] = bytes(draw(st.lists(st.integers(0x80, 0xFF), min_size=1, max_size=3)))
        elif kind == "delete":
            del b[pos:pos + draw(st.integers(1, 40))]
        else:
            del b[pos:]
    return bytes(b)


@st.composite
def line_mutants(draw, good: bytes) -> bytes:
    """Duplicated, removed, swapped, blank and huge lines; an empty file."""
    lines = good.split(b"\n")
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["dup", "remove", "swap", "blank", "huge", "empty", "crlf"]))
        i, j = draw(st.integers(0, len(lines))), draw(st.integers(0, len(lines)))
        if kind == "dup" and lines:
            lines.insert(i, lines[min(i, len(lines) - 1)])
        elif kind == "remove" and lines:
            del lines[min(i, len(lines) - 1)]
        elif kind == "swap" and len(lines) > 1:
            i, j = min(i, len(lines) - 1), min(j, len(lines) - 1)
            lines[i], lines[j] = lines[j], lines[i]
        elif kind == "blank":
            lines.insert(i, draw(st.sampled_from([b"", b" ", b"\t", b"\r", b" , "])))
        elif kind == "huge":  # around the line bound, and well beyond it
            n = robot_log.MAX_LINE_BYTES + draw(st.sampled_from([-1, 0, 1, 2, 3, 100_000]))
            lines.insert(i, _line_bytes(n, draw(st.sampled_from([b"1,", b"0.5 ", b"x", b"\xc3\xa9"]))))
        elif kind == "empty":
            lines = draw(st.sampled_from([[], [b""], [b"", b""], [b"   "]]))
        else:
            lines = [ln + b"\r" for ln in lines]
    return b"\n".join(lines)


@st.composite
def cell_mutants(draw, good: bytes, sep: bytes) -> bytes:
    """Swapped columns (header and data, or data only), non-numeric and odd cells."""
    rows = [ln.split(sep) for ln in good.split(b"\n") if ln]
    ncol = len(rows[0])
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["swap_all", "swap_data", "cell", "number", "drop"]))
        a, c = draw(st.integers(0, ncol - 1)), draw(st.integers(0, ncol - 1))
        r = draw(st.integers(0, len(rows) - 1))
        if kind in ("swap_all", "swap_data"):
            for row in rows[0 if kind == "swap_all" else 1:]:
                if max(a, c) < len(row):
                    row[a], row[c] = row[c], row[a]
        elif kind == "cell" and a < len(rows[r]):
            rows[r][a] = draw(st.text(max_size=12)).encode("utf-8", "surrogatepass")
        elif kind == "number" and a < len(rows[r]):
            rows[r][a] = draw(st.sampled_from([b"nan", b"-inf", b"1e999", b"1e308", b"-1e308", b"0x10", b"1_0", b"",
                                               b"1e-320", b"+0", b"-0", b"1e6", b"180", b"\xff", b"\x00"]))
        elif kind == "drop" and a < len(rows[r]):
            del rows[r][a]
    return b"\n".join(sep.join(row) for row in rows) + b"\n"


@FUZZ
@given(data=st.data(), delimiter=st.sampled_from(["comma", "space"]))
def test_fuzz_bytes(logs, data, delimiter):
    good, path = logs
    path.write_bytes(data.draw(byte_mutants(good[delimiter])))
    outcome(path)


@FUZZ
@given(data=st.data(), delimiter=st.sampled_from(["comma", "space"]))
def test_fuzz_lines(logs, data, delimiter):
    good, path = logs
    path.write_bytes(data.draw(line_mutants(good[delimiter])))
    outcome(path)


@FUZZ
@given(data=st.data(), delimiter=st.sampled_from(["comma", "space"]))
def test_fuzz_cells(logs, data, delimiter):
    good, path = logs
    path.write_bytes(data.draw(cell_mutants(good[delimiter], b"," if delimiter == "comma" else b" ")))
    outcome(path)


@FUZZ
@given(junk=st.binary(max_size=300) | st.text(max_size=300).map(lambda s: s.encode("utf-8", "surrogatepass")))
def test_fuzz_junk(logs, junk):
    path = logs[1]
    path.write_bytes(junk)
    outcome(path)


def test_the_outcome_check_can_fail(logs, monkeypatch):
    """The fuzz tests' check catches an exception that is not a one-line ValueError naming the file."""
    path = logs[1]
    path.write_bytes(logs[0]["comma"])

    def bad(*a, **k):
        raise UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte")

    monkeypatch.setitem(globals(), "read_log", bad)
    with pytest.raises(AssertionError, match="UnicodeDecodeError"):
        outcome(path)


# ---- rewriting a good log --------------------------------------------------------------------
def _rewrite(path: Path, change, out: Path | None = None) -> Path:
    """The log with ``change(row: dict column -> float)`` applied to every data row."""
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    out_lines = [lines[0]]
    for k, ln in enumerate(lines[1:]):
        row = dict(zip(head, (float(v) for v in ln.split(","))))
        change(k, row)
        out_lines.append(",".join(format(row[c], ".17g") for c in head))
    out = out or path
    out.write_text("\n".join(out_lines) + "\n")
    return out


def _scale_positions(f):
    def change(k, row):
        for j in range(3):
            row[f"actual_TCP_pose_{j}"] *= f
    return change


# ---- units ------------------------------------------------------------------------------------
def test_mm_positions_refused_with_the_hint_and_read_with_position_unit_mm(good_log, tmp_path):
    ref = read_log(good_log)
    mm = _rewrite(good_log, _scale_positions(1000.0), tmp_path / "mm.csv")
    with pytest.raises(ValueError, match=re.escape(str(mm)) + r": columns actual_TCP_pose_0..2: the median position is "
                                         r".* m from the robot base .*looks like mm: set recording.position_unit=mm"):
        read_log(mm)
    assert torch.allclose(read_log(mm, {"position_unit": "mm"}).pose, ref.pose, atol=1e-12)


def test_metres_read_as_mm_refused(good_log):
    with pytest.raises(ValueError, match=r"good.csv: columns actual_TCP_pose_0..2: every position is within .* mm of "
                                         r"the origin .*looks like m: set recording.position_unit=m"):
        read_log(good_log, {"position_unit": "mm"})


def test_position_beyond_the_reach(good_log):
    assert len(read_log(good_log, reach_m=1.3)) == 10  # the UR10
    with pytest.raises(ValueError, match=r"beyond 1.5 x the arm's reach of 0.2 m"):
        read_log(good_log, reach_m=0.2)

    def glitch(k, row):  # one tracker sample 40 m away: refused on its line, no unit hint
        if k == 3:
            row["actual_TCP_pose_1"] = 40.0
    _rewrite(good_log, glitch)
    with pytest.raises(ValueError, match=r"good.csv: line 5, columns actual_TCP_pose_0..2: position 40.* m from the "
                                         r"robot base is beyond 5 m$"):
        read_log(good_log)


def test_rotation_vector_in_degrees_refused(good_log):
    def deg(k, row):
        for j in range(3, 6):
            row[f"actual_TCP_pose_{j}"] = math.degrees(row[f"actual_TCP_pose_{j}"])
    _rewrite(good_log, deg)
    with pytest.raises(ValueError, match=r"good.csv: line 2, columns actual_TCP_pose_3..5: rotation vector of norm "
                                         r".* rad > 2 pi is not a rotation vector: looks like degrees"):
        read_log(good_log)


@pytest.mark.parametrize("unit, ticks, t0", [("ms", 1e3, 1.7e12), ("us", 1e6, 0.0), ("ns", 1e9, 1.7e18)])
def test_time_in_ms_us_ns_refused_with_the_hint_and_read_with_time_unit(good_log, tmp_path, unit, ticks, t0):
    ref = read_log(good_log)

    def change(k, row):
        row["timestamp"] = t0 + row["timestamp"] * ticks
    log = _rewrite(good_log, change, tmp_path / f"{unit}.csv")
    with pytest.raises(ValueError, match=re.escape(str(log)) + r": column 'timestamp': median time step .* s \(.* Hz\) "
                                         rf"with recording.time_unit=s, .*: looks like {unit}: "
                                         rf"set recording.time_unit={unit}$"):
        read_log(log)
    rec = read_log(log, {"time_unit": unit})
    assert rec.time_unit == unit and rec.gaps == []
    assert rec.period_s == pytest.approx(ref.period_s, abs=1e-6)  # epoch ns: 1.7e9 s to 2.4e-7 s
    assert rec.sample_hz == pytest.approx(ref.sample_hz, rel=1e-5)
    torch.testing.assert_close(rec.t_s - rec.t_s[0], ref.t_s - ref.t_s[0], rtol=0, atol=1e-6)
    assert float(rec.t_s[0]) == pytest.approx(t0 / ticks, rel=1e-15)
    assert torch.equal(rec.pose, ref.pose) and torch.equal(rec.q_cmd_rad, ref.q_cmd_rad)


def test_seconds_read_as_ms_refused(good_log):
    with pytest.raises(ValueError, match=r"median time step 0.02222 ms = 2.222e-05 s .*"
                                         r"looks like s: set recording.time_unit=s"):
        read_log(good_log, {"time_unit": "ms"})


@pytest.mark.parametrize("fmt, match", [
    ({"time_unit": "min"}, r"recording.time_unit='min' is not allowed: must be one of s, ms, us, ns"),
    ({"position_unit": "in"}, r"recording.position_unit='in' is not allowed: must be one of m, mm"),
    ({"pose_format": "euler"}, r"recording.pose_format='euler' is not allowed"),
    ({"delimiter": "tab"}, r"recording.delimiter='tab' is not allowed: must be one of auto, comma, space"),
    ({"gap_factor": 1.0}, r"recording.gap_factor=1.0 is not allowed: must be a number > 1"),
    ({"max_line_bytes": 0}, r"recording.max_line_bytes=0 is not allowed"),
    ({"tcp_offset": [0, 0, 0]}, r"recording.tcp_offset=\[0, 0, 0\] is not allowed: must be a pose vector of 6"),
])
def test_recording_option_errors(good_log, fmt, match):
    with pytest.raises(ValueError, match=match):
        read_log(good_log, fmt)


def test_recording_config_without_the_new_keys(good_log):
    """The monitor's structured RecordingConfig: keys it does not (yet) have take their defaults."""
    from omegaconf import OmegaConf

    from ur10fd.config.monitor import RecordingConfig

    rec = read_log(good_log, OmegaConf.structured(RecordingConfig))
    assert rec.time_unit == "s" and rec.gaps == [] and len(rec) == 10


# ---- gaps -------------------------------------------------------------------------------------
def test_a_2s_gap_is_recorded(robot, tmp_path):
    log = _simulate(robot, tmp_path / "gap.csv", t0_s=100.0)
    ref = read_log(log)
    t = ref.t_s.tolist()

    def shift(k, row):
        if k >= 5:
            row["timestamp"] += 2.0
    _rewrite(log, shift)
    rec = read_log(log)
    assert len(rec) == 10 and rec.period_s == pytest.approx(ref.period_s)
    assert len(rec.gaps) == 1
    g = rec.gaps[0]
    assert isinstance(g, Gap) and g.index == 5
    assert g == pytest.approx((5, t[4], t[5] + 2.0, t[5] + 2.0 - t[4]))
    assert rec.gap_spanning(t[3], t[6] + 2.0) == g  # over it
    assert rec.gap_spanning(t[4] + 1.0, t[4] + 1.5) == g  # inside it
    assert rec.gap_spanning(t[0], t[4]) is None and rec.gap_spanning(t[5] + 2.0, t[9] + 2.0) is None
    assert rec.gap_spanning(t[6] + 2.0, t[3]) == g  # either order
    assert rec.gap_spanning(0.05, 0.5, relative=True) == g and rec.gap_spanning(0.05, 0.5) is None
    assert read_log(log, {"gap_factor": 200}).gaps == []  # 2.02 s is 91 median periods
    assert read_log(log, {"gap_factor": 50}).gaps == [g]


def test_no_gap_in_a_regular_or_jittery_log(good_log):
    assert read_log(good_log).gaps == []

    def jitter(k, row):  # +-40 % of a period
        row["timestamp"] += (0.4 if k % 2 else -0.4) * 0.02 * (k not in (0, 9))
    _rewrite(good_log, jitter)
    assert read_log(good_log).gaps == []


# ---- reading as a stream -----------------------------------------------------------------------
def test_a_200mb_line_is_refused_in_little_memory(good_log, tmp_path):
    good = good_log.read_bytes().split(b"\n")
    big = tmp_path / "big.csv"
    chunk = _line_bytes(1 << 20, b"0.123456789,")
    with open(big, "wb") as fh:  # header, a data line, then a 200 MB line without an end
        fh.write(good[0] + b"\n" + good[1] + b"\n")
        for _ in range(200):
            fh.write(chunk)
    tracemalloc.start()
    t = time.perf_counter()
    try:
        with pytest.raises(ValueError, match=re.escape(str(big)) + r": line 3: longer than 65536 bytes"):
            read_log(big)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50e6, f"peak {peak / 1e6:.0f} MB"
    assert time.perf_counter() - t < 5.0


def test_line_bound_is_exact_and_set_by_max_line_bytes(good_log):
    lines = good_log.read_bytes().split(b"\n")
    width = max(len(ln) for ln in lines)
    widest = 1 + [len(ln) for ln in lines].index(width)
    assert len(read_log(good_log, {"max_line_bytes": width})) == 10
    for end in (b"\n", b"\r\n", b"\r"):
        good_log.write_bytes(end.join(lines))
        assert len(read_log(good_log, {"max_line_bytes": width})) == 10
    with pytest.raises(ValueError, match=rf"good.csv: line {widest}: longer than {width - 1} bytes"):
        read_log(good_log, {"max_line_bytes": width - 1})


def test_too_many_rows_refused(good_log, monkeypatch):
    monkeypatch.setattr(robot_log, "MAX_ROWS", 6)
    with pytest.raises(ValueError, match=r"good.csv: line 8: more than 6 data lines \(ur10fd.io.robot_log.MAX_ROWS\)"):
        read_log(good_log)


def test_a_non_utf8_byte_names_the_file_line_and_offset(good_log):
    data = good_log.read_bytes()
    start = sum(len(ln) + 1 for ln in data.split(b"\n")[:3])  # line 4
    good_log.write_bytes(data[:start + 7] + b"\xe9" + data[start + 8:])
    with pytest.raises(ValueError, match=re.escape(f"{good_log}: line 4, byte 8 (offset {start + 7} in the file): "
                                                   "0xe9 is not UTF-8")):
        read_log(good_log)


def test_utf8_and_line_endings_still_read(good_log):
    ref = read_log(good_log)
    data = good_log.read_bytes()
    for variant in (b"\xef\xbb\xbf" + data, data.replace(b"\n", b"\r\n"), data.replace(b"\n", b"\r"),
                    b"\n\n" + data.replace(b"\n", b"\n\n"), data.rstrip(b"\n")):
        good_log.write_bytes(variant)
        rec = read_log(good_log)
        assert torch.equal(rec.pose, ref.pose) and torch.equal(rec.t_s, ref.t_s)


def test_bad_quaternion_names_its_line_past_blank_lines(robot, tmp_path):
    from pytorch_kinematics.transforms import matrix_to_quaternion

    rec = read_log(_simulate(robot, tmp_path / "q.csv"))
    quat = matrix_to_quaternion(rec.pose[:, :3, :3])
    lines = ["timestamp " + " ".join(f"target_q_{j}" for j in range(6)) + " " + " ".join(f"trk_{j}" for j in range(7)), ""]
    for k in range(len(rec)):
        q = quat[k] * (1.1 if k == 4 else 1.0)
        vals = [float(rec.t_s[k])] + rec.q_cmd_rad[k].tolist() + rec.pose[k, :3, 3].tolist() + q.tolist()
        lines += [" ".join(format(v, ".17g") for v in vals), ""]
    (tmp_path / "trk.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"trk.txt: line 11, columns trk_3..6: quaternion norm 1.1 is not 1"):
        read_log(tmp_path / "trk.txt", {"pose_columns": "trk", "pose_format": "quat_wxyz"})


def test_unprintable_header_stays_on_one_line(good_log):
    data = good_log.read_bytes()
    good_log.write_bytes(data.replace(b"target_q_1", b"tar\x0bget\xc2\x85q\x1c_1", 1))
    with pytest.raises(ValueError) as exc:
        read_log(good_log)
    msg = str(exc.value)
    assert "missing column(s) target_q_1" in msg and "'tar\\x0bget\\x85q\\x1c_1'" in msg
    assert len(msg.splitlines()) == 1
