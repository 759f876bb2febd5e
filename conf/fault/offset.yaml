# The study's fault: a constant offset plus A sin(2 pi f t) on the faulty joint(s), from the onset.
# Fed by the top-level knobs fault_deg, disturbance.amplitude_deg, disturbance.freq_hz, onset_s.
# Fields: ur10fd.sim.faults.Offset.
defaults:
  - offset_schema
  - _self_
offset_deg: ${fault_deg}
amplitude_deg: ${disturbance.amplitude_deg}
disturbance_hz: ${disturbance.freq_hz}
onset_s: ${onset_s}
