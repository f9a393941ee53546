<?xml version="1.0"?>

<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="bracket" params="name type">
  <xacro:property name="bracket_type" value="${type}"/>
  <link name="${name}">

    <!-- Light bracket -->
    <xacro:if value="${bracket_type.startswith('X5Light')}">
      <visual>
        <xacro:if value="${bracket_type.endswith('Left')}">
          <origin xyz="0 0 0" rpy="${pi/2} 0 ${pi/2}"/>
          <geometry>
            <mesh filename="file://$(find hebi_description)/meshes/PM-2132-01L.stl" scale="0.001 0.001 0.001"/>
          </geometry>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('Right')}">
          <origin xyz="0 0 0" rpy="${pi/2} 0 ${-pi/2}"/>
          <geometry>
            <mesh filename="file://$(find hebi_description)/meshes/PM-2132-01R.stl" scale="0.001 0.001 0.001"/>
          </geometry>
        </xacro:if>
        <xacro:beige_material/>
      </visual>
      <collision>
        <xacro:if value="${bracket_type.endswith('Left')}">
          <origin xyz="0 0 0" rpy="${pi/2} 0 ${pi/2}"/>
          <geometry>
            <mesh filename="file://$(find hebi_description)/meshes/PM-2132-01L.stl" scale="0.001 0.001 0.001"/>
          </geometry>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('Right')}">
          <origin xyz="0 0 0" rpy="${pi/2} 0 ${-pi/2}"/>
          <geometry>
            <mesh filename="file://$(find hebi_description)/meshes/PM-2132-01R.stl" scale="0.001 0.001 0.001"/>
          </geometry>
        </xacro:if>
      </collision>
      
      <!-- inertia is just modelled as small sphere, and could be improved. -->
      <inertial>
        <xacro:if value="${bracket_type.endswith('Left')}">
          <origin xyz="0 .0215 .02" rpy="0 0 0" />
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('Right')}">
          <origin xyz="0 -.0215 .02" rpy="0 0 0" />
        </xacro:if>
        <mass value="0.1"/>
        <inertia ixx="${0.4 * 0.1 * 0.06 * 0.06}" ixy="0.0" ixz="0.0" iyy="${0.4 * 0.1 * 0.06 * 0.06}" iyz="0.0" izz="${0.4 * 0.1 * 0.06 * 0.06}"/>
      </inertial>
    </xacro:if>

    <xacro:if value="${bracket_type.startswith('R8Light')}">
      <visual>
        <xacro:if value="${bracket_type.endswith('Left')}">
          <origin xyz="0 0 0" rpy="0 0 ${pi}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('Right')}">
          <origin xyz="0 0 0" rpy="0 0 0"/>
        </xacro:if>
        <geometry>
          <mesh filename="file://$(find hebi_description)/meshes/A-2220-01.stl" scale="0.001 0.001 0.001"/>
        </geometry>
        <xacro:black_material/>
      </visual>
      <collision>
        <xacro:if value="${bracket_type.endswith('Left')}">
          <origin xyz="0 0 0" rpy="${pi/2} 0 ${pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('Right')}">
          <origin xyz="0 0 0" rpy="${pi/2} 0 ${-pi/2}"/>
        </xacro:if>
        <geometry>
          <mesh filename="file://$(find hebi_description)/meshes/A-2220-01.stl" scale="0.001 0.001 0.001"/>
        </geometry>
      </collision>
      
      <!-- inertia is just modelled as small sphere, and could be improved. -->
      <inertial>
        <xacro:if value="${bracket_type.endswith('Left')}">
          <origin xyz="0 .0215 .02" rpy="0 0 0" />
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('Right')}">
          <origin xyz="0 -.0215 .02" rpy="0 0 0" />
        </xacro:if>
        <mass value="0.1"/>
        <inertia ixx="${0.4 * 0.1 * 0.06 * 0.06}" ixy="0.0" ixz="0.0" iyy="${0.4 * 0.1 * 0.06 * 0.06}" iyz="0.0" izz="${0.4 * 0.1 * 0.06 * 0.06}"/>
      </inertial>
    </xacro:if>

    <!-- Heavy bracket -->
    <xacro:if value="${bracket_type.startswith('X5Heavy')}">
      <visual>
        <xacro:if value="${bracket_type.endswith('RightOutside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('RightInside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${-pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftOutside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${-pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftInside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${pi/2}"/>
        </xacro:if>
        <geometry>
          <mesh filename="file://$(find hebi_description)/meshes/PM-2149-01.stl" scale="0.001 0.001 0.001"/>
        </geometry>
        <xacro:black_material/>
      </visual>
      <visual>
        <xacro:if value="${bracket_type.endswith('RightOutside')}">
          <origin xyz="0 -.03 .04" rpy="${pi/2} 0 0"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('RightInside')}">
          <origin xyz="0 .03 .04" rpy="${pi/2} 0 0"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftOutside')}">
          <origin xyz="0 .03 .04" rpy="${pi/2} 0 ${pi}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftInside')}">
          <origin xyz="0 -.03 .04" rpy="${pi/2} 0 ${pi}"/>
        </xacro:if>
        <geometry>
          <xacro:if value="${bracket_type.startswith('X5HeavyRight') or bracket_type.startswith('R5HeavyRight')}">
            <mesh filename="file://$(find hebi_description)/meshes/PM-2150-01R.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
          <xacro:if value="${bracket_type.startswith('X5HeavyLeft') or bracket_type.startswith('R5HeavyLeft')}">
            <mesh filename="file://$(find hebi_description)/meshes/PM-2150-01L.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
        </geometry>
        <xacro:black_material/>
      </visual>

      <collision>
        <xacro:if value="${bracket_type.endswith('RightOutside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('RightInside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${-pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftOutside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${-pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftInside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${pi/2}"/>
        </xacro:if>
        <geometry>
          <mesh filename="file://$(find hebi_description)/meshes/PM-2149-01.stl" scale="0.001 0.001 0.001"/>
        </geometry>
      </collision>
      <collision>
        <xacro:if value="${bracket_type.endswith('RightOutside')}">
          <origin xyz="0 -.03 .04" rpy="${pi/2} 0 0"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('RightInside')}">
          <origin xyz="0 .03 .04" rpy="${pi/2} 0 0"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftOutside')}">
          <origin xyz="0 .03 .04" rpy="${pi/2} 0 ${pi}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftInside')}">
          <origin xyz="0 -.03 .04" rpy="${pi/2} 0 ${pi}"/>
        </xacro:if>
        <geometry>
          <xacro:if value="${bracket_type.startswith('X5HeavyRight') or bracket_type.startswith('R5HeavyRight')}">
            <mesh filename="file://$(find hebi_description)/meshes/PM-2150-01R.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
          <xacro:if value="${bracket_type.startswith('X5HeavyLeft') or bracket_type.startswith('R5HeavyLeft')}">
            <mesh filename="file://$(find hebi_description)/meshes/PM-2150-01L.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
        </geometry>
      </collision>

      
      <!-- inertia is just modelled as small sphere, and could be improved. -->
      <inertial>
        <xacro:if value="${bracket_type.endswith('RightOutside')}">
          <origin xyz="0 ${0.5 * -.0375} .0275" rpy="0 0 0" />
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('RightInside')}">
          <origin xyz="0 ${0.5 * .0225} .0275" rpy="0 0 0" />
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftOutside')}">
          <origin xyz="0 ${0.5 * .0375} .0275" rpy="0 0 0" />
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftInside')}">
          <origin xyz="0 ${0.5 * -.0225} .0275" rpy="0 0 0" />
        </xacro:if>
        <mass value="0.215"/>
        <inertia ixx="${0.4 * 0.215 * 0.06 * 0.06}" ixy="0.0" ixz="0.0" iyy="${0.4 * 0.215 * 0.06 * 0.06}" iyz="0.0" izz="${0.4 * 0.215 * 0.06 * 0.06}"/>
      </inertial>
    </xacro:if>

    <xacro:if value="${bracket_type.startswith('R8Heavy')}">
      <visual>
        <xacro:if value="${bracket_type.endswith('RightOutside')}">
          <origin xyz="0 0 0" rpy="0 0 0"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('RightInside')}">
          <origin xyz="0 0 0" rpy="0 0 ${pi}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftOutside')}">
          <origin xyz="0 0 0" rpy="0 0 ${pi}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftInside')}">
          <origin xyz="0 0 0" rpy="0 0 0"/>
        </xacro:if>
        <geometry>
          <xacro:if value="${bracket_type.endswith('Outside')}">
            <mesh filename="file://$(find hebi_description)/meshes/A-2221-01-Outside.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
          <xacro:if value="${bracket_type.endswith('Inside')}">
            <mesh filename="file://$(find hebi_description)/meshes/A-2221-01-Inside.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
        </geometry>
        <xacro:black_material/>
      </visual>
      <collision>
        <xacro:if value="${bracket_type.endswith('RightOutside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('RightInside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${-pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftOutside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${-pi/2}"/>
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftInside')}">
          <origin xyz="0 0 0.005" rpy="${pi/2} 0 ${pi/2}"/>
        </xacro:if>
        <geometry>
          <xacro:if value="${bracket_type.endswith('Outside')}">
            <mesh filename="file://$(find hebi_description)/meshes/A-2221-01-Outside.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
          <xacro:if value="${bracket_type.endswith('Inside')}">
            <mesh filename="file://$(find hebi_description)/meshes/A-2221-01-Inside.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
        </geometry>
      </collision>

      
      <!-- inertia is just modelled as small sphere, and could be improved. -->
      <inertial>
        <xacro:if value="${bracket_type.endswith('RightOutside')}">
          <origin xyz="0 ${0.5 * -.0375} .0275" rpy="0 0 0" />
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('RightInside')}">
          <origin xyz="0 ${0.5 * .0225} .0275" rpy="0 0 0" />
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftOutside')}">
          <origin xyz="0 ${0.5 * .0375} .0275" rpy="0 0 0" />
        </xacro:if>
        <xacro:if value="${bracket_type.endswith('LeftInside')}">
          <origin xyz="0 ${0.5 * -.0225} .0275" rpy="0 0 0" />
        </xacro:if>
        <mass value="0.215"/>
        <inertia ixx="${0.4 * 0.215 * 0.06 * 0.06}" ixy="0.0" ixz="0.0" iyy="${0.4 * 0.215 * 0.06 * 0.06}" iyz="0.0" izz="${0.4 * 0.215 * 0.06 * 0.06}"/>
      </inertial>
    </xacro:if>
  </link>
  <gazebo reference="${name}">
    <xacro:if value="${bracket_type.startswith('X5Light')}">
      <xacro:gazebo_beige_material/>
    </xacro:if>
    <xacro:if value="${bracket_type.startswith('X5Heavy') or bracket_type.startswith('R8')}">
      <xacro:gazebo_black_material/>
    </xacro:if>
  </gazebo>
  </xacro:macro>
</robot>
