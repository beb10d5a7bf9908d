"""What the ROS 1 and ROS 2 front ends share, without either middleware (see each module)."""
