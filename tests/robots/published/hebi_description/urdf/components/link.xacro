<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- NOTE: joint must match the name of the module -->
  <xacro:macro name="link" params="name child type:=X5 input:=RightAngle output:=RightAngle extension twist">
    <xacro:property name="mass" value="${0.4 * (extension + 0.03) + 0.26}"/>
    <xacro:property name="edge_to_center" value="${.02}"/>
    <link name="${name}">
      <!-- Input Cap -->
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0" />
        <geometry>
          <xacro:if value="${input == 'RightAngle'}">
            <mesh filename="file://$(find hebi_description)/meshes/A-2038-02.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
          <xacro:if value="${input == 'Inline'}">
            <mesh filename="file://$(find hebi_description)/meshes/A-2225-01.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
        </geometry>
        <xacro:black_material/>
      </visual>
      <collision>
        <origin xyz="0 0 0" rpy="0 0 0" />
        <geometry>
          <xacro:if value="${input == 'RightAngle'}">
            <mesh filename="file://$(find hebi_description)/meshes/A-2038-02.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
          <xacro:if value="${input == 'Inline'}">
            <mesh filename="file://$(find hebi_description)/meshes/A-2225-01.stl" scale="0.001 0.001 0.001"/>
          </xacro:if>
        </geometry>
      </collision>

      <!-- Link Pipe -->
      <visual>
        <xacro:if value="${input == 'RightAngle'}">
          <origin xyz="${extension/2} 0 ${edge_to_center}" rpy="0 1.57075 0" />
        </xacro:if>
        <xacro:if value="${input == 'Inline'}">
          <origin xyz="0 0 ${extension/2}" rpy="0 0 0" />
        </xacro:if>
        <geometry>
          <cylinder length="${extension-.0254}" radius=".016" />
        </geometry>
        <xacro:black_material/>
      </visual>
      <collision>
        <xacro:if value="${input == 'RightAngle'}">
          <origin xyz="${extension/2} 0 ${edge_to_center}" rpy="0 1.57075 0" />
        </xacro:if>
        <xacro:if value="${input == 'Inline'}">
          <origin xyz="0 0 ${extension/2}" rpy="0 0 0" />
        </xacro:if>
        <geometry>
          <cylinder length="${extension-.0254}" radius=".016" />
        </geometry>
      </collision>

      <!-- Output Cap -->
      <xacro:if value="${output != 'None'}">
        <visual>
          <xacro:if value="${input == 'RightAngle' and output == 'RightAngle'}">
            <origin xyz="${extension} ${sin(-twist) * edge_to_center} ${edge_to_center * (1 + cos(-twist))}" rpy="${twist} 0 0"/>
          </xacro:if>
          <xacro:if value="${input == 'RightAngle' and output == 'Inline'}">
            <origin xyz="${extension} 0 ${edge_to_center}" rpy="${pi/2} ${twist} ${pi/2}"/>
          </xacro:if>
          <xacro:if value="${input == 'Inline' and output =='RightAngle'}">
            <origin xyz="${edge_to_center * sin(twist-pi/2)} ${edge_to_center * -cos(twist-pi/2)} ${extension}" rpy="${pi/2} ${-pi/2} ${twist-pi/2}"/>
          </xacro:if>
          <xacro:if value="${input == 'Inline' and output =='Inline'}">
            <origin xyz="${0} ${0} ${extension}" rpy="${0} ${0} ${twist+pi/2}"/>
          </xacro:if>
          <geometry>
            <xacro:if value="${output == 'RightAngle'}">
              <mesh filename="file://$(find hebi_description)/meshes/A-2039-02.stl" scale="0.001 0.001 0.001"/>
            </xacro:if>
            <xacro:if value="${output == 'Inline'}">
              <mesh filename="file://$(find hebi_description)/meshes/A-2226-01.stl" scale="0.001 0.001 0.001"/>
            </xacro:if>
          </geometry>
          <xacro:black_material/>
        </visual>
        <collision>
          <xacro:if value="${input == 'RightAngle' and output == 'RightAngle'}">
            <origin xyz="${extension} ${sin(-twist) * edge_to_center} ${edge_to_center * (1 + cos(-twist))}" rpy="${twist} 0 0"/>
          </xacro:if>
          <xacro:if value="${input == 'RightAngle' and output == 'Inline'}">
            <origin xyz="${extension} 0 ${edge_to_center}" rpy="${pi/2} ${twist} ${pi/2}"/>
          </xacro:if>
          <xacro:if value="${input == 'Inline' and output =='RightAngle'}">
            <origin xyz="${edge_to_center * sin(twist-pi/2)} ${edge_to_center * -cos(twist-pi/2)} ${extension}" rpy="${pi/2} ${-pi/2} ${twist-pi/2}"/>
          </xacro:if>
          <xacro:if value="${input == 'Inline' and output =='Inline'}">
            <origin xyz="${0} ${0} ${extension}" rpy="${0} ${0} ${twist+pi/2}"/>
          </xacro:if>
          <geometry>
            <xacro:if value="${input == 'RightAngle'}">
              <mesh filename="file://$(find hebi_description)/meshes/A-2039-02.stl" scale="0.001 0.001 0.001"/>
            </xacro:if>
            <xacro:if value="${input == 'Inline'}">
              <mesh filename="file://$(find hebi_description)/meshes/A-2226-01.stl" scale="0.001 0.001 0.001"/>
            </xacro:if>
          </geometry>
        </collision>
      </xacro:if>

      <!-- Approximate inertia as thin rod about x axis -->
      <inertial>
        <origin xyz="${extension/2} 0 ${edge_to_center}" rpy="0 0 0" />
        <mass value="${mass}"/>
        <inertia  ixx="${mass * edge_to_center * edge_to_center / 2.0}" ixy="0.0"  ixz="0.0"  iyy="${mass * (extension * extension + 6 * edge_to_center * edge_to_center) / 12.0}"  iyz="0.0"  izz="${mass * (extension * extension + 6 * edge_to_center * edge_to_center) / 12.0}"/>
      </inertial>
    </link>
    <gazebo reference="${name}">
      <xacro:gazebo_black_material/>
    </gazebo>

    <joint name="${name}/joint" type="fixed">
      <parent link="${name}"/>
      <child link="${child}"/>
      <xacro:if value="${input == 'RightAngle' and output == 'RightAngle'}">
        <origin xyz="${extension} ${-sin(twist) * edge_to_center} ${edge_to_center * (1 + cos(twist))}" rpy="${twist} 0 0"/>
      </xacro:if>
      <xacro:if value="${input == 'RightAngle' and output == 'Inline'}">
        <origin xyz="${extension} 0 ${edge_to_center}" rpy="${pi/2} ${twist+pi/2} ${pi/2}"/>
      </xacro:if>
      <xacro:if value="${input == 'Inline' and output =='RightAngle'}">
        <origin xyz="${edge_to_center * sin(twist-pi/2)} ${edge_to_center * -cos(twist-pi/2)} ${extension}" rpy="${pi/2} ${-pi/2} ${twist-pi/2}"/>
      </xacro:if>
      <xacro:if value="${input == 'Inline' and output =='Inline'}">
        <origin xyz="${0} ${0} ${extension}" rpy="${0} ${0} ${twist}"/>
      </xacro:if>
      <xacro:if value="${input == 'RightAngle' and output =='None'}">
        <origin xyz="${extension} 0 ${edge_to_center}" rpy="${pi/2} ${twist+pi/2} ${pi/2}"/>
      </xacro:if>
      <xacro:if value="${input == 'Inline' and output =='None'}">
        <origin xyz="${0} ${0} ${extension}" rpy="${0} ${0} ${twist}"/>
      </xacro:if>
    </joint>
  </xacro:macro>
</robot>
