std_msgs/Header header
mavros_msgs/ESCStatusItem[] esc_status
