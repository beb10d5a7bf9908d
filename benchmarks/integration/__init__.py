"""Whole ROS loops measured end to end."""
