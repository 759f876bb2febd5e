"""Simulated real arms seen by a tracker, for the commissioning tests: a true UR10 drawn like real
ones (``draw_true_arm``: joint-origin deviations of real factory calibrations' sizes), a tracker
2 m from the base through a marker 6 cm off the flange, 0.03 mm / 0.006 deg noise per axis at
120 Hz, its clock 37 ms ahead of the robot's; the joints at 125 Hz (``actual_q``, 4 ms behind the
commanded ones), on a robot clock starting at 1000 s."""

from pathlib import Path

from ur10fd.io.tracker import TrackerSpec, simulate_streams
from ur10fd.sim.faults import FaultSpec
from ur10fd.sim.plant import Plant
from ur10fd.sim.trajectory import make_trajectory

TRACKER_IN_BASE = (1.6, -1.1, 0.5, 0.1, -0.2, 2.6)  # 2.0 m from the base
MARKER = (0.03, -0.02, 0.05, 0.3, 0.1, 0.5)
NOISE_MM, NOISE_DEG, OFFSET_S, LAG_S = 0.03, 0.006, 0.037, 0.004
CENTRE_DEG = [0, -90, 90, -90, 90, 0]
#: recording keys the commissioning sets: a run that uses one leaves these out
COMMISSIONED_KEYS = ("base_offset", "tcp_offset", "time_offset_s")


def simulate(d: Path, true, seed: int, duration_s: float, moving=range(6), rate_hz=120.0, offset_s=OFFSET_S,
             joint=0, fault_deg=0.0):
    """The two files of a random motion of ``duration_s`` by the arm ``true`` (a Robot) moving the
    joints ``moving`` (the others held), ``joint`` faulty by ``fault_deg`` (0: healthy), written in
    ``d``: the SimulatedStreams and the motion."""
    d.mkdir(parents=True, exist_ok=True)
    span = [170.0 if j in moving else 0.0 for j in range(6)]
    traj = make_trajectory("random", duration_s=duration_s, seed=seed, robot=true,
                           lower_deg=[c - s for c, s in zip(CENTRE_DEG, span)],
                           upper_deg=[c + s for c, s in zip(CENTRE_DEG, span)])
    spec = TrackerSpec(tracker_in_base=TRACKER_IN_BASE, marker_in_tool0=MARKER, rate_hz=rate_hz, time_offset_s=offset_s,
                       position_noise_mm=NOISE_MM, orientation_noise_deg=NOISE_DEG, seed=seed)
    sim = simulate_streams(d / "joints.csv", d / "tracker.csv", Plant(true, FaultSpec(offset_deg=fault_deg)), traj,
                           125.0, joint, spec, servo_lag_s=LAG_S, t0_s=1000.0)
    return sim, traj


def reading_keys(sim) -> dict:
    """The recording keys that read the files back, without those a commissioning estimates."""
    return {k: v for k, v in sim.recording().items() if k not in COMMISSIONED_KEYS}


def overrides(sim, commissioning=None) -> list:
    """``log=`` and ``recording.*=`` overrides of the files: with ``commissioning`` (a path) the
    commissioning's registration, marker and clock instead of the simulation's true ones."""
    out = sim.overrides()
    if commissioning is None:
        return out
    return [o for o in out if o.split("=")[0].split(".")[-1] not in COMMISSIONED_KEYS] + [f"commissioning={commissioning}"]
