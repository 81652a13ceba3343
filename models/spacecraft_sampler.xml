<!--
  Two-link spacecraft sampling arm of papers/000 (Mohseni, Bernstein, Quadrelli,
  JGCD 2023), Sec. II and IV. Planar chain rooted at the sampler:

    sampler (slide x, slide y)  ->  link 1 (hinge theta1, absolute angle from +x)
      ->  link 2 (hinge theta2, relative)  ->  bus (rigid, point mass)

  The generalized coordinates are the paper's q = [theta1, theta2, x, y] (Eq. 2)
  up to ordering (MuJoCo's qpos is [x, y, theta1, theta2]); the generalized mass
  matrix equals Eq. (16) (tests/test_spacecraft_model.py checks it).

  Parameters (Sec. IV): m_sc = 420 kg, m_1 = m_2 = m_s = 1 kg, L_1 = L_2 = 2 m,
  R_1 = R_2 = 1 m, I_1 = I_2 = 1/3 kg m^2 about each link's centre of mass,
  zero gravity. The bus is a point mass as in Eq. (16) (it has no rotational
  inertia term); MuJoCo needs a positive inertia, so the bus carries 1e-9 kg m^2
  (contributes < 1e-8 relative to any mass-matrix entry).

  Actuation (Eq. 25-26): tau1 acts on theta1 (power tau1 * theta1_dot) and
  tau2 on the absolute angle of link 2 (power tau2 * (theta1_dot + theta2_dot)),
  i.e. Q_theta = L [tau1, tau2] with L = [[1, 1], [0, 1]]. tau2 is therefore a
  motor on the fixed tendon theta1 + theta2.

  Contact with the surface is NOT MuJoCo's: all geoms are visual only
  (contype = conaffinity = 0); the task applies the paper's contact laws
  (27)-(29) as generalized forces on x and y.
-->
<mujoco model="spacecraft_sampler">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="1e-4" gravity="0 0 0" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960" azimuth="90" elevation="0"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.45 0.45 0.45" specular="0.1 0.1 0.1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.02 0.02 0.06" rgb2="0 0 0" width="256" height="256"/>
    <texture name="regolith" type="2d" builtin="checker" rgb1="0.42 0.36 0.30" rgb2="0.36 0.31 0.26" width="256" height="256"/>
    <material name="regolith" texture="regolith" texrepeat="6 1"/>
    <material name="link" rgba="0.75 0.75 0.8 1" specular="0.5"/>
    <material name="bus" rgba="0.7 0.52 0.15 1" specular="0.2"/>
    <material name="panel" rgba="0.15 0.2 0.55 1" specular="0.8"/>
    <material name="sampler" rgba="0.9 0.2 0.15 1"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0" group="1"/>
  </default>

  <worldbody>
    <light name="sun" pos="3 6 8" dir="-0.3 -0.6 -1" directional="true" diffuse="0.8 0.8 0.8"/>
    <!-- surface: the plane y = 0 (x along the surface, y up, z out of the picture) -->
    <geom name="surface" type="box" pos="0 -0.25 0" size="4 0.25 1" material="regolith"/>
    <geom name="surface_line" type="box" pos="0 0 0" size="4 0.004 1.001" rgba="0.9 0.9 0.9 0.6"/>
    <camera name="side" pos="0 1.6 7.2" xyaxes="1 0 0 0 1 0" fovy="40"/>
    <camera name="contact_closeup" pos="0 0.15 2.2" xyaxes="1 0 0 0 1 0" fovy="30"/>

    <body name="sampler">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1e-3 1e-3 1e-3"/>
      <geom name="sampler" type="sphere" size="0.09" material="sampler"/>
      <site name="sampler_tip" pos="0 0 0" size="0.01"/>
      <!-- visual only: a bar beside the sampler whose height shows the contact force (set by the task) -->
      <geom name="force_bar" type="box" pos="-0.3 0 0.05" size="0.025 0.0001 0.025" rgba="0.95 0.25 0.2 0.9"/>

      <body name="link1">
        <joint name="theta1" type="hinge" axis="0 0 1"/>
        <inertial pos="1 0 0" mass="1" diaginertia="1e-3 0.333333333333333333 0.333333333333333333"/>
        <geom name="link1" type="capsule" fromto="0 0 0 2 0 0" size="0.045" material="link"/>

        <body name="link2" pos="2 0 0">
          <joint name="theta2" type="hinge" axis="0 0 1"/>
          <inertial pos="1 0 0" mass="1" diaginertia="1e-3 0.333333333333333333 0.333333333333333333"/>
          <geom name="elbow" type="sphere" size="0.07" material="link"/>
          <geom name="link2" type="capsule" fromto="0 0 0 2 0 0" size="0.045" material="link"/>

          <body name="bus" pos="2 0 0">
            <inertial pos="0 0 0" mass="420" diaginertia="1e-9 1e-9 1e-9"/>
            <!-- visual only: the bus keeps the orientation of link 2 -->
            <geom name="bus" type="box" size="0.45 0.45 0.45" pos="0.45 0 0" material="bus"/>
            <geom name="panel_a" type="box" size="0.9 0.02 0.35" pos="0.45 0 0" euler="0 0 1.5708" material="panel"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- absolute angle of link 2: theta1 + theta2 (Eq. 14) -->
    <fixed name="link2_absolute_angle">
      <joint joint="theta1" coef="1"/>
      <joint joint="theta2" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- ctrlrange is set by the task from its torque_limit option -->
    <motor name="tau1" joint="theta1" gear="1"/>
    <motor name="tau2" tendon="link2_absolute_angle" gear="1"/>
  </actuator>
</mujoco>
