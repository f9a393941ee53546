<?xml version="1.0" encoding="UTF-8"?>
<!-- pidtune export of PID gains: robot apple_arm, plant ideal, motion slow, task single_apple-both: the motion to apple [0.0, 0.625, 0.5] and back -->
<!-- from run runs/thesis policy -->
<!-- written 2026-12-15T05:10:04+00:00 by pidtune 0.1.0 -->
<!-- safety gate: PASSED on 100 held-out motions and 64 perturbed plants -->
<!-- fallback (revert to these, the robot's baseline gains): shoulder Kp=15 Ki=0 Kd=1; elbow Kp=30 Ki=0 Kd=1 -->
<!-- pidtune simulated a 500 Hz PID loop (ctrl_dt 0.002 s): run the controller at that rate -->
<!-- all metadata, machine-readable: the pidtune-meta line -->
<!-- modules, in order: shoulder elbow -->
<!-- pidtune-meta: {"version":1,"pidtune":"0.1.0","written":"2026-12-15T05:10:04+00:00","robot_file":null,"plant":"ideal","motion":"slow","ctrl_dt":0.002,"source":{"kind":"run","path":"runs/thesis","which":"policy"},"fallback":{"J1":[15.0,0.0,1.0],"J2":[30.0,0.0,1.0]},"task":{"name":"single_apple-both: the motion to apple [0.0, 0.625, 0.5] and back","heldout":"the multi-apple test set's first 100 apples (seed 1000)"},"gate":{"passed":true,"failed":[],"targets":100,"plants":64,"seed":0,"limits":{"max_crash_rate":0.0,"worst_error_ratio":1.0,"max_peak_torque":1.0,"max_saturation":0.1,"max_overshoot":0.01,"max_final_error":0.01},"figures":{"crash_rate":0.0,"worst_reward":-0.01042991504073143,"median_reward":-0.004269361961632967,"nominal_median_reward":-0.0041346000507473946,"joints":{"J1":{"unit":"rad","peak_torque":0.12153918296098709,"peak_torque_nm":1.9446269273757935,"saturation":0.0,"overshoot":0.0001431107521057129,"final_error":8.58306884765625e-06},"J2":{"unit":"rad","peak_torque":0.1019147899415758,"peak_torque_nm":0.9172331094741821,"saturation":0.0,"overshoot":1.9311904907226562e-05,"final_error":1.4781951904296875e-05}}},"baseline_worst_reward":-0.5308724641799927},"forced":false,"report":"docs/export/thesis_run.hebi.xml.gate.json","robot":"apple_arm","joint_names":{"rail":"rail","J1":"shoulder","J2":"elbow","wrist":"wrist","gripper_roll":"gripper_roll","finger_left":"finger_left","finger_right":"finger_right"},"tuned":["J1","J2"],"torque_limits":{"rail":100.0,"J1":16.0,"J2":9.0,"wrist":4.1,"gripper_roll":4.1,"finger_left":0.52,"finger_right":0.52},"format":"hebi","modules":["shoulder","elbow"]} -->
<group_gains>
  <control_strategy>3 3</control_strategy>
  <position>
    <kp>981.2059326171875 971.2941284179688</kp>
    <ki>0.47267991304397583 0.5215530395507812</ki>
    <kd>62.374061584472656 27.085702896118164</kd>
    <feed_forward>0.0 0.0</feed_forward>
    <dead_zone>0.0 0.0</dead_zone>
    <i_clamp>2.0 2.0</i_clamp>
    <punch>0.0 0.0</punch>
    <min_output>-16.0 -9.0</min_output>
    <max_output>16.0 9.0</max_output>
    <d_on_error>1 1</d_on_error>
  </position>
</group_gains>
