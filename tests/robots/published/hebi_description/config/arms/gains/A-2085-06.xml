<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<group_gains>
  <control_strategy>4 4 4 4 4 4</control_strategy>
  <position>
    <kp>50 75 30 10 5 5</kp>
    <ki>0 0 0 0 0 0</ki>
    <kd>0 0 0 0 0 0</kd>
    <feed_forward>0 0 0 0 0 0</feed_forward>
    <dead_zone>0 0 0 0 0 0</dead_zone>
    <i_clamp>1 1 1 1 1 1</i_clamp>
    <punch>0 0 0 0 0 0</punch>
    <min_target>-inf -inf -inf -inf -inf -inf</min_target>
    <max_target>inf inf inf inf inf inf</max_target>
    <target_lowpass>1 1 1 1 1 1</target_lowpass>
    <min_output>-25 -40 -25 -5 -5 -5</min_output>
    <max_output>25 40 25 5 5 5</max_output>
    <output_lowpass>1 1 1 1 1 1</output_lowpass>
    <d_on_error>1 1 1 1 1 1</d_on_error>
  </position>
  <velocity>
    <kp>0.03 0.03 0.03 0.05 0.05 0.05</kp>
    <ki>0 0 0 0 0 0</ki>
    <kd>0 0 0 0 0 0</kd>
    <feed_forward>1 1 1 1 1 1</feed_forward>
    <dead_zone>0 0 0 0 0 0</dead_zone>
    <i_clamp>0.25 0.25 0.25 0.25 0.25 0.25</i_clamp>
    <punch>0 0 0 0 0 0</punch>
    <min_target>-3.4 -1.8 -3.4 -9.6 -9.6 -9.6</min_target>
    <max_target>3.4 1.8 3.4 9.6 9.6 9.6</max_target>
    <target_lowpass>1 1 1 1 1 1</target_lowpass>
    <min_output>-1 -1 -1 -1 -1 -1</min_output>
    <max_output>1 1 1 1 1 1</max_output>
    <output_lowpass>0.75 0.75 0.75 0.75 0.75 0.75</output_lowpass>
    <d_on_error>1 1 1 1 1 1</d_on_error>
  </velocity>
  <effort>
    <kp>0.1 0.1 0.1 0.25 0.25 0.25</kp>
    <ki>0 0 0 0 0 0</ki>
    <kd>0.0001 0.0001 0.0001 0.001 0.001 0.001</kd>
    <feed_forward>1 1 1 1 1 1</feed_forward>
    <dead_zone>0.1 0.1 0.1 0.05 0.05 0.05</dead_zone>
    <i_clamp>0.25 0.25 0.25 0.25 0.25 0.25</i_clamp>
    <punch>0 0 0 0 0 0</punch>
    <min_target>-25 -40 -25 -5 -5 -5</min_target>
    <max_target>25 40 25 5 5 5</max_target>
    <target_lowpass>1 1 1 1 1 1</target_lowpass>
    <min_output>-1 -1 -1 -1 -1 -1</min_output>
    <max_output>1 1 1 1 1 1</max_output>
    <output_lowpass>0.9 0.9 0.9 0.9 0.9 0.9</output_lowpass>
    <d_on_error>0 0 0 0 0 0</d_on_error>
  </effort>
</group_gains>
