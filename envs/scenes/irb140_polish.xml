<!-- IRB140 scene with a compliant workpiece. Placeholders (a dollar sign before a name) are filled by fpgym.plant.scene. -->
<mujoco model="fpgym_irb140_polish">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="$timestep" integrator="implicitfast" cone="elliptic" impratio="$impratio"/>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
  </visual>
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" rgba="0.85 0.55 0.15 1"/>
    </default>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.27 0.3" rgb2="0.3 0.32 0.35" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.1"/>
    <material name="workpiece" rgba="0.35 0.55 0.75 0.6"/>
  </asset>
  <worldbody>
    <light name="key" pos="1.5 -1.5 3" dir="-0.5 0.5 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <light name="fill" pos="-1 1 2.5" dir="0.3 -0.3 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="grid" contype="0" conaffinity="0"/>
    <camera name="overview" pos="1.4 -1.2 1.0" xyaxes="0.65 0.76 0 -0.3 0.26 0.92"/>
    <camera name="closeup" mode="targetbody" target="tool" pos="$closeup_pos"/>
    $robot
    <!-- rigid stand under the compliant workpiece -->
    <geom name="stand" type="box" size="$stand_half" pos="$stand_pos" rgba="0.4 0.4 0.42 1" contype="0" conaffinity="0" group="1"/>
    <!-- The workpiece: a weightless plate on a vertical spring of stiffness k_e [N/m] and damping c_e [N·s/m]
         (the thesis' linear environment, docs/position_force.md, "Environment model"); its rest height is drawn per episode. -->
    <body name="workpiece" pos="$workpiece_pos" gravcomp="1">
      <joint name="workpiece_spring" type="slide" axis="0 0 1" stiffness="$stiffness" damping="$damping" springref="0"/>
      <geom name="workpiece_top" type="box" size="$workpiece_half" material="workpiece" mass="0.05" contype="0" conaffinity="0"/>
      <site name="workpiece_top" pos="0 0 $workpiece_top_z" size="0.002" group="5"/>
    </body>
  </worldbody>
  <contact>
    $contact_pair
  </contact>
  <actuator>
    $actuators
  </actuator>
  <sensor>
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
    <framepos name="tcp_pos" objtype="site" objname="tcp"/>
    <contact name="tool_contact" geom1="tool_tip" geom2="workpiece_top" data="force pos" reduce="netforce" num="1"/>
    <!-- the same net force at every physics step of the last control period (MuJoCo keeps the samples in
         mjData.history): its mean is the force the tool carried over the period -->
    <contact name="tool_contact_period" geom1="tool_tip" geom2="workpiece_top" data="force" reduce="netforce" num="1"
             nsample="$substeps" interp="zoh"/>
  </sensor>
</mujoco>
