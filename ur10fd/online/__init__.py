"""Online diagnosis: the study's Simulink model as a stream, one sample at a time.

The stages are the package's own (trajectory -> fault injection -> kinematics -> features ->
normalisation -> model -> posteriors -> decision); this module runs them per sample, with no
look-ahead, and adds the decision logic an operator can trust:

- :class:`SampleKinematics`, :class:`SampleDiagnoser`: the kinematics, feature, normalisation,
  model and posterior stages for one sample. A PyTorch call costs a few microseconds of dispatch
  whatever the size of its tensor, so the batched stages take ~300 us per sample; these classes
  take the stages' own constants (the robot's folded float64 transforms, the scaler's bounds, the
  network's weights) and evaluate them on preallocated NumPy buffers. At construction each checks
  itself against the batched stage functions (``robot.fk``, the feature kind, ``scaler``,
  ``model``) on random inputs and refuses to run if they disagree; a feature kind or model they do
  not know runs through the batched stage functions on a batch of one (slow but exact).
- :class:`DecisionLogic`: posterior smoothing (``kofn``, ``ema`` or ``none``) with hysteresis.
- :class:`ScenarioSource`, :class:`PoseLogSource`: where samples come from (a simulated
  scenario, or a recorded log read by :mod:`ur10fd.io.robot_log`).
- :func:`run_stream`: the loop, with per-sample latency, optional wall-clock pacing and an
  optional live view; :func:`summarise`: accuracy, detection delay, false alarms, latency.
- the monitor job (``python -m ur10fd.monitor``) is :func:`ur10fd.jobs.monitoring.run_monitor`.

"""

from ur10fd.online.decision import (
           NO_FAULT,
           SEVERAL,
           SMOOTHINGS,
           DecisionLogic,
           DecisionParams,
)
from ur10fd.online.sample import SampleDiagnoser, SampleKinematics
from ur10fd.online.sources import PoseLogSource, ScenarioSource, truth_labels
from ur10fd.online.stream import (
           Trace,
           alarm_events,
           detection,
           latency_stats,
           run_stream,
           summarise,
)
from ur10fd.online.views import LiveView, read_trace_csv, scopes_figure, write_trace_csv

__all__ = ["DIAGNOSIS_FAILED", "NO_FAULT", "SEVERAL", "SMOOTHINGS", "DecisionLogic", "DecisionParams", "SampleDiagnoser",
           "SampleKinematics", "PoseLogSource", "ScenarioSource", "truth_labels", "Trace", "alarm_events",
           "detection", "latency_stats", "run_stream", "summarise", "LiveView", "read_trace_csv",
           "scopes_figure", "write_trace_csv"]
