<!--
  The apple-harvesting arm of the 2020 thesis (shared/thesis.md, section 3.1), rebuilt for MuJoCo.

  A carriage on a vertical rail (slide joint "rail") carries a two-link arm that sweeps a horizontal
  plane: shoulder J1 ("shoulder"), elbow J2 ("elbow"), a wrist hinge ("wrist"), a gripper roll
  ("gripper_roll") and two fingers ("finger_left", "finger_right"). Shoulder axis to grasp point,
  stretched: 0.45 + 0.35 + 0.20 = 1.00 m (thesis 3.1: "a length of 1 meter"); rail 1.5 m tall.

  World frame: origin on the rail axis at the floor; x lateral, y forward (towards the tree row),
  z up. Apple coordinates [x, y, z] are in this frame. The grasp point (site "grip") lies on the
  gripper's roll axis at the carriage height, so the rail coordinate equals the apple's z.

  Physics notes.
  * constraint="disable": the MJX step is ~3x faster on a CPU without the constraint solver
    (measured for this project). That also turns off joint limits and frictionloss, so:
      - joint ranges below are kept as data: pidtune reads them and flags a rollout that leaves its
        range as crashed (thesis 5.2.1: a motion that overshoots and spins round counts as a crash);
      - frictionloss below is kept as data: pidtune applies it as a smooth Coulomb force
        f = -frictionloss * tanh(qvel / v_s) through qfrc_applied (pidtune.physics.friction_force).
  * Joint damping and armature are passive and stay active without constraints.
  * Every geom has contype=conaffinity=0: no contacts are needed for a free-space motion.
  * The timestep is overwritten at load time from SimSettings.sim_dt.

  Sources of the numbers (datasheet figures rounded; reasoning where no datasheet gives it):
  [X8-16] HEBI X8-16 (shoulder J1): 16 Nm continuous torque, ~15 RPM (1.6 rad/s) max speed, ~0.5 kg.
  [X8-9]  HEBI X8-9 (elbow J2): 9 Nm continuous torque, ~30 RPM (3.1 rad/s) max speed, ~0.5 kg.
          (HEBI hardware docs, "Maximum Performance Range": an X8-9 gives 9 Nm or 30 RPM. The
          peaks are 38 and 20 Nm, hebi_description's effort limits: the realistic plant's
          series-elastic drive, drives.toml, lets the motor use them.)
  [XM430] Dynamixel XM430-W350 (wrist, gripper roll): 4.1 Nm stall at 12 V, 46 RPM, 82 g.
  [XL330] Dynamixel XL330-M288 (fingers): 0.52 Nm stall at 5 V, 18 g.
  [ARM]   Armature = rotor inertia x gear ratio^2. HEBI gives neither number; a small BLDC rotor of
          ~2e-8 kg m^2 behind the X8 gear trains (order 1500:1 to 2700:1) gives 0.04 to 0.15 kg m^2.
          Dynamixel XM430 (353:1, rotor ~1e-8 kg m^2): ~1.2e-3 kg m^2.
  [FRIC]  Coulomb friction of a high-ratio gear train with a series-elastic element: a few percent
          of peak torque (X8-16: 0.4 Nm, X8-9: 0.3 Nm, XM430: 0.05 Nm). This is what leaves a
          steady-state error under pure P control and gives the integral gain something to do.
  [DAMP]  Viscous damping: back-EMF and gear losses, ~1 % of peak torque per rad/s.
  [RAIL]  Belt-driven carriage: 100 N continuous force, 2.5 N Coulomb friction (linear guides).
