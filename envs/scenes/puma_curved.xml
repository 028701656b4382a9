<!-- PUMA scene for polishing along a curved surface (fpgym.tasks.curved). Placeholders (a dollar sign before a name) are filled by fpgym.plant.scene from the env spec and kwargs. -->
<mujoco model="fpgym_puma_curved">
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
    <material name="workpiece" rgba="0.55 0.6 0.68 0.55"/>
  </asset>
  <worldbody>
    <light name="key" pos="1.5 -1.5 3" dir="-0.5 0.5 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <light name="fill" pos="-1 1 2.5" dir="0.3 -0.3 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.05" material="grid" contype="0" conaffinity="0"/>
    <geom name="pedestal" type="cylinder" size="0.12 $pedestal_half" pos="0 0 $pedestal_half"
          rgba="0.35 0.35 0.38 1" contype="0" conaffinity="0" group="1"/>
    <camera name="overview" pos="1.6 -1.4 1.4" xyaxes="0.66 0.75 0 -0.35 0.31 0.88"/>
    <camera name="closeup" mode="targetbody" target="tool" pos="$closeup_pos"/>
    <!-- The workpiece is rigid and fixed: a cylinder section, its axis along x under the path, whose crown is the
         body's origin (planned at height $surface_z m) and the site workpiece_top (z: the outward normal there).
         Its radius is drawn per episode (fpgym.tasks.curved: the task's shape of the workpiece moves the geom and
         the site); the floor hides the part of the cylinder below it. -->
    <body name="workpiece" pos="$crown_pos">
      <geom name="workpiece_top" type="cylinder" size="$cylinder_size" pos="$axis_pos"
            quat="0.70710678118654757 0 0.70710678118654757 0" material="workpiece" contype="0" conaffinity="0"/>
      <site name="workpiece_top" pos="0 0 0" size="0.002" group="5"/>
    </body>
    $robot
  </worldbody>
  <contact>
    <!-- The one collision of the scene. Friction on both geoms is the pair's; soft normal, 10x slower friction
         (docs/plant.md, "Tool–workpiece contact": a steady 100 N sliding contact needs solreffriction ~10x solref). -->
    $contact_pair
  </contact>
  <actuator>
    $actuators
  </actuator>
  <sensor>
    <!-- wrist force/torque sensor between the last link and the tool (site frame) -->
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
    <!-- ground truth for scoring, computed inside mj_step: TCP position, and the net force exerted by the tool
         tip (geom1) on the workpiece (geom2), world axes, with the point it acts at -->
    <framepos name="tcp_pos" objtype="site" objname="tcp"/>
    <contact name="tool_contact" geom1="tool_tip" geom2="workpiece_top" data="force pos" reduce="netforce" num="1"/>
    <!-- the same net force at every physics step of the last control period (MuJoCo keeps the samples in
         mjData.history): its mean is the force the tool carried over the period -->
    <contact name="tool_contact_period" geom1="tool_tip" geom2="workpiece_top" data="force" reduce="netforce" num="1"
             nsample="$substeps" interp="zoh"/>
  </sensor>
</mujoco>
