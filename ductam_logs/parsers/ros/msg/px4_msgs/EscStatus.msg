uint64 timestamp
uint8 CONNECTED_ESC_MAX = 12
uint8 ESC_CONNECTION_TYPE_PPM = 0
uint8 ESC_CONNECTION_TYPE_SERIAL = 1
uint8 ESC_CONNECTION_TYPE_ONESHOT = 2
uint8 ESC_CONNECTION_TYPE_I2C = 3
uint8 ESC_CONNECTION_TYPE_CAN = 4
uint8 ESC_CONNECTION_TYPE_DSHOT = 5
uint16 counter
uint8 esc_count
uint8 esc_connectiontype
uint16 esc_online_flags
uint16 esc_armed_flags
EscReport[12] esc
