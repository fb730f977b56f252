# State of the DOBOT controller as seen by the driver node.
std_msgs/Header header

bool connected
bool enabled
# Controller RobotMode (1 init, 3 power off, 4 disabled, 5 enabled/idle, 7 running,
# 8 single move, 9 error, 10 pause, 11 collision).
uint8 robot_mode
string robot_mode_name
uint64 current_command_id
float64 speed_scaling
# Active alarm/error IDs reported by the controller (empty when none).
int32[] error_ids
string last_error
# What the driver is doing: idle, picking, homing, stopped, error.
string activity
