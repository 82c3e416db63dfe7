uint64 timestamp
uint32 esc_errorcount
int32 esc_rpm
float32 esc_voltage
float32 esc_current
float32 esc_temperature
int16 motor_temperature
uint8 esc_state
uint8 actuator_function
uint8 ACTUATOR_FUNCTION_MOTOR1 = 101
uint8 ACTUATOR_FUNCTION_MOTOR_MAX = 112
uint16 failures
int8 esc_power
uint8 FAILURE_OVER_CURRENT = 0
uint8 FAILURE_OVER_VOLTAGE = 1
uint8 FAILURE_MOTOR_OVER_TEMPERATURE = 2
uint8 FAILURE_OVER_RPM = 3
uint8 FAILURE_INCONSISTENT_CMD = 4
uint8 FAILURE_MOTOR_STUCK = 5
uint8 FAILURE_GENERIC = 6
uint8 FAILURE_MOTOR_WARN_TEMPERATURE = 7
uint8 FAILURE_WARN_ESC_TEMPERATURE = 8
uint8 FAILURE_OVER_ESC_TEMPERATURE = 9
uint8 ESC_FAILURE_COUNT = 10
