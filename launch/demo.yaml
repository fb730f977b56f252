# The demo's node set (geolang demo / make demo): the DOBOT simulator with the arm where the bag was
# recorded, the driver (auto_execute), perception (shipped checkpoint, bundled eye-in-hand calibration)
# and the looping replay of the demo bag. `geolang demo` fills in at run time what depends on the bag
# and the machine: free loopback ports, start joints, the command log, the bag and calibration paths
# (see geolang_ros/demo/run.py). Perception loads its model while the driver connects and the replay
# starts (no `ready` on it here); the demo waits for its ready line itself.
grace_period: 3.0
nodes:
  - name: dobot_sim
    cmd: [python, -m, geolang_ros.demo.arm_simulator]
    ready: 'demo arm simulator ready'
    ready_timeout: 20
    required: true
  - name: perception
    executable: perception_node
    params_file: ../config/demo_perception.yaml
    required: true
  - name: dobot_driver
    executable: dobot_driver_node
    params_file: ../config/demo_dobot_driver.yaml
    ready: 'connected to the DOBOT controller'
    ready_timeout: 60
    required: true
  - name: replay
    executable: bag_replay_node
    parameters: {loop: true, rate: 1.0, progress: false, restamp: true}
    ready: 'replaying '
    ready_timeout: 60
    required: true
