"""The names under which the process keeps its readings in Memory."""

CAMERA_FRAME = "camera.frame"  # np.ndarray BGR picture, timestamped when taken
CAMERA_STATUS = "camera.status"  # "ok" | "stale: ..." written by the camera reader
ROBOT_POSE = "robot.pose"  # (x_mm, y_mm, theta_deg) odometry
ROBOT_SONAR = "robot.sonar"  # {index: range_mm}
ROBOT_STATUS = "robot.status"  # dict: battery_v, stalled, motors_enabled, moving
BODY_MOTION = "body.motion"  # the MotionRequest being executed, or None
BODY_RESULT = "body.result"  # ActionResult of the last finished action
BEHAVIOUR_STATUS = "behaviour.status"  # {behaviour name: status name}
LOCALIZATION = "navigation.localization"  # the navigator's latest state estimate
DATASET_SIZE = "training.dataset_size"  # records in the dataset being written
BRAIN_OVERRUN = "brain.overrun"  # dict: cycle, cycle_ms, period_ms, and the stage that took longest, stage_ms
