<!--
  The 4-DOF SCARA of Mohammadi, Marquez and Tavakoli, eqs. (16)-(17), as an MJCF for MuJoCo.

  Same conventions and constants as ndob.models.scara (ScaraConstants, NOTES.md section 4):
  z up; joints 1, 2 turn about +z; joint 3 slides along -z (q3 > 0 lowers the tool);
  joint 4 turns about -z (tool yaw q1 + q2 - q4); links 3 and 4 are point masses on the
  joint-4 axis at the tip of link 2. Only Izz enters the dynamics (all rotations are about
  vertical axes), so every inertia is I * diag(1, 1, 1):
    m1 = 15, x1 = 0.25, I1 = 0.02087 * 15;  m2 = 12, x2 = 0.2, I2 = 0.08 * 12;
    m3 = 3, I3 = 0.05;  m4 = 3, I4 = 0.02 * 3;  a1 = 0.5, a2 = 0.4;  g = 9.8.
  Geoms are visual only (no contact, no mass: explicit inertial elements take precedence).
  Motors apply the joint torques/forces directly (gear 1, unlimited).
-->
<mujoco model="scara">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option gravity="0 0 -9.8" timestep="0.00025" integrator="RK4">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0" group="1" rgba="0.7 0.7 0.75 1"/>
  </default>
  <worldbody>
    <geom name="base" type="cylinder" pos="0 0 -0.1" size="0.08 0.1"/>
    <body name="link1">
      <joint name="q1" type="hinge" axis="0 0 1"/>
      <inertial pos="0.25 0 0" mass="15" diaginertia="0.31305 0.31305 0.31305"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.04"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="q2" type="hinge" axis="0 0 1"/>
        <inertial pos="0.2 0 0" mass="12" diaginertia="0.96 0.96 0.96"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.035"/>
        <body name="link3" pos="0.4 0 0">
          <joint name="q3" type="slide" axis="0 0 -1"/>
          <inertial pos="0 0 0" mass="3" diaginertia="0.05 0.05 0.05"/>
          <geom type="cylinder" fromto="0 0 0 0 0 0.3" size="0.015"/>
          <body name="link4">
            <joint name="q4" type="hinge" axis="0 0 -1"/>
            <inertial pos="0 0 0" mass="3" diaginertia="0.06 0.06 0.06"/>
            <geom type="box" pos="0 0 -0.02" size="0.03 0.01 0.02"/>
            <site name="tool" pos="0 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="tau1" joint="q1" gear="1"/>
    <motor name="tau2" joint="q2" gear="1"/>
    <motor name="tau3" joint="q3" gear="1"/>
    <motor name="tau4" joint="q4" gear="1"/>
  </actuator>
</mujoco>
