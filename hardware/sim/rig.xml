<!-- The paper's rig (section 2): a 2-DOF planar arm, a rigid tube on a universal joint, a hollow
     ball on a second universal joint. Values here are defaults; hardware/sim/world.py overwrites
     masses, damping, servo gains and the rest pose from SimParams before compiling. -->
<mujoco model="gyre_rig">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.009" integrator="RK4" gravity="0 0 -9.81" density="1.2" viscosity="1.8e-5">
    <flag contact="disable" constraint="disable"/>
  </option>

  <worldbody>
    <!-- Joint 1 (shoulder) at the world origin, link 1 in the plane z = +0.025 m. -->
    <body name="link1" pos="0 0 0.025">
      <joint name="j1" type="hinge" axis="0 0 1" damping="0.1" actuatorfrcrange="-0.3135 0.3135"/>
      <geom name="link1" type="capsule" fromto="0 0 0 0.265 0 0" size="0.008" rgba="0.5 0.5 0.55 1"/>
      <!-- Servo 2 rides on the end of link 1 (direct drive). -->
      <geom name="servo2" type="box" pos="0.265 0 -0.0125" size="0.01 0.015 0.0125" rgba="0.2 0.2 0.2 1"/>
      <inertial pos="0.16 0 0" mass="0.06" diaginertia="2e-5 1e-3 1e-3"/>

      <!-- Joint 2 (elbow), link 2 in the plane z = 0. -->
      <body name="link2" pos="0.265 0 -0.025">
        <joint name="j2" type="hinge" axis="0 0 1" damping="0.04" actuatorfrcrange="-0.1342 0.1342"/>
        <geom name="link2" type="capsule" fromto="0 0 0 0.115 0 0" size="0.006" rgba="0.5 0.5 0.55 1"/>
        <geom name="patch" type="cylinder" pos="0.115 0 0.001" size="0.02 0.001" rgba="1 0.2 0.7 1"/>
        <inertial pos="0.06 0 0" mass="0.015" diaginertia="1e-6 2e-5 2e-5"/>

        <!-- Upper universal joint at the attachment point; the 215 mm rigid tube hangs from it. -->
        <body name="tube" pos="0.115 0 0">
          <joint name="u1x" type="hinge" axis="1 0 0" damping="1e-4"/>
          <joint name="u1y" type="hinge" axis="0 1 0" damping="1e-4"/>
          <geom name="tube" type="capsule" fromto="0 0 0 0 0 -0.215" size="0.004"
                fluidshape="ellipsoid" rgba="0.9 0.9 0.9 1"/>
          <inertial pos="0 0 -0.1075" mass="0.01" diaginertia="3.85e-5 3.85e-5 1e-8"/>

          <!-- Lower universal joint; the thin-shell ball's centre is 75 mm below it. -->
          <body name="ball" pos="0 0 -0.215">
            <joint name="u2x" type="hinge" axis="1 0 0" damping="1e-4"/>
            <joint name="u2y" type="hinge" axis="0 1 0" damping="1e-4"/>
            <geom name="ball" type="sphere" pos="0 0 -0.075" size="0.075"
                  fluidshape="ellipsoid" rgba="1 0.9 0 1"/>
            <inertial pos="0 0 -0.075" mass="0.03" diaginertia="1.125e-4 1.125e-4 1.125e-4"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Each hobby servo: a slew-limited reference (the integrator state, ctrl = its rate) tracked
       by a stiff P-D. The D term is the joint's damping (−kv·q̇) and `_ff` adds +kv times the
       reference rate, so the D acts on the tracking error; actuatorfrcrange clamps the drive at
       the stall torque. -->
  <actuator>
    <general name="servo1" joint="j1" dyntype="integrator" gainprm="6" biastype="affine"
             biasprm="0 -6 0"/>
    <motor name="servo1_ff" joint="j1" gear="1"/>
    <general name="servo2" joint="j2" dyntype="integrator" gainprm="2.6" biastype="affine"
             biasprm="0 -2.6 0"/>
    <motor name="servo2_ff" joint="j2" gear="1"/>
  </actuator>
</mujoco>
