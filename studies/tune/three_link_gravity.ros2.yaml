# pidtune export of PID gains: robot three_link, plant ideal, motion slow, task gains given on the command line for task file tests/robots/three_link/points.toml
# joint_trajectory_controller parameters, ROS 2 jazzy keys (effort interface)
# GRAVITY FEED-FORWARD (yaw, pitch, elbow): the Jazzy JTC adds each trajectory point's effort to the command on the effort interface: fill JointTrajectoryPoint.effort with the model's gravity torque at the point's positions (MuJoCo mj_rne at zero velocity and acceleration, or KDL's ChainIdSolver_RNE); these gains were verified with it.
# from gains None --gains
# written 2026-12-17T19:16:57+00:00 by pidtune 0.1.0
# safety gate: PASSED on 100 held-out motions and 64 perturbed plants
# fallback (revert to these, the robot's baseline gains): yaw Kp=30 Ki=0 Kd=1; pitch Kp=60 Ki=1 Kd=2; elbow Kp=40 Ki=0 Kd=1
# controller: anti-windup legacy; terms gravity (per joint: the pidtune-meta line's law)
# pidtune simulated a 500 Hz PID loop (ctrl_dt 0.002 s): run the controller at that rate
# all metadata, machine-readable: the pidtune-meta line
# pidtune-meta: {"version":1,"pidtune":"0.1.0","written":"2026-12-17T19:16:57+00:00","robot_file":"/work/main/tests/robots/three_link/three_link.toml","plant":"ideal","motion":"slow","ctrl_dt":0.002,"source":{"kind":"gains","path":null,"which":"-\u002dgains"},"fallback":{"yaw":[30.0,0.0,1.0],"pitch":[60.0,1.0,2.0],"elbow":[40.0,0.0,1.0]},"task_file":"/work/main/tests/robots/three_link/points.toml","task":{"name":"gains given on the command line for task file tests/robots/three_link/points.toml","heldout":"100 targets drawn near the 2 of task 'points' (tests/robots/three_link/points.toml; each moved joint shifted by up to 5% of its range, seed 0), none of them a training target"},"gate":{"passed":true,"failed":[],"targets":100,"plants":64,"seed":0,"seeds":[0,1],"limits":{"max_crash_rate":0.0,"worst_error_ratio":1.0,"max_peak_torque":1.0,"max_saturation":0.1,"site_path":0.05,"site_goal":0.01,"site_grasp":0.01,"site_stopped_velocity":0.0,"goal_time":0.25,"joint_tolerances":[]},"tolerances":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"yaw":{"trajectory":0.09515923650346235,"goal":0.01903184730069247,"grasp":0.01903184730069247,"lever_m":0.5254350690190832,"from":"site"},"pitch":{"trajectory":0.09512163201180958,"goal":0.019024326402361912,"grasp":0.019024326402361912,"lever_m":0.5256427895790559,"from":"site"},"elbow":{"trajectory":0.19999999999999987,"goal":0.03999999999999997,"grasp":0.03999999999999997,"lever_m":0.25000000000000017,"from":"site"}}},"margins":{"crash rate":0.0,"worst error / baseline's worst":0.8000365668414503,"goal met after the motion's end":0.25,"yaw peak torque / limit":0.8200870454311371,"yaw time at the torque bound":0.1,"yaw overshoot":0.01788592739937362,"yaw path error":0.08798134715638593,"yaw error over the grasp":0.018339569153948694,"yaw goal error, settled":0.018956779346962,"pitch peak torque / limit":0.44808852672576904,"pitch time at the torque bound":0.1,"pitch overshoot":0.014155014354403538,"pitch path error":0.08588392535058521,"pitch error over the grasp":0.01512428273599915,"pitch goal error, settled":0.01509173114937119,"elbow peak torque / limit":0.6280773162841797,"elbow time at the torque bound":0.1,"elbow overshoot":0.038959541320800754,"elbow path error":0.19501526355743395,"elbow error over the grasp":0.03916779994964597,"elbow goal error, settled":0.03907094240188596},"figures":{"crash_rate":0.0,"worst_reward":-0.025577174499630928,"median_reward":-0.014009414240717888,"nominal_median_reward":-0.012698999140411615,"joints":{"yaw":{"unit":"rad","peak_torque":0.17879636585712433,"saturation":0.0,"overshoot":0.0011459199013188481,"path_error":0.007117152214050293,"grasp_error":0.0006922781467437744,"held_error":7.079229544615373e-05,"held_velocity":0.0036434896755963564,"peak_torque_nm":1.4303709268569946},"pitch":{"unit":"rad","peak_torque":0.551911473274231,"saturation":0.0,"overshoot":0.004869312047958374,"path_error":0.009237706661224365,"grasp_error":0.0039000436663627625,"held_error":0.003932595252990723,"held_velocity":0.0005370295839384198,"peak_torque_nm":6.6229376792907715},"elbow":{"unit":"rad","peak_torque":0.3719226837158203,"saturation":0.0,"overshoot":0.0010404586791992188,"path_error":0.004984736442565918,"grasp_error":0.0006773471832275391,"held_error":0.0009198188781738281,"held_velocity":0.00019937001343350857,"peak_torque_nm":1.8596134185791016}}},"baseline_worst_reward":-0.13014516234397888},"forced":false,"report":"studies/tune/three_link_gravity.ros2.yaml.gate.json","constraints":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"yaw":{"trajectory":0.09515923650346235,"goal":0.01903184730069247,"grasp":0.01903184730069247,"lever_m":0.5254350690190832,"from":"site"},"pitch":{"trajectory":0.09512163201180958,"goal":0.019024326402361912,"grasp":0.019024326402361912,"lever_m":0.5256427895790559,"from":"site"},"elbow":{"trajectory":0.19999999999999987,"goal":0.03999999999999997,"grasp":0.03999999999999997,"lever_m":0.25000000000000017,"from":"site"}}},"robot":"three_link","joint_names":{"yaw":"yaw","pitch":"pitch","elbow":"elbow"},"tuned":["yaw","pitch","elbow"],"torque_limits":{"yaw":8.0,"pitch":12.0,"elbow":5.0},"law":{"antiwindup":"legacy","terms":["gravity"],"joints":{"yaw":{"ff_velocity_scale":0.0,"antiwindup":"legacy","tracking_time_constant":null,"derivative_cutoff":null,"gravity":true},"pitch":{"ff_velocity_scale":0.0,"antiwindup":"legacy","tracking_time_constant":null,"derivative_cutoff":null,"gravity":true},"elbow":{"ff_velocity_scale":0.0,"antiwindup":"legacy","tracking_time_constant":null,"derivative_cutoff":null,"gravity":true}}},"format":"ros2_control","ros_distro":"jazzy","controller":"joint_trajectory_controller"}
controller_manager:
  ros__parameters:
    update_rate: 500
    joint_trajectory_controller:
      type: joint_trajectory_controller/JointTrajectoryController
