"""ROS 2 Jazzy: the compensation node, a simulated ros2_control-like driver, a bridge player."""
