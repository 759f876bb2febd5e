# ur10fd online diagnosis: `python -m ur10fd.monitor checkpoint=PATH [log=FILE.csv] key=value ...`.
# Keys are typed by ur10fd.config.monitor.MonitorConfig: an unknown key or a wrong type is refused
# before any work. Outputs (trace.csv, scopes.png, summary.json) go to Hydra's run directory.
defaults:
  - monitor_schema
  - hydra: default
  - _self_

checkpoint: null     # required: a ur10fd checkpoint (.pt) or the study's exported network (.json)
# the scenario (the study's Simulink settings)
joint: 3             # faulty joint 1..6, 0 for no fault, or a list such as [2,5]
fault_deg: 0.5       # constant offset on the faulty joint(s), deg
disturbance:
  amplitude_deg: 0.0 # A of A sin(2 pi f t), deg
  freq_hz: 1.0       # f, Hz
onset_s: 0.0         # the fault starts at this time, s
freq: 200            # sampling rate, Hz
trajectory:
  kind: linear       # the study's path, start_deg -> end_deg over duration_s
  duration_s: 5.0
urdf: null           # null: urdf/ur10.urdf
# a recorded log instead of the scenario (ur_rtde: comma-separated; RTDE client: space-separated)
log: null
recording:
  delimiter: auto
  time_column: timestamp
  q_columns: target_q
  pose_columns: actual_TCP_pose   # or a tracker's column set, e.g. tracker_pose with pose_format quat_wxyz
  pose_format: rotvec
  position_unit: m
  tcp_offset: [0, 0, 0, 0, 0, 0]  # TCP set on the robot (m, rotation vector); its inverse is applied
  base_offset: [0, 0, 0, 0, 0, 0] # the log's base frame in ur10fd's base frame
  labelled: false                 # true: joint and onset_s give the log's ground truth
decision:
  smoothing: kofn    # kofn (k of the last n argmax votes) | ema | none
  alpha: 0.2         # ema: weight of the newest posterior
  n: 10              # kofn: window, samples
  enter: 0.8         # switch to a class whose score reaches this
  exit: 0.5          # release a fault decision to no fault when its score drops below this
realtime: false      # pace the loop to the wall clock
live: false          # live matplotlib view (needs a display)
live_every: 20
scopes: true
fast: true
threads: 1
