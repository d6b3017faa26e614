<mujoco model="3rrr">
  <!-- scenarios/3rrr.toml: the mechanism at x = -0.1 m, y = -0.1 m, phi = 0.0 rad; written by pkm-harness.
       Planar: bodies in the xy plane, hinge axes along z. qpos = 0 is this pose. SI units. -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option gravity="0.0 0.0 0" jacobian="dense">
    <flag contact="disable"/>
  </option>
  <default>
    <joint armature="0" damping="0" frictionloss="0" stiffness="0"/>
    <geom contype="0" conaffinity="0" mass="0"/>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <body name="leg1_proximal" pos="0.4330127019 0.25 0" quat="0.6537934426540778 0 0 -0.7566730696559308">
      <joint name="leg1_theta" type="hinge" axis="0 0 1"/>
      <inertial pos="0.2 0.0 0" mass="7.0067" diaginertia="0.0779 0.0779 0.0779"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.025" rgba="0.3 0.4 0.8 1"/>
      <body name="leg1_distal" pos="0.4 0 0" quat="-0.6723118141560785 0 0 0.7402680761360458">
        <joint name="leg1_elbow" type="hinge" axis="0 0 1"/>
        <inertial pos="0.2 0.0 0" mass="1.1735" diaginertia="0.020759999999999987 0.020759999999999987 0.020759999999999987"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.015" rgba="0.8 0.5 0.2 1"/>
        <site name="leg1_tip" pos="0.4 0 0" size="0.005"/>
      </body>
    </body>
    <body name="leg2_proximal" pos="-0.4330127019 0.25 0" quat="0.9959098801620376 0 0 0.09035214770903843">
      <joint name="leg2_theta" type="hinge" axis="0 0 1"/>
      <inertial pos="0.2 0.0 0" mass="7.0067" diaginertia="0.0779 0.0779 0.0779"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.025" rgba="0.3 0.4 0.8 1"/>
      <body name="leg2_distal" pos="0.4 0 0" quat="0.4852801505484616 0 0 -0.8743587224267065">
        <joint name="leg2_elbow" type="hinge" axis="0 0 1"/>
        <inertial pos="0.2 0.0 0" mass="1.1735" diaginertia="0.020759999999999987 0.020759999999999987 0.020759999999999987"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.015" rgba="0.8 0.5 0.2 1"/>
        <site name="leg2_tip" pos="0.4 0 0" size="0.005"/>
      </body>
    </body>
    <body name="leg3_proximal" pos="0.0 -0.5 0" quat="0.04230098759681146 0 0 0.9991049126334703">
      <joint name="leg3_theta" type="hinge" axis="0 0 1"/>
      <inertial pos="0.2 0.0 0" mass="7.0067" diaginertia="0.0779 0.0779 0.0779"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.025" rgba="0.3 0.4 0.8 1"/>
      <body name="leg3_distal" pos="0.4 0 0" quat="0.39528470752104744 0 0 -0.9185586535436918">
        <joint name="leg3_elbow" type="hinge" axis="0 0 1"/>
        <inertial pos="0.2 0.0 0" mass="1.1735" diaginertia="0.020759999999999987 0.020759999999999987 0.020759999999999987"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.015" rgba="0.8 0.5 0.2 1"/>
        <site name="leg3_tip" pos="0.4 0 0" size="0.005"/>
      </body>
    </body>
    <body name="platform" pos="-0.1 -0.1 0" quat="1.0 0 0 0.0">
      <joint name="platform_x" type="slide" axis="1.0 0.0 0"/>
      <joint name="platform_y" type="slide" axis="0.0 1.0 0"/>
      <joint name="platform_phi" type="hinge" axis="0 0 1"/>
      <inertial pos="0.0 0.0 0" mass="0.1421" diaginertia="0.000563 0.000563 0.000563"/>
      <site name="platform_b1" pos="0.0866025404 0.05 0" size="0.005"/>
      <site name="platform_b2" pos="-0.0866025404 0.05 0" size="0.005"/>
      <site name="platform_b3" pos="0.0 -0.1 0" size="0.005"/>
      <geom name="platform_arm1" type="capsule" fromto="0 0 0 0.0866025404 0.05 0" size="0.008" rgba="0.2 0.7 0.3 1"/>
      <geom name="platform_arm2" type="capsule" fromto="0 0 0 -0.0866025404 0.05 0" size="0.008" rgba="0.2 0.7 0.3 1"/>
      <geom name="platform_arm3" type="capsule" fromto="0 0 0 0.0 -0.1 0" size="0.008" rgba="0.2 0.7 0.3 1"/>
    </body>
  </worldbody>
  <equality>
    <connect name="leg1_closure" site1="leg1_tip" site2="platform_b1"/>
    <connect name="leg2_closure" site1="leg2_tip" site2="platform_b2"/>
    <connect name="leg3_closure" site1="leg3_tip" site2="platform_b3"/>
  </equality>
  <actuator>
    <motor name="leg1_motor" joint="leg1_theta" gear="1"/>
    <motor name="leg2_motor" joint="leg2_theta" gear="1"/>
    <motor name="leg3_motor" joint="leg3_theta" gear="1"/>
  </actuator>
</mujoco>
