# robot-brain configuration: every key, with its default. Copy, keep what you change.
# Units are in the key names: _mm millimetres, _deg degrees, _s seconds.

robot:
  port: fakepioneer://sim      # /dev/ttyS0, /dev/ttyUSB0 (real Pioneer), socket://localhost:8101 (MobileSim), fakepioneer://sim (built-in simulator)
  baud: 9600                   # the Pioneer 2's serial rate
  sip_timeout_s: 8.0           # no SIP for this long: drop the link and reconnect (ARIA keeps 8 s)
  sip_stale_s: 1.0             # no SIP for this long: STOP, E_STOP, then send nothing (not even PULSE) until one arrives; above 0, below the robot's 2 s watchdog
  reconnect_attempts: 5        # then give up with the reason
  params: {}                   # override the model's factors, e.g. {DistConvFactor: 0.84}

camera:
  source: sim                  # sim, a device index ("0"), a video file or stream URL, or folder:PATH (replay pictures)
  width_px: 320
  height_px: 240
  fps: 2.0                     # frames read per second (the picture before an action is the first one after the robot stopped)
  stale_after_s: 3.0           # no frame for this long: reported, and behaviours that need pictures stop the robot

sim:                           # used when robot.port is fakepioneer://
  world: default               # brain sim worlds lists them; or a path to a world YAML
  seed: 1
  realtime: false              # false: simulated time, many times faster than real; true: wall-clock (teleop)
  start: scenario1-start-a                # named place the robot starts at

training:
  step_mm: 500                 # Z: length of the move action (the thesis used 500 and 1000)
  turn_deg: 90                 # angle of the left/right actions
  action_timeout_s: 10         # X: an action not done by then ends as "timeout"
  obstacle_backoff_mm: 300     # Y: the enforced "obstacle" action backs off this far
  obstacle_range_mm: 250       # a front sonar nearer than this while moving forward stops the move
  dataset: robot-brain-data/datasets/training   # where training pictures and log.csv go (appended to)
  seed: 0                      # random action choice
  explore: frontier            # frontier: towards poses not yet photographed (by odometry); random: the thesis's wander
  escape_after: 2              # blocked outcomes in a row before the wander escapes the wedge; 0: never (the thesis)

processing:
  method: neural-gas           # or kmeans
  clusters: auto               # a number, or auto: arena_m2 / step^2 x 4 headings
  arena_m2: 16.0
  pca: 0                       # project onto N principal components first; 0: none
  seed: 0

navigation:
  model: robot-brain-data/models/current
  navigator: pose-map          # pose-map: odometry + vision on the pose map; clusters: the thesis's cluster states
  planner: value-iteration     # prioritized-sweeping, policy-iteration (clusters only), or random (random search baseline)
  epsilon: 0.1                 # chance of a random action (the thesis: 0.1 in experiments)
  discount: 0.9
  max_actions: 100             # give up after this many actions...
  max_time_s: 500              # ...or this long (the thesis: 500 s)
  action_selection: belief     # belief: weigh every state's plan by the Bayes filter (QMDP); most-probable: the thesis
  repeat_unchanged: false      # plan a move that kept the same view as "not done yet" (the policy repeats it)
  escape_after: 2              # blocked outcomes in a row before an escape from the wedge, as in training; 0: never

daemon:
  socket: robot-brain-data/brain.sock   # control socket for brain status/train/navigate/stop (owner and group only)
  cycle_period_s: 0.1          # the Brain loop's period
  memory_log: robot-brain-data/memory/memory.sqlite
  memory_log_max_mb: 256       # one memory log file (pictures included) is kept under this size; 4 rotated files more
