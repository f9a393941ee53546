<!-- A 3-joint test arm written as published models are: primitive geoms, gravity, and position
     actuators (their own servo) rather than motors. Used only by the tests. -->
<mujoco model="three_link">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="Euler">
    <flag contact="disable" constraint="disable"/>
  </option>
  <default>
    <joint damping="0.5" armature="0.01" frictionloss="0.05"/>
    <geom type="capsule" size="0.03" density="1000"/>
  </default>
  <worldbody>
    <body name="base">
      <joint name="yaw" type="hinge" axis="0 0 1" range="-3 3" actuatorfrcrange="-8 8"/>
      <geom fromto="0 0 0 0 0 0.1"/>
      <body name="upper" pos="0 0 0.1">
        <joint name="pitch" type="hinge" axis="0 1 0" range="-2 2"/>
        <geom fromto="0 0 0 0.3 0 0"/>
        <body name="lower" pos="0.3 0 0">
          <joint name="elbow" type="hinge" axis="0 1 0" range="-2.5 2.5"/>
          <geom fromto="0 0 0 0.25 0 0"/>
          <site name="tool" pos="0.25 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="yaw" joint="yaw" kp="40"/>
    <position name="pitch" joint="pitch" kp="60" forcerange="-12 12"/>
    <velocity name="elbow" joint="elbow" kv="2" forcerange="-6 6"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0.3 -0.6"/>
  </keyframe>
</mujoco>
