"""The planned ``trajectory_msgs/JointTrajectory`` as a ROS 2 bag in MCAP, which ``ros2 bag play`` and
Foxglove read: one message (the one of ``joint_trajectory.message``) on the topic a joint trajectory
controller listens to, CDR-encoded with its full message definition, so that no ROS install is needed to
write it (the ``mcap-ros2-support`` package, the extra ``ros``). ``ros2 bag play OUT.mcap --remap
/joint_trajectory_controller/joint_trajectory:=/your_controller/joint_trajectory`` sends it to another
controller.
"""

from __future__ import annotations

import io

from ..base.errors import InputError
from ..base.outputs import atomic_path
from . import joint_trajectory

SUFFIX = ".mcap"
TOPIC = "/joint_trajectory_controller/joint_trajectory"     # ros2_controllers' default controller's topic
DATATYPE = "trajectory_msgs/msg/JointTrajectory"
_RULE = "=" * 80
# The definition as rosbag2 stores it: the message's own text, then each type it uses after a MSG: line.
DEFINITION = "\n".join([
    "std_msgs/Header header", "string[] joint_names", "JointTrajectoryPoint[] points",
    _RULE, "MSG: std_msgs/Header", "builtin_interfaces/Time stamp", "string frame_id",
    _RULE, "MSG: builtin_interfaces/Time", "int32 sec", "uint32 nanosec",
    _RULE, "MSG: trajectory_msgs/JointTrajectoryPoint", "float64[] positions", "float64[] velocities",
    "float64[] accelerations", "float64[] effort", "builtin_interfaces/Duration time_from_start",
    _RULE, "MSG: builtin_interfaces/Duration", "int32 sec", "uint32 nanosec", ""])


def available() -> bool:
    """Whether mcap-ros2-support (the extra ``ros``) can be imported."""
    import importlib.util

    return importlib.util.find_spec("mcap_ros2") is not None


def write(target, trajectory, joint_names, dynamics=None, topic: str = TOPIC) -> None:
    """Write the trajectory's JointTrajectory whole to ``target`` (a path or an ``outputs.Target``) as a bag
    of one message, logged at t = 0."""
    try:
        from mcap_ros2.writer import Writer
    except ImportError:
        raise InputError('writing a ROS 2 bag (.mcap) needs the extra "ros": pip install "alcpso[ros]" '
                         "(mcap-ros2-support); a .yaml needs nothing") from None
    msg = joint_trajectory.message(trajectory, joint_names, dynamics)
    with atomic_path(target, "--trajectory-out") as tmp, open(tmp, "wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef(DATATYPE, DEFINITION)
        writer.write_message(topic, schema, msg, log_time=0, publish_time=0, sequence=0)
        writer.finish()


def read(path) -> dict:
    """The first JointTrajectory of a bag, as the dict ``joint_trajectory.message`` makes (for checks)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from ..base.inputs import read_bytes

    reader = make_reader(io.BytesIO(read_bytes(path, "a ROS 2 bag")), decoder_factories=[DecoderFactory()])
    for _, channel, _, r in reader.iter_decoded_messages():
        return {"header": {"stamp": {"sec": r.header.stamp.sec, "nanosec": r.header.stamp.nanosec},
                           "frame_id": r.header.frame_id},
                "joint_names": list(r.joint_names), "topic": channel.topic,
                "points": [{"positions": list(p.positions), "velocities": list(p.velocities),
                            "accelerations": list(p.accelerations), "effort": list(p.effort),
                            "time_from_start": {"sec": p.time_from_start.sec, "nanosec": p.time_from_start.nanosec}}
                           for p in r.points]}
    raise ValueError(f"{path}: holds no message")
