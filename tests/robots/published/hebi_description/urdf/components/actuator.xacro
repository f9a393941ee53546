<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- NOTE: joint must match the name of the module -->
  <xacro:macro name="actuator" params="name child:='' type limits:=${[]}">
   
    <xacro:property name="model_name" value="${type}"/>

    <!-- Continuous joints (no position limits) -->
    <xacro:if value="${limits == []}">
      <xacro:property name="urdf_joint_type" value="continuous"/>
    </xacro:if>
    <!-- Revolute joints (position limits) -->
    <xacro:unless value="${limits == []}">
      <xacro:property name="urdf_joint_type" value="revolute"/>
    </xacro:unless>

    <!-- Set properties for model of actuator -->
    <xacro:if value="${model_name == 'X5_1'}">
      <xacro:property name="actuator_mass" value="0.315"/>
      <xacro:property name="effort_limit" value="2.5"/>
      <xacro:property name="velocity_limit" value="9.425"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X5_4'}">
      <xacro:property name="actuator_mass" value="0.335"/>
      <xacro:property name="effort_limit" value="7.0"/>
      <xacro:property name="velocity_limit" value="3.351"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X5_9'}">
      <xacro:property name="actuator_mass" value="0.360"/>
      <xacro:property name="effort_limit" value="13.0"/>
      <xacro:property name="velocity_limit" value="1.466"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X8_3'}">
      <xacro:property name="actuator_mass" value="0.460"/>
      <xacro:property name="effort_limit" value="7"/>
      <xacro:property name="velocity_limit" value="8.796"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X8_9'}">
      <xacro:property name="actuator_mass" value="0.480"/>
      <xacro:property name="effort_limit" value="20"/>
      <xacro:property name="velocity_limit" value="3.142"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X8_16'}">
      <xacro:property name="actuator_mass" value="0.500"/>
      <xacro:property name="effort_limit" value="38"/>
      <xacro:property name="velocity_limit" value="1.571"/>
    </xacro:if>
    <xacro:if value="${model_name == 'R8_3'}">
      <xacro:property name="actuator_mass" value="0.670"/>
      <xacro:property name="effort_limit" value="7"/>
      <xacro:property name="velocity_limit" value="8.796"/>
    </xacro:if>
    <xacro:if value="${model_name == 'R8_9'}">
      <xacro:property name="actuator_mass" value="0.685"/>
      <xacro:property name="effort_limit" value="20"/>
      <xacro:property name="velocity_limit" value="3.142"/>
    </xacro:if>
    <xacro:if value="${model_name == 'R8_16'}">
      <xacro:property name="actuator_mass" value="0.715"/>
      <xacro:property name="effort_limit" value="38"/>
      <xacro:property name="velocity_limit" value="1.571"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T5_1'}">
      <xacro:property name="actuator_mass" value="0.450"/>
      <xacro:property name="effort_limit" value="2.5"/>
      <xacro:property name="velocity_limit" value="9.425"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T5_4'}">
      <xacro:property name="actuator_mass" value="0.450"/>
      <xacro:property name="effort_limit" value="7.0"/>
      <xacro:property name="velocity_limit" value="3.351"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T5_9'}">
      <xacro:property name="actuator_mass" value="0.450"/>
      <xacro:property name="effort_limit" value="13.0"/>
      <xacro:property name="velocity_limit" value="1.466"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T8_3'}">
      <xacro:property name="actuator_mass" value="0.575"/>
      <xacro:property name="effort_limit" value="8.0"/>
      <xacro:property name="velocity_limit" value="11.520"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T8_9'}">
      <xacro:property name="actuator_mass" value="0.575"/>
      <xacro:property name="effort_limit" value="23.0"/>
      <xacro:property name="velocity_limit" value="4.084"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T8_16'}">
      <xacro:property name="actuator_mass" value="0.575"/>
      <xacro:property name="effort_limit" value="44.0"/>
      <xacro:property name="velocity_limit" value="2.094"/>
    </xacro:if>

    <!-- Note: the frction/damping probably need to be tuned more for accurate simulation -->
    <xacro:if value="${model_name.startswith('X5')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/X5.stl"/>
      <xacro:property name="damping" value="0.1"/>
      <xacro:property name="friction" value="0.1"/>
    </xacro:if>
    <xacro:if value="${model_name.startswith('X8')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/X8.stl"/>
      <xacro:property name="damping" value="0.5"/>
      <xacro:property name="friction" value="0.5"/>
    </xacro:if>
    <xacro:if value="${model_name.startswith('R8')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/R8.stl"/>
      <xacro:property name="damping" value="0.5"/>
      <xacro:property name="friction" value="0.5"/>
    </xacro:if>
    <xacro:if value="${model_name.startswith('T5')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/T5.stl"/>
      <xacro:property name="damping" value="0.1"/>
      <xacro:property name="friction" value="0.1"/>
    </xacro:if>
    <xacro:if value="${model_name.startswith('T8')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/T8.stl"/>
      <xacro:property name="damping" value="0.5"/>
      <xacro:property name="friction" value="0.5"/>
    </xacro:if>

    <link name="${name}/body">
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0" />
        <geometry>
          <mesh filename="${mesh_filename}" scale="0.001 0.001 0.001"/>
        </geometry>
        <xacro:if value="${model_name.startswith('X')}">
          <xacro:red_material/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('T')}">
          <xacro:tangerine_material/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('R')}">
          <xacro:black_material/>
        </xacro:if>
      </visual>
      <collision>
        <origin xyz="0 0 0" rpy="0 0 0" />
        <geometry>
          <mesh filename="${mesh_filename}" scale="0.001 0.001 0.001"/>
        </geometry>
      </collision>
      <inertial>
        <mass value="${actuator_mass}"/>
        <xacro:if value="${model_name.startswith('X5')}">
          <origin xyz="-0.0142 -0.0031 0.0165" rpy="0 0 0" />
          <inertia ixx="0.00015"  ixy="0.0000341"  ixz="0.0000118"
                   iyy="0.000255" iyz="0.00000229"
                   izz="0.000350" />
        </xacro:if>
        <xacro:if value="${model_name.startswith('X8')}">
          <origin xyz="-0.0145 -0.0031 0.0242" rpy="0 0 0" />
          <inertia ixx="0.000246" ixy="0.0000444" ixz="0.0000266"
                   iyy="0.000380" iyz="0.00000422"
                   izz="0.000463"/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('R8')}">
          <origin xyz="-0.02396 -0.00161 0.02557" rpy="0 0 0" />
          <inertia ixx="0.000488" ixy="0.00001297" ixz="0.0000578"
                   iyy="0.001009" iyz="0.00000494"
                   izz="0.001186" />
        </xacro:if>
        <xacro:if value="${model_name.startswith('T5')}">
          <origin xyz="-0.0240 -0.00161 0.0165" rpy="0 0 0" />
          <inertia ixx="0.00015"  ixy="0.0000341"  ixz="0.0000118"
                   iyy="0.000255" iyz="0.00000229"
                   izz="0.000350" />
        </xacro:if>
        <xacro:if value="${model_name.startswith('T8')}">
          <origin xyz="-0.0240 -0.00161 0.0256" rpy="0 0 0" />
          <inertia ixx="0.000246" ixy="0.0000444" ixz="0.0000266"
                   iyy="0.000380" iyz="0.00000422"
                   izz="0.000463"/>
        </xacro:if>
      </inertial>
    </link>
    <gazebo reference="${name}/body">
      <xacro:if value="${model_name.startswith('X')}">
        <xacro:gazebo_red_material/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('T')}">
          <xacro:gazebo_tangerine_material/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('R')}">
          <xacro:gazebo_black_material/>
        </xacro:if>
    </gazebo>

    <joint name="${name}" type="${urdf_joint_type}">
      <parent link="${name}/body"/>
      <child link="${child}"/>
      <xacro:if value="${model_name.startswith('X5')}">
        <origin xyz="0 0 0.031" rpy="0 0 0"/>
      </xacro:if>
      <xacro:if value="${model_name.startswith('X8')}">
        <origin xyz="0 0 0.045" rpy="0 0 0"/>
      </xacro:if>
      <xacro:if value="${model_name.startswith('R8')}">
        <origin xyz="0 0 0.051" rpy="0 0 0"/>
      </xacro:if>
      <xacro:if value="${model_name.startswith('T5')}">
        <origin xyz="0 0 0.034" rpy="0 0 0"/>
      </xacro:if>
      <xacro:if value="${model_name.startswith('T8')}">
        <origin xyz="0 0 0.0475" rpy="0 0 0"/>
      </xacro:if>
      <axis xyz="0 0 1"/>

      <!-- Continuous joints (no position limits) -->
      <xacro:if value="${limits == []}">
        <limit effort="${effort_limit}" velocity="${velocity_limit}"/>
      </xacro:if>
      <!-- Revolute joints (position limits) -->
      <xacro:unless value="${limits == []}">
        <limit effort="${effort_limit}" velocity="${velocity_limit}" lower="${limits[0]}" upper="${limits[1]}"/>
      </xacro:unless>
      
      <dynamics damping="${damping}" friction="${friction}"/>
    </joint>
  </xacro:macro>

  <!-- This macro is used when an actuator is "flipped" so parent feeds into input-->
  <xacro:macro name="reverse_actuator" params="name parent:='' child:='' type limits:=${[]}">
   
    <xacro:property name="model_name" value="${type}"/>

    <!-- Continuous joints (no position limits) -->
    <xacro:if value="${limits == []}">
      <xacro:property name="urdf_joint_type" value="continuous"/>
    </xacro:if>
    <!-- Revolute joints (position limits) -->
    <xacro:unless value="${limits == []}">
      <xacro:property name="urdf_joint_type" value="revolute"/>
    </xacro:unless>

    <!-- Set properties for model of actuator -->
    <xacro:if value="${model_name == 'X5_1'}">
      <xacro:property name="actuator_mass" value="0.315"/>
      <xacro:property name="effort_limit" value="2.5"/>
      <xacro:property name="velocity_limit" value="9.425"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X5_4'}">
      <xacro:property name="actuator_mass" value="0.335"/>
      <xacro:property name="effort_limit" value="7.0"/>
      <xacro:property name="velocity_limit" value="3.351"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X5_9'}">
      <xacro:property name="actuator_mass" value="0.360"/>
      <xacro:property name="effort_limit" value="13.0"/>
      <xacro:property name="velocity_limit" value="1.466"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X8_3'}">
      <xacro:property name="actuator_mass" value="0.460"/>
      <xacro:property name="effort_limit" value="7"/>
      <xacro:property name="velocity_limit" value="8.796"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X8_9'}">
      <xacro:property name="actuator_mass" value="0.480"/>
      <xacro:property name="effort_limit" value="20"/>
      <xacro:property name="velocity_limit" value="3.142"/>
    </xacro:if>
    <xacro:if value="${model_name == 'X8_16'}">
      <xacro:property name="actuator_mass" value="0.500"/>
      <xacro:property name="effort_limit" value="38"/>
      <xacro:property name="velocity_limit" value="1.571"/>
    </xacro:if>
    <xacro:if value="${model_name == 'R8_3'}">
      <xacro:property name="actuator_mass" value="0.670"/>
      <xacro:property name="effort_limit" value="7"/>
      <xacro:property name="velocity_limit" value="8.796"/>
    </xacro:if>
    <xacro:if value="${model_name == 'R8_9'}">
      <xacro:property name="actuator_mass" value="0.685"/>
      <xacro:property name="effort_limit" value="20"/>
      <xacro:property name="velocity_limit" value="3.142"/>
    </xacro:if>
    <xacro:if value="${model_name == 'R8_16'}">
      <xacro:property name="actuator_mass" value="0.715"/>
      <xacro:property name="effort_limit" value="38"/>
      <xacro:property name="velocity_limit" value="1.571"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T5_1'}">
      <xacro:property name="actuator_mass" value="0.450"/>
      <xacro:property name="effort_limit" value="2.5"/>
      <xacro:property name="velocity_limit" value="9.425"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T5_4'}">
      <xacro:property name="actuator_mass" value="0.450"/>
      <xacro:property name="effort_limit" value="7.0"/>
      <xacro:property name="velocity_limit" value="3.351"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T5_9'}">
      <xacro:property name="actuator_mass" value="0.450"/>
      <xacro:property name="effort_limit" value="13.0"/>
      <xacro:property name="velocity_limit" value="1.466"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T8_3'}">
      <xacro:property name="actuator_mass" value="0.575"/>
      <xacro:property name="effort_limit" value="8.0"/>
      <xacro:property name="velocity_limit" value="11.520"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T8_9'}">
      <xacro:property name="actuator_mass" value="0.575"/>
      <xacro:property name="effort_limit" value="23.0"/>
      <xacro:property name="velocity_limit" value="4.084"/>
    </xacro:if>
    <xacro:if value="${model_name == 'T8_16'}">
      <xacro:property name="actuator_mass" value="0.575"/>
      <xacro:property name="effort_limit" value="44.0"/>
      <xacro:property name="velocity_limit" value="2.094"/>
    </xacro:if>

    <!-- Note: the frction/damping probably need to be tuned more for accurate simulation -->
    <xacro:if value="${model_name.startswith('X5')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/X5.stl"/>
      <xacro:property name="damping" value="0.1"/>
      <xacro:property name="friction" value="0.1"/>
    </xacro:if>
    <xacro:if value="${model_name.startswith('X8')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/X8.stl"/>
      <xacro:property name="damping" value="0.5"/>
      <xacro:property name="friction" value="0.5"/>
    </xacro:if>
    <xacro:if value="${model_name.startswith('R8')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/R8.stl"/>
      <xacro:property name="damping" value="0.5"/>
      <xacro:property name="friction" value="0.5"/>
    </xacro:if>
    <xacro:if value="${model_name.startswith('T5')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/T5.stl"/>
      <xacro:property name="damping" value="0.1"/>
      <xacro:property name="friction" value="0.1"/>
    </xacro:if>
    <xacro:if value="${model_name.startswith('T8')}">
      <xacro:property name="mesh_filename" value="file://$(find hebi_description)/meshes/T8.stl"/>
      <xacro:property name="damping" value="0.5"/>
      <xacro:property name="friction" value="0.5"/>
    </xacro:if>

    <link name="${name}/body">
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0" />
        <geometry>
          <mesh filename="${mesh_filename}" scale="0.001 0.001 0.001"/>
        </geometry>
        <xacro:if value="${model_name.startswith('X')}">
          <xacro:red_material/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('T')}">
          <xacro:tangerine_material/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('R')}">
          <xacro:black_material/>
        </xacro:if>
      </visual>
      <collision>
        <origin xyz="0 0 0" rpy="0 0 0" />
        <geometry>
          <mesh filename="${mesh_filename}" scale="0.001 0.001 0.001"/>
        </geometry>
      </collision>
      <inertial>
        <mass value="${actuator_mass}"/>
        <xacro:if value="${model_name.startswith('X5')}">
          <origin xyz="-0.0142 -0.0031 0.0165" rpy="0 0 0" />
          <inertia ixx="0.00015"  ixy="0.0000341"  ixz="0.0000118"
                   iyy="0.000255" iyz="0.00000229"
                   izz="0.000350" />
        </xacro:if>
        <xacro:if value="${model_name.startswith('X8')}">
          <origin xyz="-0.0145 -0.0031 0.0242" rpy="0 0 0" />
          <inertia ixx="0.000246" ixy="0.0000444" ixz="0.0000266"
                   iyy="0.000380" iyz="0.00000422"
                   izz="0.000463"/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('R8')}">
          <origin xyz="-0.02396 -0.00161 0.02557" rpy="0 0 0" />
          <inertia ixx="0.000488" ixy="0.00001297" ixz="0.0000578"
                   iyy="0.001009" iyz="0.00000494"
                   izz="0.001186" />
        </xacro:if>
        <xacro:if value="${model_name.startswith('T5')}">
          <origin xyz="-0.0240 -0.00161 0.0165" rpy="0 0 0" />
          <inertia ixx="0.00015"  ixy="0.0000341"  ixz="0.0000118"
                   iyy="0.000255" iyz="0.00000229"
                   izz="0.000350" />
        </xacro:if>
        <xacro:if value="${model_name.startswith('T8')}">
          <origin xyz="-0.0240 -0.00161 0.0256" rpy="0 0 0" />
          <inertia ixx="0.000246" ixy="0.0000444" ixz="0.0000266"
                   iyy="0.000380" iyz="0.00000422"
                   izz="0.000463"/>
        </xacro:if>
      </inertial>
    </link>
    <gazebo reference="${name}/body">
      <xacro:if value="${model_name.startswith('X')}">
        <xacro:gazebo_red_material/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('T')}">
          <xacro:gazebo_tangerine_material/>
        </xacro:if>
        <xacro:if value="${model_name.startswith('R')}">
        <xacro:gazebo_black_material/>
      </xacro:if>
    </gazebo>

    <joint name="${name}" type="${urdf_joint_type}">
      <parent link="${parent}"/>
      <child link="${name}/body"/>
      <xacro:if value="${model_name.startswith('X5')}">
        <origin xyz="0 0 0.031" rpy="0 ${pi} 0"/>
      </xacro:if>
      <xacro:if value="${model_name.startswith('X8')}">
        <origin xyz="0 0 0.045" rpy="0 ${pi} 0"/>
      </xacro:if>
      <xacro:if value="${model_name.startswith('R8')}">
        <origin xyz="0 0 0.051" rpy="0 ${pi} 0"/>
      </xacro:if>
      <xacro:if value="${model_name.startswith('T5')}">
        <origin xyz="0 0 0.034" rpy="0 ${pi} 0"/>
      </xacro:if>
      <xacro:if value="${model_name.startswith('T8')}">
        <origin xyz="0 0 0.0475" rpy="0 ${pi} 0"/>
      </xacro:if>
      <axis xyz="0 0 -1"/>

      <!-- Continuous joints (no position limits) -->
      <xacro:if value="${limits == []}">
        <limit effort="${effort_limit}" velocity="${velocity_limit}"/>
      </xacro:if>
      <!-- Revolute joints (position limits) -->
      <xacro:unless value="${limits == []}">
        <limit effort="${effort_limit}" velocity="${velocity_limit}" lower="${limits[0]}" upper="${limits[1]}"/>
      </xacro:unless>
      
      <dynamics damping="${damping}" friction="${friction}"/>
    </joint>
    <joint name="${name}_fixed" type="fixed">
      <parent link="${name}/body"/>
      <child link="${child}"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>
  </xacro:macro>
</robot>
