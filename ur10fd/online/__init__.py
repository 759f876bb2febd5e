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
- :class:`DecisionLogic`: posterior smoothing (``kofn``, ``ema`` or ``none``) with hysteresis;
  :class:`JointHysteresis`: per-joint decisions (a joint declared faulty after its score stays at
  or above an on threshold for N samples, cleared after it stays below an off threshold for M).
- :class:`StreamDiagnoser` (:mod:`ur10fd.online.streaming`): the same stages for a causal
  sequence model (its state carried from sample to sample: a GRU step, a TCN or window ring
  buffer, in NumPy by :mod:`ur10fd.online.npstream`) or a model of another task, its answers
  (``posteriors``, ``joint_prob``, ``offset_deg``) under fixed names; checked against the
  batched model at construction.
- :class:`ScenarioSource`, :class:`PoseLogSource`: where samples come from (a simulated
  scenario, or a recorded log read by :mod:`ur10fd.io.robot_log`).
- :func:`run_stream`: the loop, with per-sample latency, optional wall-clock pacing and an
  optional live view; :func:`summarise`: accuracy, detection delay, false alarms, latency.
- the monitor job (``python -m ur10fd.monitor``) is :func:`ur10fd.jobs.monitoring.run_monitor`.

"""

from ur10fd.online.decision import (
           DIAGNOSIS_FAILED,
           NO_FAULT,
           SEVERAL,
           SMOOTHINGS,
           DecisionLogic,
           DecisionParams,
           JointHysteresis,
           JointParams,
)
from ur10fd.online.sample import SampleDiagnoser, SampleKinematics
from ur10fd.online.sources import PoseLogSource, ScenarioSource, truth_labels
from ur10fd.online.stream import (
           Trace,
           alarm_events,
           detection,
           latency_stats,
           run_answers,
           run_stream,
           summarise,
           summarise_joints,
)
from ur10fd.online.streaming import StreamDiagnoser
from ur10fd.online.views import LiveView, read_trace_csv, scopes_figure, write_trace_csv

__all__ = ["DIAGNOSIS_FAILED", "NO_FAULT", "SEVERAL", "SMOOTHINGS", "DecisionLogic", "DecisionParams", "JointHysteresis",
           "JointParams", "SampleDiagnoser", "SampleKinematics", "StreamDiagnoser", "PoseLogSource", "ScenarioSource",
           "truth_labels", "Trace", "alarm_events", "detection", "latency_stats", "run_answers", "run_stream",
           "summarise", "summarise_joints", "LiveView", "read_trace_csv", "scopes_figure", "write_trace_csv"]
