<!--
Unitree Go2 for the JumpER stack: our own MJCF, written from the parameters of the MuJoCo Menagerie Go2
model (unitree_go2/go2.xml: link masses, inertias, joint axes and ranges, joint damping/armature/frictionloss,
foot spheres, motor torque limits), which is distributed under Unitree's BSD-3-Clause licence:

Copyright (c) 2016-2022 HangZhou YuShu TECHNOLOGY CO.,LTD. ("Unitree Robotics")
All rights reserved.

Redistribution and use in source and binary forms, with or without
modification, are permitted provided that the following conditions are met:

* Redistributions of source code must retain the above copyright notice, this
  list of conditions and the following disclaimer.

* Redistributions in binary form must reproduce the above copyright notice,
  this list of conditions and the following disclaimer in the documentation
  and/or other materials provided with the distribution.

* Neither the name of the copyright holder nor the names of its
  contributors may be used to endorse or promote products derived from
  this software without specific prior written permission.

THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS"
AND ANY EXPRESS OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE
IMPLIED WARRANTIES OF MERCHANTABILITY AND FITNESS FOR A PARTICULAR PURPOSE ARE
DISCLAIMED. IN NO EVENT SHALL THE COPYRIGHT HOLDER OR CONTRIBUTORS BE LIABLE
FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL, EXEMPLARY, OR CONSEQUENTIAL
DAMAGES (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF SUBSTITUTE GOODS OR
SERVICES; LOSS OF USE, DATA, OR PROFITS; OR BUSINESS INTERRUPTION) HOWEVER
CAUSED AND ON ANY THEORY OF LIABILITY, WHETHER IN CONTRACT, STRICT LIABILITY,
OR TORT (INCLUDING NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT OF THE USE
OF THIS SOFTWARE, EVEN IF ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.

What differs from the Menagerie model, and why:
- Meshes are unavailable offline: visual geoms are primitives (group 2, no collision, no mass: every body has an
  explicit <inertial>, so geoms never contribute inertia).
- Collision geoms are lean: base box + head sphere (the head cylinder was dropped: it lies above the sphere, inside
  the same envelope, and only matters upside down, which ends an episode anyway); hip cylinder; one capsule per thigh
  (for the box) and per calf (for the two calf cylinders); foot spheres r 0.022. The robot does not collide with
  itself (contype 1 / conaffinity 0 on the robot, the floor and terrains have conaffinity 1): self-contact between
  legs is rare for this gait and every pair would cost collision tests on every step.
- Actuation: per joint a `general` PD actuator (ctrl = q target, force kp (q* - q) - kd qdot) and a `motor`
  feed-forward actuator (ctrl = tau_ff + kd dq*), and the joint's actuatorfrcrange clamps their sum to the motor
  limit (23.7 / 23.7 / 45.43 Nm). jumper_sim.model.build_model overwrites kp/kd and the solver options from
  PhysicsConfig; the values here only make the file usable on its own.
- Geom margin 0 (Menagerie: 0.001): with a margin MuJoCo reports contacts before the geoms touch, and the
  contact sensors' `found` flags (termination) should mean a real touch.
- Solver: pyramidal cones, impratio 1 and foot condim 3 instead of Menagerie's elliptic / impratio 100 / condim 6:
  faster and stable at the 4 ms training timestep (bench/bench_sim.py; jumper_sim.config.PhysicsConfig says more).
- Bodies are ordered FR, FL, RR, RL (Unitree SDK motor order), so qpos/qvel follow the contract joint order; code
  still resolves every index by name (jumper_sim.robot).
- Contact sensors: per foot (found + net force) and one `found` sensor per forbidden collision geom, so that
  termination checks read sensordata instead of scanning mjData.contact in Python.
-->
<mujoco model="go2">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.004" integrator="implicitfast" cone="pyramidal" iterations="10" ls_iterations="6"/>

  <default>
    <default class="go2">
      <geom friction="0.6" margin="0" condim="1"/>
      <joint axis="0 1 0" damping="2" armature="0.01" frictionloss="0.2"/>
      <default class="hip_joint">
        <joint axis="1 0 0" range="-1.0472 1.0472" actuatorfrcrange="-23.7 23.7"/>
      </default>
      <default class="front_thigh">
        <joint range="-1.5708 3.4907" actuatorfrcrange="-23.7 23.7"/>
      </default>
      <default class="rear_thigh">
        <joint range="-0.5236 4.5379" actuatorfrcrange="-23.7 23.7"/>
      </default>
      <default class="calf_joint">
        <joint range="-2.7227 -0.83776" actuatorfrcrange="-45.43 45.43"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom group="3" contype="1" conaffinity="0"/>
        <default class="foot">
          <geom type="sphere" size="0.022" pos="-0.002 0 -0.213" priority="1" solimp="0.015 1 0.031" condim="3"
            friction="0.8 0.02 0.01"/>
        </default>
      </default>
      <site group="4"/>
    </default>
    <default class="pd">
      <general gaintype="fixed" biastype="affine" gainprm="35" biasprm="0 -35 -0.5"/>
    </default>
    <default class="ff">
      <motor gear="1"/>
    </default>
  </default>

  <asset>
    <material name="metal" rgba=".9 .95 .95 1"/>
    <material name="black" rgba=".1 .1 .1 1"/>
    <material name="white" rgba="1 1 1 1"/>
    <material name="gray" rgba="0.671705 0.692426 0.774270 1"/>
  </asset>

  <worldbody>
    <body name="base" pos="0 0 0.27" childclass="go2">
      <inertial pos="0.021112 0 -0.005366" quat="-0.000543471 0.713435 -0.00173769 0.700719" mass="6.921"
        diaginertia="0.107027 0.0980771 0.0244531"/>
      <freejoint name="root"/>
      <geom name="base_vis" class="visual" type="box" size="0.19 0.047 0.057" material="black"/>
      <geom name="head_vis" class="visual" type="sphere" size="0.047" pos="0.293 0 -0.03" material="white"/>
      <geom name="base_col" class="collision" type="box" size="0.1881 0.04675 0.057"/>
      <geom name="head_col" class="collision" type="sphere" size="0.047" pos="0.293 0 -0.06"/>
      <site name="imu" pos="-0.02557 0 0.04232" size="0.01"/>
      <body name="FR_hip" pos="0.1934 -0.0465 0">
        <inertial pos="-0.0054 -0.00194 -0.000105" quat="0.498237 0.505462 0.499245 0.497014" mass="0.678"
          diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="FR_hip_joint" class="hip_joint"/>
        <geom name="FR_hip_vis" class="visual" type="cylinder" size="0.045 0.03" pos="0 -0.030 0" quat="1 1 0 0" material="metal"/>
        <geom name="FR_hip_col" class="collision" type="cylinder" size="0.046 0.02" pos="0 -0.08 0" quat="1 1 0 0"/>
        <body name="FR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" quat="0.551623 -0.0200632 0.0847635 0.829533" mass="1.152"
            diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="FR_thigh_joint" class="front_thigh"/>
          <geom name="FR_thigh_vis" class="visual" type="box" size="0.017 0.0125 0.1065" pos="0 0 -0.1065" material="gray"/>
          <geom name="FR_thigh_col" class="collision" type="capsule" size="0.016" fromto="0 0 -0.016 0 0 -0.197"/>
          <body name="FR_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 0.000622121 -0.141417" quat="0.703508 -0.00450087 0.00154099 0.710672" mass="0.241352"
              diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="FR_calf_joint" class="calf_joint"/>
            <geom name="FR_calf_vis" class="visual" type="capsule" size="0.012" fromto="0.004 0 -0.004 0.02 0 -0.17" material="black"/>
            <geom name="FR_calf_col" class="collision" type="capsule" size="0.013" fromto="0.002 0 -0.006 0.02 0 -0.16"/>
            <geom name="FR" class="foot"/>
            <site name="FR_foot" pos="-0.002 0 -0.213" size="0.005"/>
          </body>
        </body>
      </body>
      <body name="FL_hip" pos="0.1934 0.0465 0">
        <inertial pos="-0.0054 0.00194 -0.000105" quat="0.497014 0.499245 0.505462 0.498237" mass="0.678"
          diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="FL_hip_joint" class="hip_joint"/>
        <geom name="FL_hip_vis" class="visual" type="cylinder" size="0.045 0.03" pos="0 0.030 0" quat="1 1 0 0" material="metal"/>
        <geom name="FL_hip_col" class="collision" type="cylinder" size="0.046 0.02" pos="0 0.08 0" quat="1 1 0 0"/>
        <body name="FL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" quat="0.829533 0.0847635 -0.0200632 0.551623" mass="1.152"
            diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="FL_thigh_joint" class="front_thigh"/>
          <geom name="FL_thigh_vis" class="visual" type="box" size="0.017 0.0125 0.1065" pos="0 0 -0.1065" material="gray"/>
          <geom name="FL_thigh_col" class="collision" type="capsule" size="0.016" fromto="0 0 -0.016 0 0 -0.197"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 -0.000622121 -0.141417" quat="0.710672 0.00154099 -0.00450087 0.703508" mass="0.241352"
              diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="FL_calf_joint" class="calf_joint"/>
            <geom name="FL_calf_vis" class="visual" type="capsule" size="0.012" fromto="0.004 0 -0.004 0.02 0 -0.17" material="black"/>
            <geom name="FL_calf_col" class="collision" type="capsule" size="0.013" fromto="0.002 0 -0.006 0.02 0 -0.16"/>
            <geom name="FL" class="foot"/>
            <site name="FL_foot" pos="-0.002 0 -0.213" size="0.005"/>
          </body>
        </body>
      </body>
      <body name="RR_hip" pos="-0.1934 -0.0465 0">
        <inertial pos="0.0054 -0.00194 -0.000105" quat="0.499245 0.497014 0.498237 0.505462" mass="0.678"
          diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="RR_hip_joint" class="hip_joint"/>
        <geom name="RR_hip_vis" class="visual" type="cylinder" size="0.045 0.03" pos="0 -0.030 0" quat="1 1 0 0" material="metal"/>
        <geom name="RR_hip_col" class="collision" type="cylinder" size="0.046 0.02" pos="0 -0.08 0" quat="1 1 0 0"/>
        <body name="RR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" quat="0.551623 -0.0200632 0.0847635 0.829533" mass="1.152"
            diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="RR_thigh_joint" class="rear_thigh"/>
          <geom name="RR_thigh_vis" class="visual" type="box" size="0.017 0.0125 0.1065" pos="0 0 -0.1065" material="gray"/>
          <geom name="RR_thigh_col" class="collision" type="capsule" size="0.016" fromto="0 0 -0.016 0 0 -0.197"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 0.000622121 -0.141417" quat="0.703508 -0.00450087 0.00154099 0.710672" mass="0.241352"
              diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="RR_calf_joint" class="calf_joint"/>
            <geom name="RR_calf_vis" class="visual" type="capsule" size="0.012" fromto="0.004 0 -0.004 0.02 0 -0.17" material="black"/>
            <geom name="RR_calf_col" class="collision" type="capsule" size="0.013" fromto="0.002 0 -0.006 0.02 0 -0.16"/>
            <geom name="RR" class="foot"/>
            <site name="RR_foot" pos="-0.002 0 -0.213" size="0.005"/>
          </body>
        </body>
      </body>
      <body name="RL_hip" pos="-0.1934 0.0465 0">
        <inertial pos="0.0054 0.00194 -0.000105" quat="0.505462 0.498237 0.497014 0.499245" mass="0.678"
          diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="RL_hip_joint" class="hip_joint"/>
        <geom name="RL_hip_vis" class="visual" type="cylinder" size="0.045 0.03" pos="0 0.030 0" quat="1 1 0 0" material="metal"/>
        <geom name="RL_hip_col" class="collision" type="cylinder" size="0.046 0.02" pos="0 0.08 0" quat="1 1 0 0"/>
        <body name="RL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" quat="0.829533 0.0847635 -0.0200632 0.551623" mass="1.152"
            diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="RL_thigh_joint" class="rear_thigh"/>
          <geom name="RL_thigh_vis" class="visual" type="box" size="0.017 0.0125 0.1065" pos="0 0 -0.1065" material="gray"/>
          <geom name="RL_thigh_col" class="collision" type="capsule" size="0.016" fromto="0 0 -0.016 0 0 -0.197"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 -0.000622121 -0.141417" quat="0.710672 0.00154099 -0.00450087 0.703508" mass="0.241352"
              diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="RL_calf_joint" class="calf_joint"/>
            <geom name="RL_calf_vis" class="visual" type="capsule" size="0.012" fromto="0.004 0 -0.004 0.02 0 -0.17" material="black"/>
            <geom name="RL_calf_col" class="collision" type="capsule" size="0.013" fromto="0.002 0 -0.006 0.02 0 -0.16"/>
            <geom name="RL" class="foot"/>
            <site name="RL_foot" pos="-0.002 0 -0.213" size="0.005"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="FR_hip_pd" joint="FR_hip_joint" class="pd"/>
    <general name="FR_thigh_pd" joint="FR_thigh_joint" class="pd"/>
    <general name="FR_calf_pd" joint="FR_calf_joint" class="pd"/>
    <general name="FL_hip_pd" joint="FL_hip_joint" class="pd"/>
    <general name="FL_thigh_pd" joint="FL_thigh_joint" class="pd"/>
    <general name="FL_calf_pd" joint="FL_calf_joint" class="pd"/>
    <general name="RR_hip_pd" joint="RR_hip_joint" class="pd"/>
    <general name="RR_thigh_pd" joint="RR_thigh_joint" class="pd"/>
    <general name="RR_calf_pd" joint="RR_calf_joint" class="pd"/>
    <general name="RL_hip_pd" joint="RL_hip_joint" class="pd"/>
    <general name="RL_thigh_pd" joint="RL_thigh_joint" class="pd"/>
    <general name="RL_calf_pd" joint="RL_calf_joint" class="pd"/>
    <motor name="FR_hip_ff" joint="FR_hip_joint" class="ff"/>
    <motor name="FR_thigh_ff" joint="FR_thigh_joint" class="ff"/>
    <motor name="FR_calf_ff" joint="FR_calf_joint" class="ff"/>
    <motor name="FL_hip_ff" joint="FL_hip_joint" class="ff"/>
    <motor name="FL_thigh_ff" joint="FL_thigh_joint" class="ff"/>
    <motor name="FL_calf_ff" joint="FL_calf_joint" class="ff"/>
    <motor name="RR_hip_ff" joint="RR_hip_joint" class="ff"/>
    <motor name="RR_thigh_ff" joint="RR_thigh_joint" class="ff"/>
    <motor name="RR_calf_ff" joint="RR_calf_joint" class="ff"/>
    <motor name="RL_hip_ff" joint="RL_hip_joint" class="ff"/>
    <motor name="RL_thigh_ff" joint="RL_thigh_joint" class="ff"/>
    <motor name="RL_calf_ff" joint="RL_calf_joint" class="ff"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <jointactuatorfrc name="FR_hip_torque" joint="FR_hip_joint"/>
    <jointactuatorfrc name="FR_thigh_torque" joint="FR_thigh_joint"/>
    <jointactuatorfrc name="FR_calf_torque" joint="FR_calf_joint"/>
    <jointactuatorfrc name="FL_hip_torque" joint="FL_hip_joint"/>
    <jointactuatorfrc name="FL_thigh_torque" joint="FL_thigh_joint"/>
    <jointactuatorfrc name="FL_calf_torque" joint="FL_calf_joint"/>
    <jointactuatorfrc name="RR_hip_torque" joint="RR_hip_joint"/>
    <jointactuatorfrc name="RR_thigh_torque" joint="RR_thigh_joint"/>
    <jointactuatorfrc name="RR_calf_torque" joint="RR_calf_joint"/>
    <jointactuatorfrc name="RL_hip_torque" joint="RL_hip_joint"/>
    <jointactuatorfrc name="RL_thigh_torque" joint="RL_thigh_joint"/>
    <jointactuatorfrc name="RL_calf_torque" joint="RL_calf_joint"/>
    <contact name="FR_foot_contact" geom1="FR" data="found force" reduce="netforce"/>
    <contact name="FL_foot_contact" geom1="FL" data="found force" reduce="netforce"/>
    <contact name="RR_foot_contact" geom1="RR" data="found force" reduce="netforce"/>
    <contact name="RL_foot_contact" geom1="RL" data="found force" reduce="netforce"/>
    <framepos name="FR_foot_pos" objtype="site" objname="FR_foot"/>
    <framepos name="FL_foot_pos" objtype="site" objname="FL_foot"/>
    <framepos name="RR_foot_pos" objtype="site" objname="RR_foot"/>
    <framepos name="RL_foot_pos" objtype="site" objname="RL_foot"/>
    <contact name="base_touch" body1="base" data="found" num="1"/>
    <contact name="FR_hip_touch" geom1="FR_hip_col" data="found" num="1"/>
    <contact name="FR_thigh_touch" geom1="FR_thigh_col" data="found" num="1"/>
    <contact name="FR_calf_touch" geom1="FR_calf_col" data="found" num="1"/>
    <contact name="FL_hip_touch" geom1="FL_hip_col" data="found" num="1"/>
    <contact name="FL_thigh_touch" geom1="FL_thigh_col" data="found" num="1"/>
    <contact name="FL_calf_touch" geom1="FL_calf_col" data="found" num="1"/>
    <contact name="RR_hip_touch" geom1="RR_hip_col" data="found" num="1"/>
    <contact name="RR_thigh_touch" geom1="RR_thigh_col" data="found" num="1"/>
    <contact name="RR_calf_touch" geom1="RR_calf_col" data="found" num="1"/>
    <contact name="RL_hip_touch" geom1="RL_hip_col" data="found" num="1"/>
    <contact name="RL_thigh_touch" geom1="RL_thigh_col" data="found" num="1"/>
    <contact name="RL_calf_touch" geom1="RL_calf_col" data="found" num="1"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0.27 1 0 0 0 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8" ctrl="0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8 0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
