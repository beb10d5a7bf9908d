std_msgs/Header header
xsens_mvn_msgs/LinkState[] states
