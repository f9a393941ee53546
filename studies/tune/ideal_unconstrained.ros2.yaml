# pidtune export of PID gains: robot apple_arm, plant ideal, motion slow, task gains given on the command line
# joint_trajectory_controller parameters, ROS 2 jazzy keys (effort interface)
# from gains None --gains
# written 2026-12-17T08:30:40+00:00 by pidtune 0.1.0
# safety gate: PASSED on 100 held-out motions and 64 perturbed plants
# fallback (revert to these, the robot's baseline gains): shoulder Kp=15 Ki=0 Kd=1; elbow Kp=30 Ki=0 Kd=1
# pidtune simulated a 500 Hz PID loop (ctrl_dt 0.002 s): run the controller at that rate
# all metadata, machine-readable: the pidtune-meta line
# pidtune-meta: {"version":1,"pidtune":"0.1.0","written":"2026-12-17T08:30:40+00:00","robot_file":null,"plant":"ideal","motion":"slow","ctrl_dt":0.002,"source":{"kind":"gains","path":null,"which":"-\u002dgains"},"fallback":{"J1":[15.0,0.0,1.0],"J2":[30.0,0.0,1.0]},"task":{"name":"gains given on the command line","heldout":"the multi-apple test set's first 100 apples (seed 1000)"},"gate":{"passed":true,"failed":[],"targets":100,"plants":64,"seed":0,"seeds":[0,1],"limits":{"max_crash_rate":0.0,"worst_error_ratio":1.0,"max_peak_torque":1.0,"max_saturation":0.1,"site_path":0.05,"site_goal":0.01,"site_grasp":0.01,"site_stopped_velocity":0.0,"goal_time":0.25,"joint_tolerances":[]},"tolerances":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"J1":{"trajectory":0.0573027387279253,"goal":0.01146054774558506,"grasp":0.01146054774558506,"lever_m":0.8725586439664103,"from":"site"},"J2":{"trajectory":0.09090909108266695,"goal":0.01818181821653339,"grasp":0.01818181821653339,"lever_m":0.549999998949865,"from":"site"}}},"margins":{"crash rate":0.0,"worst error / baseline's worst":0.9843300278861842,"goal met after the motion's end":0.25,"J1 peak torque / limit":0.8574385941028595,"J1 time at the torque bound":0.1,"J1 overshoot":0.011276309788584328,"J1 path error":0.05559804588734913,"J1 error over the grasp":0.011034374535441017,"J1 goal error, settled":0.011392121613382912,"J2 peak torque / limit":0.41819302241007483,"J2 time at the torque bound":0.1,"J2 overshoot":0.018067854135722844,"J2 path error":0.09008213624105318,"J2 error over the grasp":0.017807501047343938,"J2 goal error, settled":0.018121498316020695},"figures":{"crash_rate":0.0,"worst_reward":-0.008318755775690079,"median_reward":-0.004117722623050213,"nominal_median_reward":-0.0039749969728291035,"joints":{"J1":{"unit":"rad","peak_torque":0.1425614058971405,"saturation":0.0,"overshoot":0.00018423795700073242,"path_error":0.0017046928405761719,"grasp_error":0.00037384033203125,"held_error":6.842613220214844e-05,"held_velocity":0.011472164653241634,"peak_torque_nm":2.280982494354248},"J2":{"unit":"rad","peak_torque":0.5818069775899252,"saturation":0.0,"overshoot":9.679794311523438e-05,"path_error":0.0008269548416137695,"grasp_error":0.00036525726318359375,"held_error":6.031990051269531e-05,"held_velocity":0.05233215540647507,"peak_torque_nm":5.236262798309326}}},"baseline_worst_reward":-0.5308724045753479},"forced":false,"report":"gains.yaml.gate.json","constraints":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"J1":{"trajectory":0.0573027387279253,"goal":0.01146054774558506,"grasp":0.01146054774558506,"lever_m":0.8725586439664103,"from":"site"},"J2":{"trajectory":0.09090909108266695,"goal":0.01818181821653339,"grasp":0.01818181821653339,"lever_m":0.549999998949865,"from":"site"}}},"robot":"apple_arm","joint_names":{"rail":"rail","J1":"shoulder","J2":"elbow","wrist":"wrist","gripper_roll":"gripper_roll","finger_left":"finger_left","finger_right":"finger_right"},"tuned":["J1","J2"],"torque_limits":{"rail":100.0,"J1":16.0,"J2":9.0,"wrist":4.1,"gripper_roll":4.1,"finger_left":0.52,"finger_right":0.52},"format":"ros2_control","ros_distro":"jazzy","controller":"joint_trajectory_controller"}
controller_manager:
  ros__parameters:
    update_rate: 500
    joint_trajectory_controller:
      type: joint_trajectory_controller/JointTrajectoryController
joint_trajectory_controller:
  ros__parameters:
    joints:
    - rail
    - shoulder
    - elbow
    - wrist
    - gripper_roll
    - finger_left
    - finger_right
    command_interfaces:
    - effort
    state_interfaces:
    - position
    - velocity
    gains:
      rail:
        p: 4000.0
        i: 4000.0
        d: 300.0
        i_clamp_max: 60.0
        i_clamp_min: -60.0
        u_clamp_max: 100.0
        u_clamp_min: -100.0
        ff_velocity_scale: 0.0
        antiwindup_strategy: none
      shoulder:
        p: 1000.0
        i: 0.368758440018
        d: 93.554085493088
        i_clamp_max: 2.0
        i_clamp_min: -2.0
        u_clamp_max: 16.0
        u_clamp_min: -16.0
        ff_velocity_scale: 0.0
        antiwindup_strategy: none
      elbow:
        p: 1000.0
        i: 0.956267058849
        d: 57.159215211868
        i_clamp_max: 2.0
        i_clamp_min: -2.0
        u_clamp_max: 9.0
        u_clamp_min: -9.0
        ff_velocity_scale: 0.0
        antiwindup_strategy: none
      wrist:
        p: 20.0
        i: 0.5
        d: 0.2
        i_clamp_max: 1.0
        i_clamp_min: -1.0
        u_clamp_max: 4.1
        u_clamp_min: -4.1
        ff_velocity_scale: 0.0
        antiwindup_strategy: none
      gripper_roll:
        p: 10.0
        i: 0.5
        d: 0.1
        i_clamp_max: 1.0
        i_clamp_min: -1.0
        u_clamp_max: 4.1
        u_clamp_min: -4.1
        ff_velocity_scale: 0.0
        antiwindup_strategy: none
      finger_left:
        p: 2.0
        i: 0.0
        d: 0.02
        i_clamp_max: 0.1
        i_clamp_min: -0.1
        u_clamp_max: 0.52
        u_clamp_min: -0.52
        ff_velocity_scale: 0.0
        antiwindup_strategy: none
      finger_right:
        p: 2.0
        i: 0.0
        d: 0.02
        i_clamp_max: 0.1
        i_clamp_min: -0.1
        u_clamp_max: 0.52
        u_clamp_min: -0.52
        ff_velocity_scale: 0.0
        antiwindup_strategy: none
    constraints:
      stopped_velocity_tolerance: 0.0
      goal_time: 0.25
      shoulder:
        trajectory: 0.0573027387279253
        goal: 0.01146054774558506
      elbow:
        trajectory: 0.09090909108266695
        goal: 0.01818181821653339
