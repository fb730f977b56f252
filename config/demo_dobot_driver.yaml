# dobot_driver_node in the demo (geolang demo / make demo): on top of the node's defaults
# (config/dobot_driver.yaml), pick at once when a base-frame grasp arrives. The demo sets the
# simulator's ports at run time (free loopback ports, so it never collides with a running dobot-sim).
/**:
  ros__parameters:
    robot_ip: '127.0.0.1'
    # pick as soon as /geolang/grasp_base arrives
    auto_execute: true
    # width and query id from the /geolang/result with the same stamp
    use_result: true
    result_wait: 1.0
    # the demo's table is the generator's, z = 0 in the base frame (geolang_ros/demo/scenario.py)
    table_height: 0.0
    # the grasp centre is commanded to the flange (the demo grades that point)
    tcp_offset: 0.0
    top_down: true
    step_timeout: 30.0
