"""A gap in a log's time stamps is flagged by the monitor: in summary.json, the closing line,
and a detection delay that spans it says so."""

from ur10fd.config.compose import compose_config
from ur10fd.io.robot_log import simulate_log
from ur10fd.jobs.monitoring import closing_line, run_monitor
from ur10fd.sim.faults import FaultSpec
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory


def _log_with_gap(tmp_path, robot):
    path = simulate_log(tmp_path / "run.csv", Plant(robot, FaultSpec(offset_deg=0.5, onset_s=1.0)),
                        make_trajectory("linear", duration_s=4.0), 50, 3)
    head, *rows = path.read_text().splitlines()
    kept = [r for r in rows if not 1.0 <= float(r.split(",")[0]) < 3.0]  # 2 s without samples from the onset
    path.write_text("\n".join([head, *kept]) + "\n")
    return path


def test_a_gap_is_flagged_and_the_delay_spanning_it_says_so(tmp_path, robot):
    log = _log_with_gap(tmp_path, robot)
    cfg = compose_config("monitor", ["checkpoint=study", f"log={log}", "recording.labelled=true", "joint=3",
                                     "onset_s=1.0", "trajectory.duration_s=4.0"])
    s = run_monitor(cfg, tmp_path / "m")
    assert len(s["gaps"]) == 1 and abs(s["gaps"][0]["length_s"] - 2.02) < 0.03
    assert abs(s["sample_hz"] - 49.75) < 1e-6  # the median rate (4 s in 200 samples), not dragged down by the gap
    det = s["detection_decision"]
    assert det["detected"] and det["delay_s"] > 1.9 and det["spans_gap"] is not None
    line = closing_line(s, tmp_path / "m")
    assert "s gap in the log)" in line and "spans a 2.0" in line and "1 gap(s) in the log's time stamps" in line
    assert (tmp_path / "m" / "scopes.png").is_file()


def test_a_log_without_gaps_has_none(tmp_path, robot):
    log = simulate_log(tmp_path / "ok.csv", Plant(robot, FaultSpec(offset_deg=0.5, onset_s=1.0)),
                       make_trajectory("linear", duration_s=2.0), 50, 3)
    cfg = compose_config("monitor", ["checkpoint=study", f"log={log}", "recording.labelled=true", "joint=3",
                                     "onset_s=1.0", "scopes=false"])
    s = run_monitor(cfg, tmp_path / "m")
    assert s["gaps"] == [] and s["detection_decision"]["spans_gap"] is None