-->
<mujoco model="apple_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="Euler" gravity="0 0 -9.81">
    <!-- eulerdamp="disable": joint damping integrated explicitly. The implicit version costs a second
         factorisation per step (MJX ~20 % slower, measured here); explicitly it is stable while
         damping * timestep / inertia << 1 (largest here: fingers, 0.005 * 0.002 / 1.1e-4 = 0.09). -->
    <flag constraint="disable" contact="disable" eulerdamp="disable"/>
  </option>

  <default>
    <geom contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
  </default>

  <worldbody>
    <light pos="0 -1 3" dir="0 0.3 -1"/>
    <geom name="floor" type="plane" size="2 2 0.01" rgba="0.3 0.4 0.3 1"/>
    <!-- The 1.5 m rail (thesis 3.1); visual only. -->
    <geom name="rail_post" type="box" pos="0 -0.06 0.75" size="0.03 0.03 0.75" rgba="0.4 0.4 0.4 1"/>
    <!-- The basket under the home pose. -->
    <geom name="basket" type="cylinder" pos="0.6 0.2 0.3" size="0.12 0.08" rgba="0.6 0.4 0.2 0.5"/>

    <body name="carriage">
      <!-- [RAIL] Carriage 1.5 kg with the shoulder X8-16 housing (0.5 kg) mounted on it. Range: the
           thesis' 0.3 to 1.5 m (5.1.2). Damping 20 N s/m: belt and guide losses (reasoning). -->
      <joint name="rail" type="slide" axis="0 0 1" range="0.3 1.5" damping="20" armature="0.5"
             frictionloss="2.5"/>
      <geom name="carriage_plate" type="box" size="0.06 0.04 0.03" mass="1.5"/>
      <geom name="shoulder_housing" type="cylinder" size="0.04 0.025" mass="0.5" rgba="0.8 0.2 0.2 1"/>

      <body name="upper_arm">
        <!-- J1 [X8-16]: a full turn around the rail (thesis 3.1). Armature 0.15 [ARM],
             damping 0.16 [DAMP], friction 0.4 [FRIC]. -->
        <joint name="shoulder" type="hinge" axis="0 0 1" range="-3.1416 3.1416" armature="0.15"
               damping="0.16" frictionloss="0.4"/>
        <!-- Link: aluminium tube, 0.45 m, 0.3 kg (reasoning: 25 mm tube, 2 mm wall). -->
        <geom name="upper_link" type="capsule" fromto="0 0 0 0.45 0 0" size="0.02" mass="0.3"/>
        <!-- The elbow X8-9 housing at the distal end [X8-9]. -->
        <geom name="elbow_housing" type="cylinder" pos="0.45 0 0" size="0.04 0.025" mass="0.5"
              rgba="0.8 0.2 0.2 1"/>

        <body name="forearm" pos="0.45 0 0">
          <!-- J2 [X8-9]: 180 degrees on one side, so the forearm cannot fold into the rail
               (thesis 3.1). Armature 0.04 [ARM], damping 0.09 [DAMP], friction 0.3 [FRIC]. -->
          <joint name="elbow" type="hinge" axis="0 0 1" range="0 3.1416" armature="0.04"
                 damping="0.09" frictionloss="0.3"/>
          <!-- Link: 0.35 m tube, 0.2 kg (reasoning, as the upper link). -->
          <geom name="fore_link" type="capsule" fromto="0 0 0 0.35 0 0" size="0.018" mass="0.2"/>
          <!-- Wrist servo at the distal end [XM430]. -->
          <geom name="wrist_servo" type="box" pos="0.35 0 0" size="0.017 0.014 0.024" mass="0.082"
                rgba="0.2 0.2 0.2 1"/>

          <body name="hand" pos="0.35 0 0">
            <!-- Wrist [XM430]: keeps the gripper's heading. Armature 1.2e-3 [ARM],
                 damping 0.04 [DAMP], friction 0.05 [FRIC]. -->
            <joint name="wrist" type="hinge" axis="0 0 1" range="-3.1416 3.1416" armature="0.0012"
                   damping="0.04" frictionloss="0.05"/>
            <!-- Bracket to the roll servo, 0.1 m, 0.05 kg (reasoning), and the roll servo [XM430]. -->
            <geom name="hand_bracket" type="capsule" fromto="0 0 0 0.08 0 0" size="0.012" mass="0.05"/>
            <geom name="roll_servo" type="box" pos="0.08 0 0" size="0.024 0.017 0.014" mass="0.082"
                  rgba="0.2 0.2 0.2 1"/>

            <body name="gripper" pos="0.1 0 0">
              <!-- Gripper roll about its own axis [XM430]. -->
              <joint name="gripper_roll" type="hinge" axis="1 0 0" range="-3.1416 3.1416"
                     armature="0.0012" damping="0.04" frictionloss="0.05"/>
              <!-- Gripper palm with the two finger servos [XL330 x2 = 0.036 kg] and plate (0.05 kg). -->
              <geom name="palm" type="box" pos="0.01 0 0" size="0.01 0.035 0.02" mass="0.086"/>
              <!-- The grasp point: 0.45 + 0.35 + 0.1 + 0.1 = 1.0 m from the shoulder axis. -->
              <site name="grip" pos="0.1 0 0" size="0.01" rgba="0 1 0 1"/>

              <body name="finger_left" pos="0.02 0.03 0">
                <!-- Finger [XL330]: opens outwards. Armature 1e-4 (reasoning: XL330 288:1). -->
                <joint name="finger_left" type="hinge" axis="0 0 1" range="0 0.8" armature="0.0001"
                       damping="0.005" frictionloss="0.005"/>
                <geom name="finger_left_geom" type="capsule" fromto="0 0 0 0.08 -0.02 0" size="0.006"
                      mass="0.01"/>
              </body>
              <body name="finger_right" pos="0.02 -0.03 0">
                <joint name="finger_right" type="hinge" axis="0 0 -1" range="0 0.8" armature="0.0001"
                       damping="0.005" frictionloss="0.005"/>
                <geom name="finger_right_geom" type="capsule" fromto="0 0 0 0.08 0.02 0" size="0.006"
                      mass="0.01"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Torque (force) motors; ctrlrange is the drive's continuous torque (X8: HEBI's figure; the
         others' stall torque), used as the PID's saturation: the command never asks for more. -->
    <motor name="rail" joint="rail" ctrlrange="-100 100"/>                 <!-- [RAIL] -->
    <motor name="shoulder" joint="shoulder" ctrlrange="-16 16"/>           <!-- [X8-16] -->
    <motor name="elbow" joint="elbow" ctrlrange="-9 9"/>                   <!-- [X8-9] -->
    <motor name="wrist" joint="wrist" ctrlrange="-4.1 4.1"/>               <!-- [XM430] -->
    <motor name="gripper_roll" joint="gripper_roll" ctrlrange="-4.1 4.1"/> <!-- [XM430] -->
    <motor name="finger_left" joint="finger_left" ctrlrange="-0.52 0.52"/>   <!-- [XL330] -->
    <motor name="finger_right" joint="finger_right" ctrlrange="-0.52 0.52"/> <!-- [XL330] -->
  </actuator>

  <keyframe>
    <!-- home: the grasp point over the basket at [0.6, 0.2, 0.5], gripper heading +y, fingers open.
         Shoulder/elbow/wrist from pidtune.kinematics.inverse_kinematics([0.6, 0.2, 0.5]); a test
         checks MuJoCo's FK of this keyframe against that point. -->
    <key name="home" qpos="0.5 -0.61838664 1.45945531 0.72972766 0 0.4 0.4"/>
  </keyframe>
</mujoco>
