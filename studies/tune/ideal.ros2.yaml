# pidtune export of PID gains: robot apple_arm, plant ideal, motion slow, task gains given on the command line
# joint_trajectory_controller parameters, ROS 2 jazzy keys (effort interface)
# from gains None --gains
# written 2026-12-17T08:28:34+00:00 by pidtune 0.1.0
# safety gate: PASSED on 100 held-out motions and 64 perturbed plants
# fallback (revert to these, the robot's baseline gains): shoulder Kp=15 Ki=0 Kd=1; elbow Kp=30 Ki=0 Kd=1
# pidtune simulated a 500 Hz PID loop (ctrl_dt 0.002 s): run the controller at that rate
# all metadata, machine-readable: the pidtune-meta line
# pidtune-meta: {"version":1,"pidtune":"0.1.0","written":"2026-12-17T08:28:34+00:00","robot_file":null,"plant":"ideal","motion":"slow","ctrl_dt":0.002,"source":{"kind":"gains","path":null,"which":"-\u002dgains"},"fallback":{"J1":[15.0,0.0,1.0],"J2":[30.0,0.0,1.0]},"task":{"name":"gains given on the command line","heldout":"the multi-apple test set's first 100 apples (seed 1000)"},"gate":{"passed":true,"failed":[],"targets":100,"plants":64,"seed":0,"seeds":[0,1],"limits":{"max_crash_rate":0.0,"worst_error_ratio":1.0,"max_peak_torque":1.0,"max_saturation":0.1,"site_path":0.05,"site_goal":0.01,"site_grasp":0.01,"site_stopped_velocity":0.0,"goal_time":0.25,"joint_tolerances":[]},"tolerances":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"J1":{"trajectory":0.0573027387279253,"goal":0.01146054774558506,"grasp":0.01146054774558506,"lever_m":0.8725586439664103,"from":"site"},"J2":{"trajectory":0.09090909108266695,"goal":0.01818181821653339,"grasp":0.01818181821653339,"lever_m":0.549999998949865,"from":"site"}}},"margins":{"crash rate":0.0,"worst error / baseline's worst":0.9807660330401375,"goal met after the motion's end":0.25,"J1 peak torque / limit":0.876654215157032,"J1 time at the torque bound":0.1,"J1 overshoot":0.011271899044870949,"J1 path error":0.05561425835072804,"J1 error over the grasp":0.011029755175470925,"J1 goal error, settled":0.011373703778147316,"J2 peak torque / limit":0.8973720868428549,"J2 time at the torque bound":0.1,"J2 overshoot":0.018159168451518742,"J2 path error":0.09000739201650484,"J2 error over the grasp":0.017901557176799504,"J2 goal error, settled":0.018168228357524602},"figures":{"crash_rate":0.0,"worst_reward":-0.010210782289505005,"median_reward":-0.004113439237698913,"nominal_median_reward":-0.00396940391510725,"joints":{"J1":{"unit":"rad","peak_torque":0.12175232172012329,"saturation":0.0,"overshoot":0.00018864870071411133,"path_error":0.0016884803771972656,"grasp_error":0.0003960132598876953,"held_error":8.684396743774414e-05,"held_velocity":0.0021953254472464323,"peak_torque_nm":1.9480371475219727},"J2":{"unit":"rad","peak_torque":0.10262791315714519,"saturation":0.0,"overshoot":2.181529998779297e-05,"path_error":0.0009016990661621094,"grasp_error":0.0002802610397338867,"held_error":1.3589859008789062e-05,"held_velocity":0.010207781568169594,"peak_torque_nm":0.9236512184143066}}},"baseline_worst_reward":-0.5308724045753479},"forced":false,"report":"gains.yaml.gate.json","constraints":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"J1":{"trajectory":0.0573027387279253,"goal":0.01146054774558506,"grasp":0.01146054774558506,"lever_m":0.8725586439664103,"from":"site"},"J2":{"trajectory":0.09090909108266695,"goal":0.01818181821653339,"grasp":0.01818181821653339,"lever_m":0.549999998949865,"from":"site"}}},"robot":"apple_arm","joint_names":{"rail":"rail","J1":"shoulder","J2":"elbow","wrist":"wrist","gripper_roll":"gripper_roll","finger_left":"finger_left","finger_right":"finger_right"},"tuned":["J1","J2"],"torque_limits":{"rail":100.0,"J1":16.0,"J2":9.0,"wrist":4.1,"gripper_roll":4.1,"finger_left":0.52,"finger_right":0.52},"format":"ros2_control","ros_distro":"jazzy","controller":"joint_trajectory_controller"}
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
        i: 0.895384430885
        d: 100.0
        i_clamp_max: 2.0
        i_clamp_min: -2.0
        u_clamp_max: 16.0
        u_clamp_min: -16.0
        ff_velocity_scale: 0.0
        antiwindup_strategy: none
      elbow:
        p: 1000.0
        i: 0.141737014055
        d: 9.695900976658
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
