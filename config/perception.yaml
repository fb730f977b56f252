# perception_node defaults: a D405 on realsense-ros >= 4.57.4, launched with
#   ros2 launch realsense2_camera rs_launch.py align_depth.enable:=true enable_sync:=true \
#     depth_module.depth_profile:=848x480x30 depth_module.color_profile:=848x480x30
# Run:  perception_node --ros-args --params-file config/perception.yaml
# Older wrappers (<= 4.57.3) name the D405 colour topic image_rect_raw: add
#   --params-file config/perception_legacy_topics.yaml after this file (an overlay of that one value).
/**:
  ros__parameters:
    # realsense-ros >= 4.57.4 name of the D405 colour stream (<= 4.57.3: .../color/image_rect_raw)
    color_topic: '/camera/camera/color/image_raw'
    # depth aligned to colour (launch realsense with align_depth.enable:=true)
    depth_topic: '/camera/camera/aligned_depth_to_color/image_raw'
    # intrinsics of the aligned depth = colour intrinsics
    camera_info_topic: '/camera/camera/aligned_depth_to_color/camera_info'
    # std_msgs/String queries; "[id=XYZ] text" carries a caller id
    query_topic: '/grasp_query'
    # also take the tool pose (eye-in-hand) from this PoseStamped topic in base_frame ('' = /tf only)
    tool_pose_topic: ''
    # '' = the checkpoint shipped with geolang_core
    checkpoint: ''
    # cpu or cuda[:N]
    device: 'cpu'
    # run the model in a child process, so image callbacks never wait for the GIL (30 Hz, no frame loss)
    inference_process: true
    # torch threads for inference (0 = one per core)
    inference_threads: 0
    # niceness added to the inference child: on a loaded machine image callbacks run first (0 = same)
    inference_nice: 10
    # history depth of the colour and depth subscriptions (frames buffered while the node is busy)
    image_queue_depth: 10
    # target-mask probability threshold
    mask_threshold: 0.35
    # minimum grasp quality of a candidate (a quality-map peak)
    quality_threshold: 0.4
    # least distance between two grasp peaks, in model input pixels
    min_distance: 2
    # number of ranked grasp candidates
    top_n: 5
    # seek grasp peaks on the predicted target only
    grasps_in_mask: true
    # half-size (px) of the depth window read at a grasp centre
    depth_radius: 3
    # widen each grasp to clear the predicted target along its closing line, centred on it
    fit_grasp_opening: true
    # slide a grasp across a long target (stick, lying bottle) to the middle of its long axis
    centre_long_objects: true
    # fit each grasp in 3D to the part of the target above the fingertips (table plane from the depth)
    fit_grasp_on_top: true
    # with it: close where the target is narrowest (false: the model's angle unless a finger meets a neighbour)
    turn_grasps_to_narrowest: false
    # a query names one object: keep only the predicted mask's strongest connected component
    single_object: true
    # redraw the mask's outline along the colour edges (a colour-guided filter)
    refine_mask: true
    # turn grasps on a target lying across the view to close across its silhouette's short axis
    mask_axis_angles: false
    # also ask on the mirrored frame with left/right swapped and average (about 2x the model time; false halves it)
    mirror_tta: true
    # the gripper's largest opening (m): a fitted grasp wider than this turns to the object's short side
    gripper_max_opening: 0.085
    # frame of the outputs when the colour header has no frame_id
    camera_frame: 'camera_color_optical_frame'
    # robot base frame of /geolang/grasp_base
    base_frame: 'base_link'
    # hand-eye file ('' = camera-frame results only), e.g. ~/.ros2/easy_handeye2/calibrations/nova2.calib
    calibration_file: ''
    # auto | easy_handeye2 | easy_handeye | geolang | none
    calibration_type: 'auto'
    # TF frame of the tool (DOBOT's description: base_link -> Link1..Link6); eye-in-hand camera parent
    tool_frame: 'Link6'
    # eye-in-hand: feed the tool pose from base_frame -> tool_frame on /tf (the DOBOT driver publishes it)
    tool_pose_from_tf: true
    # publish the hand-eye transform on /tf_static and the best valid base grasp on /tf
    # (the camera frame gets this one parent: launch realsense-ros with publish_tf:=false)
    publish_tf: true
    # TF frame of the best valid base grasp (parent base_frame)
    grasp_frame: 'geolang_grasp'
    # seconds between the colour stamp and the nearest tool pose, at most (else: base grasp invalid)
    tool_pose_max_gap: 0.2
    # seconds of tool poses kept for lookup by frame stamp: longer than any query can take
    tool_pose_history: 30.0
    # base grasp invalid when the newest tool pose is this far (m, deg) from the one at the frame stamp
    arm_moved_tolerance_m: 0.005
    arm_moved_tolerance_deg: 1.0
    # workspace box of a valid base grasp (m, base frame; the Nova 2 reaches 0.625 m)
    workspace_x_min: -0.7
    workspace_x_max: 0.7
    workspace_y_min: -0.7
    workspace_y_max: 0.7
    workspace_z_max: 0.7
    # lowest valid base-grasp z (m): the table top the arm stands on (z = 0) less 1 cm of depth noise
    min_grasp_z: -0.01
    # the table seen in the frame must lie at table_z (m, base frame) within table_tolerance_m, or the
    # tool pose does not match the frame (a restamped replay after the arm moved); 0 turns it off
    table_z: 0.0
    table_tolerance_m: 0.02
    # seconds; colour and aligned depth share one stamp with align_depth.enable
    sync_slop: 0.02
    # messages kept per input by the synchroniser
    sync_queue_size: 10
    # seconds; a query uses the newest synced frame at most this old (by arrival)
    max_frame_age: 0.5
    # seconds a query waits for a fresh frame
    query_timeout: 2.0
    # queries waiting for inference; one more gets an ERROR_QUEUE_FULL result
    queue_size: 4
    # metres per 16UC1 unit (realsense-ros always publishes millimetres)
    depth_scale: 0.001
    # publish /geolang/overlay (rgb8) when someone subscribes
    publish_overlay: true
    # seconds between /diagnostics messages
    diagnostics_period: 1.0
