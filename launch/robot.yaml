# Perception plus the DOBOT Nova 2 driver: language query -> grasp -> pick.
#   geolang launch launch/robot.yaml --set dobot_driver.<param>=<value>
#   ros2 launch geolang_ros geolang.launch.py file:=robot.yaml
grace_period: 5.0
nodes:
  - name: perception
    executable: perception_node
    params_file: ../config/perception.yaml
    required: true
  - name: dobot_driver
    executable: dobot_driver_node
    params_file: ../config/dobot_driver.yaml
    required: true
