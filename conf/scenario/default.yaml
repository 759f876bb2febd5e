# @package _global_
# The scenario's components, shared by train, evaluate and monitor (ur10fd.config.schema.ScenarioConfig).
# Pick another option with its group's name: robot=ur5, trajectory=linear, features=pose_quat, ...
defaults:
  - /robot: ur10
  - /trajectory: linear
  - /fault: offset
  - /measurement: exact
  - /features: pose_rpy
