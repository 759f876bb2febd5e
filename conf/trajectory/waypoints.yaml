# Joint waypoints (degrees) joined by minimum-jerk segments, at times_s or timed by speed_fraction; the default is the
# study's path there and back. Fields and defaults: ur10fd.sim.motions.Waypoints.
defaults:
  - waypoints_schema
  - _self_
