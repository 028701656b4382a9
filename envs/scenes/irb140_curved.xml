<!-- IRB140 scene with a compliant curved workpiece (fpgym.tasks.curved). Placeholders (a dollar sign before a name) are filled by fpgym.plant.scene. -->
<mujoco model="fpgym_irb140_curved">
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
    <!-- The workpiece: a weightless cylinder section on a vertical spring of stiffness k_e [N/m] and damping c_e
         [N·s/m] (the thesis' linear environment, docs/position_force.md, "Environment model"); its axis along x
         under the path, its crown the body's origin (planned at height $surface_z m) and the site workpiece_top
         (z: the outward normal there). Its rest height and its radius are drawn per episode (fpgym.tasks.curved:
         the task's shape of the workpiece moves the geom and the site); the floor hides the part below it. -->
    <body name="workpiece" pos="$crown_pos" gravcomp="1">
      <joint name="workpiece_spring" type="slide" axis="0 0 1" stiffness="$stiffness" damping="$damping" springref="0"/>
      <geom name="workpiece_top" type="cylinder" size="$cylinder_size" pos="$axis_pos"
            quat="0.70710678118654757 0 0.70710678118654757 0" material="workpiece" mass="0.05" contype="0"
            conaffinity="0"/>
      <site name="workpiece_top" pos="0 0 0" size="0.002" group="5"/>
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
