"""ROS 1 / ROS 2 bags and MCAP: :class:`~ductam_logs.parsers.ros.bag.RosbagParser` (``rosbag``),
:class:`~ductam_logs.parsers.ros.mcap_json.McapJsonParser` (``mcap``), the scanners of damaged files
and the packaged px4_msgs / mavros_msgs definitions (``msg/``)."""
