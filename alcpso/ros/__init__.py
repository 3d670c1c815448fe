"""What a ROS 2 robot stack reads and plays: a planned trajectory as ``trajectory_msgs/JointTrajectory``
(``joint_trajectory``). No ROS installation is needed: the message is written as the YAML that
``ros2 topic echo`` prints and ``ros2 topic pub`` reads."""
