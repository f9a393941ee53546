<?xml version="1.0" encoding="UTF-8"?>
<!-- pidtune export of PID gains: robot apple_arm, plant realistic, motion slow, task gains given on the command line -->
<!-- from gains None - -gains -->
<!-- written 2026-12-23T18:44:14+00:00 by pidtune 0.1.0 -->
<!-- safety gate: PASSED on 100 held-out motions and 64 perturbed plants -->
<!-- fallback (revert to these, the robot's baseline gains): shoulder Kp=15 Ki=0 Kd=1; elbow Kp=30 Ki=0 Kd=1 -->
<!-- pidtune simulated a 500 Hz PID loop (ctrl_dt 0.002 s): run the controller at that rate -->
<!-- all metadata, machine-readable: the pidtune-meta line -->
<!-- strategy 4: position kp Nm/rad, ki Nm/rad per control tick, kd Nm s/rad; velocity and effort loops output PWM. Simulated as HEBI's plugin computes the cascade (pidtune.sim.hebi). -->
<!-- modules, in order: shoulder elbow -->
<!-- pidtune-meta: {"version":1,"pidtune":"0.1.0","written":"2026-12-23T18:44:14+00:00","robot_file":null,"plant":"realistic","motion":"slow","ctrl_dt":0.002,"source":{"kind":"gains","path":null,"which":"-\u002dgains"},"fallback":{"J1":[15.0,0.0,1.0],"J2":[30.0,0.0,1.0]},"on_drive":{"J1":{"model":"X8-16","strategy":4,"rate":1000.0,"gear_ratio":1462.222,"voltage":24.0,"speed_constant":1360.0,"terminal_resistance":3.19,"torque_constant":0.00626,"efficiency":0.65,"loops":{"position":{"kp":0.0,"ki":0.0,"kd":0.0,"feed_forward":0.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0},"velocity":{"kp":0.03,"ki":0.0,"kd":0.0,"feed_forward":1.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0},"effort":{"kp":0.1,"ki":0.0,"kd":0.0001,"feed_forward":1.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0}}},"J2":{"model":"X8-9","strategy":4,"rate":1000.0,"gear_ratio":762.22,"voltage":24.0,"speed_constant":1360.0,"terminal_resistance":3.19,"torque_constant":0.00626,"efficiency":0.65,"loops":{"position":{"kp":0.0,"ki":0.0,"kd":0.0,"feed_forward":0.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0},"velocity":{"kp":0.03,"ki":0.0,"kd":0.0,"feed_forward":1.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0},"effort":{"kp":0.1,"ki":0.0,"kd":0.0001,"feed_forward":1.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0}}}},"task":{"name":"gains given on the command line","heldout":"the multi-apple test set's first 100 apples (seed 1000)"},"gate":{"passed":true,"failed":[],"targets":100,"plants":64,"seed":3,"seeds":[3,4],"limits":{"max_crash_rate":0.0,"worst_error_ratio":1.0,"max_peak_torque":1.0,"max_saturation":0.1,"site_path":0.05,"site_goal":0.01,"site_grasp":0.01,"site_stopped_velocity":0.0,"goal_time":0.25,"joint_tolerances":[]},"tolerances":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"J1":{"trajectory":0.0573027387279253,"goal":0.01146054774558506,"grasp":0.01146054774558506,"lever_m":0.8725586439664103,"from":"site"},"J2":{"trajectory":0.09090909108266695,"goal":0.01818181821653339,"grasp":0.01818181821653339,"lever_m":0.549999998949865,"from":"site"}}},"margins":{"crash rate":0.0,"worst error / baseline's worst":0.7876036109706019,"goal met after the motion's end":0.25,"J1 peak torque / limit":0.928807302525169,"J1 time at the torque bound":0.09049558769911528,"J1 overshoot":0.0008127740029092792,"J1 path error":0.021256636084912302,"J1 error over the grasp":0.004382496178507424,"J1 goal error, settled":0.006281440556406594,"J2 peak torque / limit":0.8862352132797241,"J2 time at the torque bound":0.022471910715103155,"J2 overshoot":0.016402023523540227,"J2 path error":0.07658394917592867,"J2 error over the grasp":0.013834732263774602,"J2 goal error, settled":0.01638879129240009},"figures":{"crash_rate":0.0,"worst_reward":-0.11277945339679718,"median_reward":-0.05315729044377804,"nominal_median_reward":-0.05205256678164005,"joints":{"J1":{"unit":"rad","peak_torque":0.06345282730303313,"saturation":0.009055627509951591,"overshoot":0.010647773742675781,"drive_saturation":0.009055627509951591,"path_error":0.0320965051651001,"grasp_error":0.005697011947631836,"held_error":0.00441211462020874,"held_velocity":0.41546785831451416,"peak_torque_nm":2.411207437515259},"J2":{"unit":"rad","peak_torque":0.11376478672027587,"saturation":0.07715355604887009,"overshoot":0.0013575553894042969,"drive_saturation":0.07715355604887009,"path_error":0.01350855827331543,"grasp_error":0.003618955612182617,"held_error":0.0017930269241333008,"held_velocity":0.43077486753463745,"peak_torque_nm":2.2752957344055176}}},"baseline_worst_reward":-0.5414339303970337},"forced":false,"report":"studies/tune-hebi-2026-12-23/seed3.xml.gate.json","constraints":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"J1":{"trajectory":0.0573027387279253,"goal":0.01146054774558506,"grasp":0.01146054774558506,"lever_m":0.8725586439664103,"from":"site"},"J2":{"trajectory":0.09090909108266695,"goal":0.01818181821653339,"grasp":0.01818181821653339,"lever_m":0.549999998949865,"from":"site"}}},"robot":"apple_arm","joint_names":{"rail":"rail","J1":"shoulder","J2":"elbow","wrist":"wrist","gripper_roll":"gripper_roll","finger_left":"finger_left","finger_right":"finger_right"},"tuned":["J1","J2"],"torque_limits":{"rail":100.0,"J1":16.0,"J2":9.0,"wrist":4.1,"gripper_roll":4.1,"finger_left":0.52,"finger_right":0.52},"format":"hebi","modules":["shoulder","elbow"],"drive_gains":{"J1":[82.124605282336,0.00188987565,1.130990427269,2.0,16.0],"J2":[148.202660133225,0.0,2.288510241213,2.0,9.0]}} -->
<group_gains>
  <control_strategy>4 4</control_strategy>
  <position>
    <kp>82.124605282336 148.202660133225</kp>
    <ki>0.00188987565 0.0</ki>
    <kd>1.130990427269 2.288510241213</kd>
    <feed_forward>0.0 0.0</feed_forward>
    <min_output>-inf -inf</min_output>
    <max_output>inf inf</max_output>
    <output_lowpass>1.0 1.0</output_lowpass>
    <d_on_error>1 1</d_on_error>
  </position>
  <velocity>
    <kp>0.03 0.03</kp>
    <ki>0.0 0.0</ki>
    <kd>0.0 0.0</kd>
    <feed_forward>1.0 1.0</feed_forward>
    <min_output>-inf -inf</min_output>
    <max_output>inf inf</max_output>
    <output_lowpass>1.0 1.0</output_lowpass>
    <d_on_error>1 1</d_on_error>
  </velocity>
  <effort>
    <kp>0.1 0.1</kp>
    <ki>0.0 0.0</ki>
    <kd>0.0001 0.0001</kd>
    <feed_forward>1.0 1.0</feed_forward>
    <min_output>-inf -inf</min_output>
    <max_output>inf inf</max_output>
    <output_lowpass>1.0 1.0</output_lowpass>
    <d_on_error>1 1</d_on_error>
  </effort>
</group_gains>
