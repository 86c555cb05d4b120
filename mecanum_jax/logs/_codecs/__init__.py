"""Message codecs: one module per message type, the table of them, and the channel helpers.

* ``_registry``: the table the reader consults (message type -> kind, decoder).
* ``_channels``: find a topic, list its channels, mcap-ros2-support's generic decoder.
* ``_template``: the vectorised decoder of repeating CDR layouts the codecs share.
* ``_joint_state``: sensor_msgs/msg/JointState, foxglove.JointStates.
* ``_odometry``: nav_msgs/msg/Odometry, foxglove.Odometry.
* ``_pose``: geometry_msgs/msg/PoseStamped, PoseWithCovarianceStamped.
* ``_tf``: tf2_msgs/msg/TFMessage.
* ``_imu``: sensor_msgs/msg/Imu.
* ``_multi_array``: std_msgs/msg/Float64MultiArray (an effort topic).
"""
