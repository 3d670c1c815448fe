"""The task layer: reading a task file, the IK, the limit families, the time-jerk problem."""
