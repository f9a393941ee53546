<?xml version="1.0" encoding="UTF-8"?>
<!-- pidtune export of PID gains: robot apple_arm, plant realistic, motion slow, task gains given on the command line -->
<!-- from gains None - -gains -->
<!-- written 2026-12-23T18:41:58+00:00 by pidtune 0.1.0 -->
<!-- safety gate: PASSED on 100 held-out motions and 64 perturbed plants -->
<!-- fallback (revert to these, the robot's baseline gains): shoulder Kp=15 Ki=0 Kd=1; elbow Kp=30 Ki=0 Kd=1 -->
<!-- pidtune simulated a 500 Hz PID loop (ctrl_dt 0.002 s): run the controller at that rate -->
<!-- all metadata, machine-readable: the pidtune-meta line -->
<!-- strategy 4: position kp Nm/rad, ki Nm/rad per control tick, kd Nm s/rad; velocity and effort loops output PWM. Simulated as HEBI's plugin computes the cascade (pidtune.sim.hebi). -->
<!-- modules, in order: shoulder elbow -->
<!-- pidtune-meta: {"version":1,"pidtune":"0.1.0","written":"2026-12-23T18:41:58+00:00","robot_file":null,"plant":"realistic","motion":"slow","ctrl_dt":0.002,"source":{"kind":"gains","path":null,"which":"-\u002dgains"},"fallback":{"J1":[15.0,0.0,1.0],"J2":[30.0,0.0,1.0]},"on_drive":{"J1":{"model":"X8-16","strategy":4,"rate":1000.0,"gear_ratio":1462.222,"voltage":24.0,"speed_constant":1360.0,"terminal_resistance":3.19,"torque_constant":0.00626,"efficiency":0.65,"loops":{"position":{"kp":0.0,"ki":0.0,"kd":0.0,"feed_forward":0.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0},"velocity":{"kp":0.03,"ki":0.0,"kd":0.0,"feed_forward":1.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0},"effort":{"kp":0.1,"ki":0.0,"kd":0.0001,"feed_forward":1.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0}}},"J2":{"model":"X8-9","strategy":4,"rate":1000.0,"gear_ratio":762.22,"voltage":24.0,"speed_constant":1360.0,"terminal_resistance":3.19,"torque_constant":0.00626,"efficiency":0.65,"loops":{"position":{"kp":0.0,"ki":0.0,"kd":0.0,"feed_forward":0.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0},"velocity":{"kp":0.03,"ki":0.0,"kd":0.0,"feed_forward":1.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0},"effort":{"kp":0.1,"ki":0.0,"kd":0.0001,"feed_forward":1.0,"min_output":-Infinity,"max_output":Infinity,"output_lowpass":1.0,"d_on_error":1.0}}}},"task":{"name":"gains given on the command line","heldout":"the multi-apple test set's first 100 apples (seed 1000)"},"gate":{"passed":true,"failed":[],"targets":100,"plants":64,"seed":2,"seeds":[2,3],"limits":{"max_crash_rate":0.0,"worst_error_ratio":1.0,"max_peak_torque":1.0,"max_saturation":0.1,"site_path":0.05,"site_goal":0.01,"site_grasp":0.01,"site_stopped_velocity":0.0,"goal_time":0.25,"joint_tolerances":[]},"tolerances":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"J1":{"trajectory":0.0573027387279253,"goal":0.01146054774558506,"grasp":0.01146054774558506,"lever_m":0.8725586439664103,"from":"site"},"J2":{"trajectory":0.09090909108266695,"goal":0.01818181821653339,"grasp":0.01818181821653339,"lever_m":0.549999998949865,"from":"site"}}},"margins":{"crash rate":0.0,"worst error / baseline's worst":0.7066691601683319,"goal met after the motion's end":0.25,"J1 peak torque / limit":0.9333146496822959,"J1 time at the torque bound":0.1,"J1 overshoot":0.0055534294251199726,"J1 path error":0.0130367532390337,"J1 error over the grasp":0.0027799656990762714,"J1 goal error, settled":0.0024465373162027362,"J2 peak torque / limit":0.9440560936927795,"J2 time at the torque bound":0.1,"J2 overshoot":0.015258448808879582,"J2 path error":0.07701095685109957,"J2 error over the grasp":0.011343496530742375,"J2 goal error, settled":0.01613988229581806},"figures":{"crash_rate":0.0,"worst_reward":-0.11938720941543579,"median_reward":-0.0676538534462452,"nominal_median_reward":-0.06558198481798172,"joints":{"J1":{"unit":"rad","peak_torque":0.058790746488069236,"saturation":0.0,"overshoot":0.0051795244216918945,"drive_saturation":0.0,"path_error":0.039560675621032715,"grasp_error":0.007976889610290527,"held_error":0.00786358118057251,"held_velocity":0.41436582803726196,"peak_torque_nm":2.234048366546631},"J2":{"unit":"rad","peak_torque":0.05594390630722046,"saturation":0.0,"overshoot":0.0015249252319335938,"drive_saturation":0.0,"path_error":0.013898134231567383,"grasp_error":0.006838321685791016,"held_error":0.002041935920715332,"held_velocity":0.46609607338905334,"peak_torque_nm":1.1188781261444092}}},"baseline_worst_reward":-0.40700531005859375},"forced":false,"report":"studies/tune-hebi-2026-12-23/seed2.xml.gate.json","constraints":{"goal_time":0.25,"stopped_velocity_tolerance":0.0,"joints":{"J1":{"trajectory":0.0573027387279253,"goal":0.01146054774558506,"grasp":0.01146054774558506,"lever_m":0.8725586439664103,"from":"site"},"J2":{"trajectory":0.09090909108266695,"goal":0.01818181821653339,"grasp":0.01818181821653339,"lever_m":0.549999998949865,"from":"site"}}},"robot":"apple_arm","joint_names":{"rail":"rail","J1":"shoulder","J2":"elbow","wrist":"wrist","gripper_roll":"gripper_roll","finger_left":"finger_left","finger_right":"finger_right"},"tuned":["J1","J2"],"torque_limits":{"rail":100.0,"J1":16.0,"J2":9.0,"wrist":4.1,"gripper_roll":4.1,"finger_left":0.52,"finger_right":0.52},"format":"hebi","modules":["shoulder","elbow"],"drive_gains":{"J1":[61.713847595946,0.001200671007,0.186120966277,2.0,16.0],"J2":[100.220383092855,0.000676745972,0.744035800725,2.0,9.0]}} -->
<group_gains>
  <control_strategy>4 4</control_strategy>
  <position>
    <kp>61.713847595946 100.220383092855</kp>
    <ki>0.001200671007 0.000676745972</ki>
    <kd>0.186120966277 0.744035800725</kd>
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
