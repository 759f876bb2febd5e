# A smooth random joint motion: random waypoints inside the arm's limits joined by minimum-jerk segments, each within
# speed_fraction of the joints' speed limits; seed picks the motion. Fields and defaults: ur10fd.sim.motions.Random.
defaults:
  - random_schema
  - _self_
