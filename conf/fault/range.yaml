# A fault of random size and sign on the faulty joint(s), drawn per sample or per motion (one
# plant call), plus an optional A sin(2 pi f t) with A and f drawn from ranges, from the onset.
# Not fed by fault_deg / disturbance.*: set fault.size_deg=[lo,hi], fault.amplitude_deg=[lo,hi],
# fault.disturbance_hz=[lo,hi]. Fields: ur10fd.sim.faults.Range.
defaults:
  - range_schema
  - _self_
size_deg: [0.1, 1.0]  # [lo, hi] deg; lo == hi: a fixed size (with a random sign if sign=both)
distribution: log_uniform  # log_uniform (needs lo > 0) | uniform
sign: both  # both | positive | negative
per: sample  # sample | motion
amplitude_deg: [0.0, 0.0]
disturbance_hz: [1.0, 1.0]
onset_s: ${onset_s}
