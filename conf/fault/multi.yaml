# Several faulty joints at once, each its own size: the number of faulty joints drawn from
# n_faulty_probs = [p0, p1, ..., pK] (0..K joints, K <= dof, summing to 1), which joints uniformly,
# each joint's size and sign drawn as fault=range's, per sample or per motion, from the onset.
# Not fed by fault_deg / disturbance.*: set fault.size_deg=[lo,hi]. Fields: ur10fd.sim.faults.Multi.
defaults:
  - multi_schema
  - _self_
n_faulty_probs: [0.25, 0.25, 0.25, 0.25]  # P(0), P(1), P(2), P(3) faulty joints
size_deg: [0.1, 1.0]  # [lo, hi] deg per faulty joint; lo == hi: a fixed size
distribution: log_uniform  # log_uniform (needs lo > 0) | uniform
sign: both  # both | positive | negative
per: sample  # sample | motion (one size per joint per plant call)
onset_s: ${onset_s}
