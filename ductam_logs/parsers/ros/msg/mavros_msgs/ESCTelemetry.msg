std_msgs/Header header
mavros_msgs/ESCTelemetryItem[] esc_telemetry
