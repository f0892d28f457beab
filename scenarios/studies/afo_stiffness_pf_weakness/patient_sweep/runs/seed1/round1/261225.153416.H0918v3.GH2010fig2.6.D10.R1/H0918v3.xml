<!-- scone-py H0918v3: planar 9-DOF, 18-muscle gait model (SCONE's H0918v3, after gait10dof18musc by Seth,
     Delp et al.; parameters from SCONE's H0918v3 model files). Y up, X forward, Z to the right. Body frames sit at
     the OpenSim joint frames; path point sites, contact spheres and COMs are in those frames.
     Muscle, contact and limit-force data that MJCF has no field for are in <custom> (see docs/models.md).
     MuJoCo's own collisions are off: scone-py computes Hunt-Crossley foot contact and limit forces itself. -->
<mujoco model="H0918v3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" gravity="0 -9.80665 0" integrator="Euler"/>
  <default>
    <joint type="hinge" limited="false" damping="0" armature="0"/>
    <site size="0.004" rgba="0.8 0.2 0.2 1"/>
    <default class="bone">
      <geom contype="0" conaffinity="0" group="1" rgba="0.9 0.85 0.75 1" mass="0"/>
    </default>
    <default class="contact">
      <geom contype="0" conaffinity="0" group="2" rgba="0.2 0.4 0.9 0.6" mass="0"/>
    </default>
    <tendon width="0.003" rgba="0.7 0.1 0.1 1"/>
  </default>
  <worldbody>
    <light pos="0 3 3" dir="0 -1 -1" directional="true"/>
    <geom name="platform" type="plane" size="50 50 0.1" quat="0.7071067811865476 -0.7071067811865476 0 0" contype="0" conaffinity="0" rgba="0.8 0.8 0.8 1"/>
    <body name="pelvis">
      <joint name="pelvis_tx" type="slide" axis="1 0 0" range="-5 5" limited="false"/>
      <joint name="pelvis_ty" type="slide" axis="0 1 0" range="-1 2" limited="false"/>
      <joint name="pelvis_tilt" axis="0 0 1" range="-1.5707963268 1.5707963268" limited="false"/>
      <inertial pos="-0.0707 0 0" mass="11.777" diaginertia="0.1028 0.0871 0.0579"/>
      <geom name="pelvis_bone" type="box" pos="-0.0707 0 0" size="0.06 0.06 0.1" class="bone"/>
      <site name="hamstrings_r-P1" pos="-0.12596 -0.10257 0.06944"/>
      <site name="glut_max_r-P1" pos="-0.1349 0.0176 0.0563"/>
      <site name="glut_max_r-P2" pos="-0.1376 -0.052 0.0914"/>
      <site name="iliopsoas_r-P1" pos="-0.0647 0.0887 0.0289"/>
      <site name="iliopsoas_r-P2" pos="-0.03 -0.01 0.076"/>
      <site name="rect_fem_r-P1" pos="-0.0295 -0.0311 0.0968"/>
      <site name="hamstrings_l-P1" pos="-0.12596 -0.10257 -0.06944"/>
      <site name="glut_max_l-P1" pos="-0.1349 0.0176 -0.0563"/>
      <site name="glut_max_l-P2" pos="-0.1376 -0.052 -0.0914"/>
      <site name="iliopsoas_l-P1" pos="-0.0647 0.0887 -0.0289"/>
      <site name="iliopsoas_l-P2" pos="-0.03 -0.01 -0.076"/>
      <site name="rect_fem_l-P1" pos="-0.0295 -0.0311 -0.0968"/>
      <body name="torso" pos="-0.1007 0.0815 0">
        <inertial pos="-0.03 0.32 0" mass="34.2366" diaginertia="1.4745 0.7555 1.4314"/>
        <geom name="torso_bone" type="capsule" fromto="0 0 0 -0.03 0.55 0" size="0.09" class="bone"/>
        <geom name="head" type="sphere" pos="-0.02 0.68 0" size="0.1" class="bone"/>
      </body>
      <body name="femur_r" pos="-0.0707 -0.0661 0.0835">
        <joint name="hip_flexion_r" axis="0 0 1" range="-0.5235987756 2.0943951024"/>
        <inertial pos="0 -0.17 0" mass="9.3014" diaginertia="0.1339 0.0351 0.1412"/>
        <geom name="femur_r_bone" type="capsule" fromto="0 0 0 0 -0.396 0" size="0.03" class="bone"/>
        <site name="bifemsh_r-P1" pos="0.005 -0.2111 0.0234"/>
        <site name="glut_max_r-P3" pos="-0.0426 -0.053 0.0293"/>
        <site name="glut_max_r-P4" pos="-0.0156 -0.1016 0.0419"/>
        <site name="iliopsoas_r-P3" pos="0.033 -0.035 0.0038"/>
        <site name="iliopsoas_r-P4" pos="-0.0188 -0.0597 0.0104"/>
        <site name="rect_fem_r-P2" pos="0.038 -0.34 0.004"/>
        <site name="vasti_r-P1" pos="0.029 -0.1924 0.031"/>
        <site name="vasti_r-P2" pos="0.038 -0.34 0.007"/>
        <site name="gastroc_r-P1" pos="-0.02 -0.388 -0.024"/>
        <body name="tibia_r" pos="0 -0.396 0">
          <joint name="knee_angle_r" axis="0 0 1" range="-2.0943951 0.17453293"/>
          <inertial pos="0 -0.1867 0" mass="3.7075" diaginertia="0.0504 0.0051 0.0511"/>
          <geom name="tibia_r_bone" type="capsule" fromto="0 0 0 0 -0.43 0" size="0.025" class="bone"/>
          <site name="hamstrings_r-P2" pos="-0.028 -0.02 0.02943"/>
          <site name="hamstrings_r-P3" pos="-0.021 -0.04 0.0343"/>
          <site name="bifemsh_r-P2" pos="-0.028 -0.02 0.02943"/>
          <site name="bifemsh_r-P3" pos="-0.021 -0.04 0.0343"/>
          <site name="rect_fem_r-P3" pos="0.038 0.025 0.0018"/>
          <site name="vasti_r-P3" pos="0.038 0.025 0.0018"/>
          <site name="soleus_r-P1" pos="-0.0024 -0.1533 0.0071"/>
          <site name="tib_ant_r-P1" pos="0.0179 -0.1624 0.0115"/>
          <site name="tib_ant_r-P2" pos="0.0329 -0.3951 -0.0177"/>
          <body name="calcn_r" pos="-0.04877 -0.47195 0.00792">
            <joint name="ankle_angle_r" pos="0.04877 0.04195 -0.00792" axis="0 0 1" range="-1.0471975512 0.436332313"/>
            <inertial pos="0.1 0.03 0" mass="1.25" diaginertia="0.0014 0.0039 0.0041"/>
            <geom name="calcn_r_bone" type="box" pos="0.1 0.02 0" size="0.1 0.02 0.04" class="bone"/>
            <geom name="heel_r" type="sphere" pos="0.015 0.015 -0.005" size="0.03" class="contact"/>
            <geom name="toe_r" type="sphere" pos="0.185 0.015 0" size="0.03" class="contact"/>
            <site name="heel_r" pos="0.015 0.015 -0.005" size="0.005"/>
            <site name="toe_r" pos="0.185 0.015 0" size="0.005"/>
            <site name="gastroc_r-P2" pos="0.005 0.031 -0.0053"/>
            <site name="soleus_r-P2" pos="0.005 0.031 -0.0053"/>
            <site name="tib_ant_r-P3" pos="0.1166 0.0178 -0.0305"/>
          </body>
        </body>
      </body>
      <body name="femur_l" pos="-0.0707 -0.0661 -0.0835">
        <joint name="hip_flexion_l" axis="0 0 1" range="-0.5235987756 2.0943951024"/>
        <inertial pos="0 -0.17 0" mass="9.3014" diaginertia="0.1339 0.0351 0.1412"/>
        <geom name="femur_l_bone" type="capsule" fromto="0 0 0 0 -0.396 0" size="0.03" class="bone"/>
        <site name="bifemsh_l-P1" pos="0.005 -0.2111 -0.0234"/>
        <site name="glut_max_l-P3" pos="-0.0426 -0.053 -0.0293"/>
        <site name="glut_max_l-P4" pos="-0.0156 -0.1016 -0.0419"/>
        <site name="iliopsoas_l-P3" pos="0.033 -0.035 -0.0038"/>
        <site name="iliopsoas_l-P4" pos="-0.0188 -0.0597 -0.0104"/>
        <site name="rect_fem_l-P2" pos="0.038 -0.34 -0.004"/>
        <site name="vasti_l-P1" pos="0.029 -0.1924 -0.031"/>
        <site name="vasti_l-P2" pos="0.038 -0.34 -0.007"/>
        <site name="gastroc_l-P1" pos="-0.02 -0.388 0.024"/>
        <body name="tibia_l" pos="0 -0.396 0">
          <joint name="knee_angle_l" axis="0 0 1" range="-2.0943951 0.17453293"/>
          <inertial pos="0 -0.1867 0" mass="3.7075" diaginertia="0.0504 0.0051 0.0511"/>
          <geom name="tibia_l_bone" type="capsule" fromto="0 0 0 0 -0.43 0" size="0.025" class="bone"/>
          <site name="hamstrings_l-P2" pos="-0.028 -0.02 -0.02943"/>
          <site name="hamstrings_l-P3" pos="-0.021 -0.04 -0.0343"/>
          <site name="bifemsh_l-P2" pos="-0.028 -0.02 -0.02943"/>
          <site name="bifemsh_l-P3" pos="-0.021 -0.04 -0.0343"/>
          <site name="rect_fem_l-P3" pos="0.038 0.025 -0.0018"/>
          <site name="vasti_l-P3" pos="0.038 0.025 -0.0018"/>
          <site name="soleus_l-P1" pos="-0.0024 -0.1533 -0.0071"/>
          <site name="tib_ant_l-P1" pos="0.0179 -0.1624 -0.0115"/>
          <site name="tib_ant_l-P2" pos="0.0329 -0.3951 0.0177"/>
          <body name="calcn_l" pos="-0.04877 -0.47195 -0.00792">
            <joint name="ankle_angle_l" pos="0.04877 0.04195 0.00792" axis="0 0 1" range="-1.0471975512 0.436332313"/>
            <inertial pos="0.1 0.03 0" mass="1.25" diaginertia="0.0014 0.0039 0.0041"/>
            <geom name="calcn_l_bone" type="box" pos="0.1 0.02 0" size="0.1 0.02 0.04" class="bone"/>
            <geom name="heel_l" type="sphere" pos="0.015 0.015 0.005" size="0.03" class="contact"/>
            <geom name="toe_l" type="sphere" pos="0.185 0.015 0" size="0.03" class="contact"/>
            <site name="heel_l" pos="0.015 0.015 0.005" size="0.005"/>
            <site name="toe_l" pos="0.185 0.015 0" size="0.005"/>
            <site name="gastroc_l-P2" pos="0.005 0.031 0.0053"/>
            <site name="soleus_l-P2" pos="0.005 0.031 0.0053"/>
            <site name="tib_ant_l-P3" pos="0.1166 0.0178 0.0305"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="hamstrings_r">
      <site site="hamstrings_r-P1"/>
      <site site="hamstrings_r-P2"/>
      <site site="hamstrings_r-P3"/>
    </spatial>
    <spatial name="bifemsh_r">
      <site site="bifemsh_r-P1"/>
      <site site="bifemsh_r-P2"/>
      <site site="bifemsh_r-P3"/>
    </spatial>
    <spatial name="glut_max_r">
      <site site="glut_max_r-P1"/>
      <site site="glut_max_r-P2"/>
      <site site="glut_max_r-P3"/>
      <site site="glut_max_r-P4"/>
    </spatial>
    <spatial name="iliopsoas_r">
      <site site="iliopsoas_r-P1"/>
      <site site="iliopsoas_r-P2"/>
      <site site="iliopsoas_r-P3"/>
      <site site="iliopsoas_r-P4"/>
    </spatial>
    <spatial name="rect_fem_r">
      <site site="rect_fem_r-P1"/>
      <site site="rect_fem_r-P2"/>
      <site site="rect_fem_r-P3"/>
    </spatial>
    <spatial name="vasti_r">
      <site site="vasti_r-P1"/>
      <site site="vasti_r-P2"/>
      <site site="vasti_r-P3"/>
    </spatial>
    <spatial name="gastroc_r">
      <site site="gastroc_r-P1"/>
      <site site="gastroc_r-P2"/>
    </spatial>
    <spatial name="soleus_r">
      <site site="soleus_r-P1"/>
      <site site="soleus_r-P2"/>
    </spatial>
    <spatial name="tib_ant_r">
      <site site="tib_ant_r-P1"/>
      <site site="tib_ant_r-P2"/>
      <site site="tib_ant_r-P3"/>
    </spatial>
    <spatial name="hamstrings_l">
      <site site="hamstrings_l-P1"/>
      <site site="hamstrings_l-P2"/>
      <site site="hamstrings_l-P3"/>
    </spatial>
    <spatial name="bifemsh_l">
      <site site="bifemsh_l-P1"/>
      <site site="bifemsh_l-P2"/>
      <site site="bifemsh_l-P3"/>
    </spatial>
    <spatial name="glut_max_l">
      <site site="glut_max_l-P1"/>
      <site site="glut_max_l-P2"/>
      <site site="glut_max_l-P3"/>
      <site site="glut_max_l-P4"/>
    </spatial>
    <spatial name="iliopsoas_l">
      <site site="iliopsoas_l-P1"/>
      <site site="iliopsoas_l-P2"/>
      <site site="iliopsoas_l-P3"/>
      <site site="iliopsoas_l-P4"/>
    </spatial>
    <spatial name="rect_fem_l">
      <site site="rect_fem_l-P1"/>
      <site site="rect_fem_l-P2"/>
      <site site="rect_fem_l-P3"/>
    </spatial>
    <spatial name="vasti_l">
      <site site="vasti_l-P1"/>
      <site site="vasti_l-P2"/>
      <site site="vasti_l-P3"/>
    </spatial>
    <spatial name="gastroc_l">
      <site site="gastroc_l-P1"/>
      <site site="gastroc_l-P2"/>
    </spatial>
    <spatial name="soleus_l">
      <site site="soleus_l-P1"/>
      <site site="soleus_l-P2"/>
    </spatial>
    <spatial name="tib_ant_l">
      <site site="tib_ant_l-P1"/>
      <site site="tib_ant_l-P2"/>
      <site site="tib_ant_l-P3"/>
    </spatial>
  </tendon>
  <actuator>
    <general name="hamstrings_r" tendon="hamstrings_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="bifemsh_r" tendon="bifemsh_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="glut_max_r" tendon="glut_max_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="iliopsoas_r" tendon="iliopsoas_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="rect_fem_r" tendon="rect_fem_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="vasti_r" tendon="vasti_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="gastroc_r" tendon="gastroc_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="soleus_r" tendon="soleus_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="tib_ant_r" tendon="tib_ant_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="hamstrings_l" tendon="hamstrings_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="bifemsh_l" tendon="bifemsh_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="glut_max_l" tendon="glut_max_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="iliopsoas_l" tendon="iliopsoas_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="rect_fem_l" tendon="rect_fem_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="vasti_l" tendon="vasti_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="gastroc_l" tendon="gastroc_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="soleus_l" tendon="soleus_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="tib_ant_l" tendon="tib_ant_l" gainprm="-1" biastype="none" ctrllimited="false"/>
  </actuator>
  <custom>
    <text name="scone-py:format" data="1"/>
    <text name="scone-py:joints" data="hip_r femur_r knee_r tibia_r ankle_r calcn_r hip_l femur_l knee_l tibia_l ankle_l calcn_l"/>
    <text name="scone-py:muscle_columns" data="max_isometric_force optimal_fiber_length tendon_slack_length pennation_angle max_contraction_velocity minimum_activation"/>
    <text name="scone-py:muscle_curves" data="m2012fast"/>
    <numeric name="muscle:hamstrings_r" data="2594 0.0976 0.319 0.2025 10 0.01"/>
    <numeric name="muscle:bifemsh_r" data="804 0.1103 0.095 0.2147 10 0.01"/>
    <numeric name="muscle:glut_max_r" data="1944 0.1569 0.111 0.3822 10 0.01"/>
    <numeric name="muscle:iliopsoas_r" data="2186 0.1066 0.152 0.2496 10 0.01"/>
    <numeric name="muscle:rect_fem_r" data="1169 0.0759 0.3449 0.2426 10 0.01"/>
    <numeric name="muscle:vasti_r" data="4530 0.0993 0.1231 0.0785 10 0.01"/>
    <numeric name="muscle:gastroc_r" data="2241 0.051 0.384 0.1728 10 0.01"/>
    <numeric name="muscle:soleus_r" data="3549 0.044 0.248 0.4939 10 0.01"/>
    <numeric name="muscle:tib_ant_r" data="1579 0.0683 0.243 0.1676 10 0.01"/>
    <numeric name="muscle:hamstrings_l" data="2594 0.0976 0.319 0.2025 10 0.01"/>
    <numeric name="muscle:bifemsh_l" data="804 0.1103 0.095 0.2147 10 0.01"/>
    <numeric name="muscle:glut_max_l" data="1944 0.1569 0.111 0.3822 10 0.01"/>
    <numeric name="muscle:iliopsoas_l" data="2186 0.1066 0.152 0.2496 10 0.01"/>
    <numeric name="muscle:rect_fem_l" data="1169 0.0759 0.3449 0.2426 10 0.01"/>
    <numeric name="muscle:vasti_l" data="4530 0.0993 0.1231 0.0785 10 0.01"/>
    <numeric name="muscle:gastroc_l" data="2241 0.051 0.384 0.1728 10 0.01"/>
    <numeric name="muscle:soleus_l" data="3549 0.044 0.248 0.4939 10 0.01"/>
    <numeric name="muscle:tib_ant_l" data="1579 0.0683 0.243 0.1676 10 0.01"/>
    <text name="scone-py:hunt_crossley_columns" data="stiffness dissipation static_friction dynamic_friction viscous_friction transition_velocity"/>
    <text name="hunt_crossley:foot_r" data="platform heel_r toe_r"/>
    <numeric name="hunt_crossley:foot_r" data="5000000 1 0.9 0.6 0.6 0.15"/>
    <text name="hunt_crossley:foot_l" data="platform heel_l toe_l"/>
    <numeric name="hunt_crossley:foot_l" data="5000000 1 0.9 0.6 0.6 0.15"/>
    <text name="scone-py:limit_force_columns" data="upper_limit upper_stiffness lower_limit lower_stiffness damping transition"/>
    <text name="limit_force:KneeLimit_r" data="knee_angle_r"/>
    <numeric name="limit_force:KneeLimit_r" data="-5 2 -120 2 0.5 0.01"/>
    <text name="limit_force:KneeLimit_l" data="knee_angle_l"/>
    <numeric name="limit_force:KneeLimit_l" data="-5 2 -120 2 0.5 0.01"/>
  </custom>
</mujoco>
