# A slow ramp on the faulty joint(s): offset_deg + rate_deg_s * (t - onset_s) from the onset, its
# magnitude capped at |max_deg| (0: no cap). Not fed by fault_deg / disturbance.*: set
# fault.offset_deg, fault.rate_deg_s. Fields: ur10fd.sim.faults.Drift.
defaults:
  - drift_schema
  - _self_
offset_deg: 0.0
rate_deg_s: 0.1
max_deg: 0.0
onset_s: ${onset_s}
