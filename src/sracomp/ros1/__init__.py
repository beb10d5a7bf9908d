"""ROS integration: the compensation node, a simulated arm driver, a TF player (ROS 1, rospy)
and bag reading/writing (ROS 1 and ROS 2, with rosbags; no ROS needed).

rospy is imported only by the node modules; install Debian's python3-rospy and run them with a
Python that sees it (``make test`` builds ``.venv-ros`` for that).
"""
