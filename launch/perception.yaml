# The perception node alone, on a live camera (realsense-ros publishing under /camera/camera).
#   geolang launch launch/perception.yaml [--set perception.<param>=<value>]
#   ros2 launch geolang_ros geolang.launch.py file:=perception.yaml
nodes:
  - name: perception
    executable: perception_node
    params_file: ../config/perception.yaml
    required: true
