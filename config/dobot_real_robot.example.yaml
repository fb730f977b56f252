# A real DOBOT Nova 2 on the robot's own network: copy this file, check every value, and load it
# after the defaults:
#   dobot_driver_node --ros-args --params-file config/dobot_driver.yaml --params-file my_robot.yaml
# The controller must be in TCP/IP mode (DobotStudio Pro, or RequestControl() while disabled).
# LAN1 default address; the PC needs an address in 192.168.5.x.
/**:
  ros__parameters:
    robot_ip: '192.168.5.1'
    dashboard_port: 29999
    feedback_port: 30004
    # start slowly on a real arm
    speed_factor: 10
    acceleration_ratio: 20
    velocity_ratio: 20
    # measure these on your cell
    payload_kg: 0.5
    table_height: 0.0
    tcp_offset: 0.15
    workspace_min: [0.20, -0.30, 0.01]
    workspace_max: [0.50, 0.30, 0.30]
    drop_off_pose: [250.0, -300.0, 250.0, 180.0, 0.0, 0.0]
    home_joints: [0.0, 0.0, -90.0, 0.0, 90.0, 0.0]
    # picks only through ~/execute_grasp until the cell is verified
    auto_execute: false
