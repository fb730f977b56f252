# Progress of one pick sequence run by the driver node.
std_msgs/Header header

string query_id
# pre_grasp, open, descend, close, lift, drop_off, home, done, failed, refused
string step
uint32 step_index
uint32 step_count
bool finished
bool success
string message
# Grasp target in the base frame (metres) and the controller command sent for this step.
geometry_msgs/PoseStamped target
string command
