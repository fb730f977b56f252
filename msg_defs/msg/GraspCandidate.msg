# One 4-DoF parallel-jaw grasp (x, y, z, yaw, opening width).
#
# pose: the grasp centre in pose.header.frame_id. Orientation convention (both frames):
#   z axis = approach direction (from the gripper towards the object),
#   x axis = closing direction (the line the jaws move along),
#   y = z cross x.
# In the camera optical frame the approach is the optical axis (+z), rotated by yaw about it.
geometry_msgs/PoseStamped pose

# Rotation of the closing axis about the approach axis, radians, in the pose frame.
float32 yaw

# Opening width between the jaws, metres.
float32 width

# Predicted grasp quality in [0, 1].
float32 quality

# Depth (metres along the optical axis) used to back-project the grasp centre; 0 if unknown.
float32 depth

# Image-plane rectangle in the colour image, pixels and radians.
# angle: direction of the opening (width) axis from the image +u axis, counter-clockwise
# as seen on screen (towards -v), in (-pi/2, pi/2] (the OCID-VLG / CROG convention).
float32 center_u
float32 center_v
float32 rect_width     # along the opening axis (pixels)
float32 rect_height    # jaw size, perpendicular to the opening axis (pixels)
float32 angle
