<!-- scone-py Human0914 (model f0914m): SCONE 1.x's planar 9-DOF, 14-muscle gait model, the model of seed 002's
     thesis (OpenSim 3.3 + SCONE 1.5; its Table 2.2 defaults are this model's: tib_ant 3000 N, gastroc optimal
     fibre length 0.09 m, soleus 0.05 m and 5137 N, gastroc 2500 N). Parameters from SCONE 1.x's
     scenarios/Tutorials/data/Human0914.osim (scone-core commit 6a315db7, Apache-2.0), written in scone-py's format
     by `scone-py convert` (scone_py.model.osim; docs/models.md, "OpenSim import"): the knees' translations are
     joints of their own coupled to the knee angle by equality constraints (quartic fits of SIMM's splines, within
     0.30 mm), the vasti and psoas have conditional and moving path points (<custom> path_point:*). To simulate it
     as SCONE's ModelOpenSim3 does, a ModelMuJoCo block sets integration_step = 0.00025,
     friction_integration = exponential, initialize_activations_from_controller = 1,
     state_init_file_ignore_activations = 1 and initial_load = 0.2 (docs/models.md; SCONE 1.x's optimised Tutorial
     4a gait then gives the fitness it gives on the .osim, 0.54319964). -->
<mujoco model="f0914m">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" gravity="0 -9.80665 0" integrator="Euler"/>
  <default>
    <joint type="hinge" limited="false" damping="0" armature="0"/>
    <site size="0.004"/>
    <default class="contact">
      <geom contype="0" conaffinity="0" group="2" rgba="0.2 0.4 0.9 0.6" mass="0"/>
    </default>
  </default>
  <worldbody>
    <geom name="platform" type="plane" size="50 50 0.1" quat="0.7071067811865476 -0.7071067811865476 0 0" contype="0" conaffinity="0"/>
    <body name="pelvis" pos="0 0 0.02">
      <joint name="pelvis_tx" type="slide" pos="0 0 0" axis="1 0 0" range="-5 5" limited="false"/>
      <joint name="pelvis_ty" type="slide" pos="0 0 0" axis="0 1 0" range="-1 2" limited="false"/>
      <joint name="pelvis_tilt" type="hinge" pos="0 0 0" axis="0 0 1" range="-1.57079633 1.57079633" limited="false"/>
      <inertial pos="-0.0707 0 0" mass="11.777" diaginertia="0.1028 0.0871 0.0579"/>
      <site name="hamstrings_r-P1" pos="-0.12596 -0.10257 0.06944"/>
      <site name="glut_max_r-P1" pos="-0.1349 0.0176 0.0563"/>
      <site name="glut_max_r-P2" pos="-0.1376 -0.052 0.0914"/>
      <site name="iliopsoas_r-P1" pos="-0.0647 0.0887 0.0289"/>
      <site name="iliopsoas_r-P2" pos="-0.0238 -0.057 0.0759"/>
      <site name="iliopsoas_r-P3" pos="-0.0288 -0.0805 0.0816"/>
      <site name="hamstrings_l-P1" pos="-0.12596 -0.10257 -0.06944"/>
      <site name="glut_max_l-P1" pos="-0.1349 0.0176 -0.0563"/>
      <site name="glut_max_l-P2" pos="-0.1376 -0.052 -0.0914"/>
      <site name="iliopsoas_l-P1" pos="-0.0647 0.0887 -0.0289"/>
      <site name="iliopsoas_l-P2" pos="-0.0238 -0.057 -0.0759"/>
      <site name="iliopsoas_l-P3" pos="-0.0288 -0.0805 -0.0816"/>
      <body name="femur_r" pos="-0.0707 -0.0661 0.0835">
        <joint name="hip_flexion_r" type="hinge" pos="0 0 0" axis="0 0 1" range="-2.0943951 2.0943951" limited="false"/>
        <inertial pos="0 -0.17 0" mass="9.3014" diaginertia="0.1339 0.0351 0.1412"/>
        <site name="glut_max_r-P3" pos="-0.0426 -0.053 0.0293"/>
        <site name="glut_max_r-P4" pos="-0.0156 -0.1016 0.0419"/>
        <site name="iliopsoas_r-P4" pos="0.0016 -0.0507 0.0038"/>
        <site name="iliopsoas_r-P5" pos="-0.0188 -0.0597 0.0104"/>
        <site name="vasti_r-P1" pos="0.029 -0.1924 0.031"/>
        <site name="vasti_r-P2" pos="0.0335 -0.2084 0.0285"/>
        <site name="vasti_r-P3" pos="0.0343 -0.403 0.0055"/>
        <site name="gastroc_r-P1" pos="-0.019 -0.3929 -0.0235"/>
        <site name="gastroc_r-P2" pos="-0.03 -0.4022 -0.0258"/>
        <body name="tibia_r" pos="0 0 0">
          <joint name="knee_r_translation1" type="slide" pos="0 0 0" axis="1 0 0" limited="false"/>
          <joint name="knee_r_translation2" type="slide" pos="0 0 0" axis="0 1 0" limited="false"/>
          <joint name="knee_angle_r" type="hinge" pos="0 0 0" axis="0 0 1" range="-2.0943951 0.17453293" limited="false"/>
          <inertial pos="0 -0.1867 0" mass="3.7075" diaginertia="0.0504 0.0051 0.0511"/>
          <site name="hamstrings_r-P2" pos="-0.0301 -0.036 0.02943"/>
          <site name="hamstrings_r-P3" pos="-0.0234 -0.0563 0.0343"/>
          <site name="vasti_r-P4" pos="0.0234582 0.0275151 0.0018"/>
          <site name="soleus_r-P1" pos="-0.0024 -0.1533 0.0071"/>
          <site name="tib_ant_r-P1" pos="0.0179 -0.1624 0.0115"/>
          <site name="tib_ant_r-P2" pos="0.0329 -0.3951 -0.0177"/>
          <body name="talus_r" pos="0 -0.43 0">
            <joint name="ankle_angle_r" type="hinge" pos="0 0 0" axis="0 0 1" range="-1.57079633 1.57079633" limited="false"/>
            <inertial pos="0 0 0" mass="0.1" diaginertia="0.001 0.001 0.001"/>
            <body name="calcn_r" pos="-0.04877 -0.04195 0.00792">
              <inertial pos="0.1 0.03 0" mass="1.25" diaginertia="0.0014 0.0039 0.0041"/>
              <geom name="r_heel" type="sphere" pos="0.01 0.02 -0.005" size="0.04" class="contact"/>
              <site name="gastroc_r-P3" pos="0 0.031 -0.0053"/>
              <site name="soleus_r-P2" pos="0 0.031 -0.0053"/>
              <site name="tib_ant_r-P3" pos="0.1166 0.0178 -0.0305"/>
              <body name="toes_r" pos="0.1788 -0.002 0.00108">
                <inertial pos="0.0346 0.006 -0.0175" mass="0.2166" diaginertia="0.0001 0.0002 0.0001"/>
                <geom name="r_toe" type="sphere" pos="0.04 0.02 0.014" size="0.04" class="contact"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="femur_l" pos="-0.0707 -0.0661 -0.0835">
        <joint name="hip_flexion_l" type="hinge" pos="0 0 0" axis="0 0 1" range="-2.0943951 2.0943951" limited="false"/>
        <inertial pos="0 -0.17 0" mass="9.3014" diaginertia="0.1339 0.0351 0.1412"/>
        <site name="glut_max_l-P3" pos="-0.0426 -0.053 -0.0293"/>
        <site name="glut_max_l-P4" pos="-0.0156 -0.1016 -0.0419"/>
        <site name="iliopsoas_l-P4" pos="0.0016 -0.0507 -0.0038"/>
        <site name="iliopsoas_l-P5" pos="-0.0188 -0.0597 -0.0104"/>
        <site name="vasti_l-P1" pos="0.029 -0.1924 -0.031"/>
        <site name="vasti_l-P2" pos="0.0335 -0.2084 -0.0285"/>
        <site name="vasti_l-P3" pos="0.0343 -0.403 -0.0055"/>
        <site name="gastroc_l-P1" pos="-0.019 -0.3929 0.0235"/>
        <site name="gastroc_l-P2" pos="-0.03 -0.4022 0.0258"/>
        <body name="tibia_l" pos="0 0 0">
          <joint name="knee_l_translation1" type="slide" pos="0 0 0" axis="1 0 0" limited="false"/>
          <joint name="knee_l_translation2" type="slide" pos="0 0 0" axis="0 1 0" limited="false"/>
          <joint name="knee_angle_l" type="hinge" pos="0 0 0" axis="0 0 1" range="-2.0943951 0.17453293" limited="false"/>
          <inertial pos="0 -0.1867 0" mass="3.7075" diaginertia="0.0504 0.0051 0.0511"/>
          <site name="hamstrings_l-P2" pos="-0.0301 -0.036 -0.02943"/>
          <site name="hamstrings_l-P3" pos="-0.0234 -0.0563 -0.0343"/>
          <site name="vasti_l-P4" pos="0.0234582 0.0275151 -0.0018"/>
          <site name="soleus_l-P1" pos="-0.0024 -0.1533 -0.0071"/>
          <site name="tib_ant_l-P1" pos="0.0179 -0.1624 -0.0115"/>
          <site name="tib_ant_l-P2" pos="0.0329 -0.3951 0.0177"/>
          <body name="talus_l" pos="0 -0.43 0">
            <joint name="ankle_angle_l" type="hinge" pos="0 0 0" axis="0 0 1" range="-1.04719755 1.04719755" limited="false"/>
            <inertial pos="0 0 0" mass="0.1" diaginertia="0.001 0.001 0.001"/>
            <body name="calcn_l" pos="-0.04877 -0.04195 -0.00792">
              <inertial pos="0.1 0.03 0" mass="1.25" diaginertia="0.0014 0.0039 0.0041"/>
              <geom name="l_heel" type="sphere" pos="0.01 0.02 0.005" size="0.04" class="contact"/>
              <site name="gastroc_l-P3" pos="0 0.031 0.0053"/>
              <site name="soleus_l-P2" pos="0 0.031 0.0053"/>
              <site name="tib_ant_l-P3" pos="0.1166 0.0178 0.0305"/>
              <body name="toes_l" pos="0.1788 -0.002 -0.00108">
                <inertial pos="0.0346 0.006 0.0175" mass="0.2166" diaginertia="0.0001 0.0002 0.0001"/>
                <geom name="l_toe" type="sphere" pos="0.04 0.02 -0.014" size="0.04" class="contact"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="torso" pos="-0.1007 0.0815 0">
        <inertial pos="-0.03 0.32 0" mass="34.2366" diaginertia="1.4745 0.7555 1.4314"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="hamstrings_r">
      <site site="hamstrings_r-P1"/>
      <site site="hamstrings_r-P2"/>
      <site site="hamstrings_r-P3"/>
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
      <site site="iliopsoas_r-P5"/>
    </spatial>
    <spatial name="vasti_r">
      <site site="vasti_r-P1"/>
      <site site="vasti_r-P2"/>
      <site site="vasti_r-P3"/>
      <site site="vasti_r-P4"/>
    </spatial>
    <spatial name="gastroc_r">
      <site site="gastroc_r-P1"/>
      <site site="gastroc_r-P2"/>
      <site site="gastroc_r-P3"/>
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
      <site site="iliopsoas_l-P5"/>
    </spatial>
    <spatial name="vasti_l">
      <site site="vasti_l-P1"/>
      <site site="vasti_l-P2"/>
      <site site="vasti_l-P3"/>
      <site site="vasti_l-P4"/>
    </spatial>
    <spatial name="gastroc_l">
      <site site="gastroc_l-P1"/>
      <site site="gastroc_l-P2"/>
      <site site="gastroc_l-P3"/>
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
    <general name="glut_max_r" tendon="glut_max_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="iliopsoas_r" tendon="iliopsoas_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="vasti_r" tendon="vasti_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="gastroc_r" tendon="gastroc_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="soleus_r" tendon="soleus_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="tib_ant_r" tendon="tib_ant_r" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="hamstrings_l" tendon="hamstrings_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="glut_max_l" tendon="glut_max_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="iliopsoas_l" tendon="iliopsoas_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="vasti_l" tendon="vasti_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="gastroc_l" tendon="gastroc_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="soleus_l" tendon="soleus_l" gainprm="-1" biastype="none" ctrllimited="false"/>
    <general name="tib_ant_l" tendon="tib_ant_l" gainprm="-1" biastype="none" ctrllimited="false"/>
  </actuator>
  <keyframe>
    <key name="default" qpos="-0.000925015 0.709164751 -0.435194554 1.32645023 0.004109989083 -0.4110552499 -1.3962634 0.549778714 1.32645024 0.004109989308 -0.4110552487 -1.39626333 0.549778714"/>
  </keyframe>
  <equality>
    <joint name="knee_r_translation1" joint1="knee_r_translation1" joint2="knee_angle_r" polycoef="-0.004383941504 -0.00769875587 0.006959204794 0.007538418342 0.001244588725" solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
    <joint name="knee_r_translation2" joint1="knee_r_translation2" joint2="knee_angle_r" polycoef="-0.3957770093 0.003316075426 -0.005290762104 0.001084138886 0.0006959801136" solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
    <joint name="knee_l_translation1" joint1="knee_l_translation1" joint2="knee_angle_l" polycoef="-0.004383941504 -0.00769875587 0.006959204794 0.007538418342 0.001244588725" solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
    <joint name="knee_l_translation2" joint1="knee_l_translation2" joint2="knee_angle_l" polycoef="-0.3957770093 0.003316075426 -0.005290762104 0.001084138886 0.0006959801136" solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>
  <custom>
    <text name="scone-py:format" data="1"/>
    <text name="scone-py:source" data="Human0914.osim"/>
    <text name="scone-py:joints" data="ground_pelvis pelvis hip_r femur_r knee_r tibia_r ankle_r talus_r subtalar_r calcn_r mtp_r toes_r hip_l femur_l knee_l tibia_l ankle_l talus_l subtalar_l calcn_l mtp_l toes_l back torso"/>
    <text name="scone-py:muscle_columns" data="max_isometric_force optimal_fiber_length tendon_slack_length pennation_angle max_contraction_velocity minimum_activation"/>
    <text name="scone-py:muscle_curves" data="millard2012"/>
    <numeric name="muscle:hamstrings_r" data="2700 0.109 0.326 0 10 0.01"/>
    <numeric name="muscle:glut_max_r" data="1944 0.147 0.127 0 10 0.01"/>
    <numeric name="muscle:iliopsoas_r" data="2342 0.1 0.16 0.13962634 10 0.01"/>
    <numeric name="muscle:vasti_r" data="5000 0.107 0.116 0.05235988 10 0.01"/>
    <numeric name="muscle:gastroc_r" data="2500 0.09 0.36 0.29670597 10 0.01"/>
    <numeric name="muscle:soleus_r" data="5137 0.05 0.25 0.43633231 10 0.01"/>
    <numeric name="muscle:tib_ant_r" data="3000 0.098 0.223 0.08726646 10 0.01"/>
    <numeric name="muscle:hamstrings_l" data="2700 0.109 0.326 0 10 0.01"/>
    <numeric name="muscle:glut_max_l" data="1944 0.147 0.127 0 10 0.01"/>
    <numeric name="muscle:iliopsoas_l" data="2342 0.1 0.16 0.13962634 10 0.01"/>
    <numeric name="muscle:vasti_l" data="5000 0.107 0.116 0.05235988 10 0.01"/>
    <numeric name="muscle:gastroc_l" data="2500 0.09 0.36 0.29670597 10 0.01"/>
    <numeric name="muscle:soleus_l" data="5137 0.05 0.25 0.43633231 10 0.01"/>
    <numeric name="muscle:tib_ant_l" data="3000 0.098 0.223 0.08726646 10 0.01"/>
    <text name="path_point:iliopsoas_r-P3" data="conditional hip_flexion_r"/>
    <numeric name="path_point:iliopsoas_r-P3" data="-1.5708 0.785398"/>
    <text name="path_point:vasti_r-P3" data="conditional knee_angle_r"/>
    <numeric name="path_point:vasti_r-P3" data="-2.61799 -1.42"/>
    <text name="path_point:vasti_r-P4" data="moving knee_angle_r"/>
    <numeric name="path_point:vasti_r-P4" data="17 -2.0944 -1.99997 -1.5708 -1.45752 -1.39626 -1.0472 -0.698132 -0.526391 -0.349066 -0.174533 0 0.00017453 0.00034907 0.0279253 0.0872665 0.174533 2.0944 0.0082733 0.0106866 0.0202042 0.022353 0.0234583 0.0292715 0.0349465 0.037871 0.0412569 0.0465287 0.0554632 0.0554735 0.0554837 0.0571717 0.061272 0.0684368 0.0648818 17 -2.0944 -1.99997 -1.5708 -1.45752 -1.39626 -1.0472 -0.698132 -0.526391 -0.349066 -0.174533 0 0.00017453 0.00034907 0.0279253 0.0872665 0.174533 2.0944 0.025599 0.0259487 0.0273124 0.0274796 0.0275151 0.0271363 0.0265737 0.0263073 0.0261187 0.0260129 0.0252923 0.0252911 0.0252898 0.0250526 0.0242191 0.0218288 -0.0685706 2 -2.0944 2.0944 0.0018 0.0018"/>
    <text name="path_point:gastroc_r-P2" data="conditional knee_angle_r"/>
    <numeric name="path_point:gastroc_r-P2" data="-0.785398 1.5708"/>
    <text name="path_point:iliopsoas_l-P3" data="conditional hip_flexion_l"/>
    <numeric name="path_point:iliopsoas_l-P3" data="-1.5708 0.785398"/>
    <text name="path_point:vasti_l-P3" data="conditional knee_angle_l"/>
    <numeric name="path_point:vasti_l-P3" data="-2.61799 -1.42"/>
    <text name="path_point:vasti_l-P4" data="moving knee_angle_l"/>
    <numeric name="path_point:vasti_l-P4" data="17 -2.0944 -1.99997 -1.5708 -1.45752 -1.39626 -1.0472 -0.698132 -0.526391 -0.349066 -0.174533 0 0.00017453 0.00034907 0.0279253 0.0872665 0.174533 2.0944 0.0082733 0.0106866 0.0202042 0.022353 0.0234583 0.0292715 0.0349465 0.037871 0.0412569 0.0465287 0.0554632 0.0554735 0.0554837 0.0571717 0.061272 0.0684368 0.0648818 17 -2.0944 -1.99997 -1.5708 -1.45752 -1.39626 -1.0472 -0.698132 -0.526391 -0.349066 -0.174533 0 0.00017453 0.00034907 0.0279253 0.0872665 0.174533 2.0944 0.025599 0.0259487 0.0273124 0.0274796 0.0275151 0.0271363 0.0265737 0.0263073 0.0261187 0.0260129 0.0252923 0.0252911 0.0252898 0.0250526 0.0242191 0.0218288 -0.0685706 2 -2.0944 2.0944 -0.0018 -0.0018"/>
    <text name="path_point:gastroc_l-P2" data="conditional knee_angle_l"/>
    <numeric name="path_point:gastroc_l-P2" data="-0.785398 1.5708"/>
    <text name="scone-py:hunt_crossley_columns" data="stiffness dissipation static_friction dynamic_friction viscous_friction transition_velocity"/>
    <text name="hunt_crossley:foot_r" data="platform r_heel r_toe"/>
    <numeric name="hunt_crossley:foot_r" data="2000000 1 0.9 0.8 0.6 0.1"/>
    <text name="hunt_crossley:foot_l" data="platform l_heel l_toe"/>
    <numeric name="hunt_crossley:foot_l" data="2000000 1 0.9 0.8 0.6 0.1"/>
    <text name="scone-py:limit_force_columns" data="upper_limit upper_stiffness lower_limit lower_stiffness damping transition"/>
    <text name="limit_force:KneeLimit_r" data="knee_angle_r"/>
    <numeric name="limit_force:KneeLimit_r" data="-5 2 -120 2 0.2 0.01"/>
    <text name="limit_force:KneeLimit_l" data="knee_angle_l"/>
    <numeric name="limit_force:KneeLimit_l" data="-5 2 -120 2 0.2 0.01"/>
  </custom>
</mujoco>
