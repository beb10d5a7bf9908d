# One body segment's kinematic state. header.frame_id: the segment's TF frame (skeleton_t8);
# pose in the bridge's reference frame (m; quaternion x, y, z, w as ROS orders it).
std_msgs/Header header
geometry_msgs/Pose pose
geometry_msgs/Twist twist
geometry_msgs/Accel accel