joint_trajectory_controller:
  ros__parameters:
    joints:
    - yaw
    - pitch
    - elbow
    command_interfaces:
    - effort
    state_interfaces:
    - position
    - velocity
    gains:
      yaw:
        p: 200.0
        i: 4.764918386936
        d: 1.736185401678
        i_clamp_max: 1.0
        i_clamp_min: -1.0
        u_clamp_max: 8.0
        u_clamp_min: -8.0
        ff_velocity_scale: 0.0
        antiwindup_strategy: legacy
      pitch:
        p: 200.0
        i: 2.144555151463
        d: 8.76659989357
        i_clamp_max: 1.0
        i_clamp_min: -1.0
        u_clamp_max: 12.0
        u_clamp_min: -12.0
        ff_velocity_scale: 0.0
        antiwindup_strategy: legacy
      elbow:
        p: 200.0
        i: 2.300946116447
        d: 4.116031527519
        i_clamp_max: 1.0
        i_clamp_min: -1.0
        u_clamp_max: 5.0
        u_clamp_min: -5.0
        ff_velocity_scale: 0.0
        antiwindup_strategy: legacy
    constraints:
      stopped_velocity_tolerance: 0.0
      goal_time: 0.25
      yaw:
        trajectory: 0.09515923650346235
        goal: 0.01903184730069247
      pitch:
        trajectory: 0.09512163201180958
        goal: 0.019024326402361912
      elbow:
        trajectory: 0.19999999999999987
        goal: 0.03999999999999997
