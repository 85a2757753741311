/**
 * @file
 * @brief MJCF text of the Walker2d robot (Gymnasium Walker2d-v4 morphology).
 *
 * A planar biped: a capsule torso on three root joints (x slide, z slide, pitch hinge) and
 * two legs of thigh, leg and foot, six motors of gear 100. Written in local coordinates;
 * geometry, density 1000, joint ranges, frictions (0.9 on the right foot, 1.9 on the left
 * foot, as in v4) and the 0.002 s RK4 time step follow the Gymnasium v4 model (Erez, Tassa
 * and Todorov, 2011, "Infinite-horizon model predictive control for periodic tasks with
 * contacts", RSS; Brockman et al., 2016, arXiv:1606.01540).
 *
 * The z slide has reference 1.25, so qpos[1] is the torso's height above the floor.
 */
#pragma once

#include <string_view>

namespace miqd::env::mujoco::models {

/// @brief The Walker2d MJCF document (world geom 0 is the floor; 6 actuators).
inline constexpr std::string_view walker2d_xml = R"mjcf(<mujoco model="walker2d">
  <compiler angle="degree" coordinate="local" inertiafromgeom="true"/>
  <option timestep="0.002" integrator="RK4"/>
  <default>
    <joint limited="true" armature="0.01" damping="0.1"/>
    <geom contype="1" conaffinity="0" condim="3" density="1000" friction="0.7 0.1 0.1"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" pos="0 0 0" size="40 40 40" conaffinity="1" condim="3"/>
    <body name="torso" pos="0 0 1.25">
      <joint name="rootx" type="slide" axis="1 0 0" pos="0 0 0" limited="false" armature="0" damping="0"/>
      <joint name="rootz" type="slide" axis="0 0 1" pos="0 0 0" ref="1.25" limited="false" armature="0" damping="0"/>
      <joint name="rooty" type="hinge" axis="0 1 0" pos="0 0 0" limited="false" armature="0" damping="0"/>
      <geom name="torso_geom" type="capsule" pos="0 0 0" size="0.05 0.2" friction="0.9"/>
      <body name="thigh" pos="0 0 -0.2">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_geom" type="capsule" pos="0 0 -0.225" size="0.05 0.225" friction="0.9"/>
        <body name="leg" pos="0 0 -0.7">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" pos="0 0 0.25" range="-150 0"/>
          <geom name="leg_geom" type="capsule" pos="0 0 0" size="0.04 0.25" friction="0.9"/>
          <body name="foot" pos="0.2 0 -0.35">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" pos="-0.2 0 0.1" range="-45 45"/>
            <geom name="foot_geom" type="capsule" pos="-0.1 0 0.1" quat="0.70710678118654757 0 -0.70710678118654757 0" size="0.06 0.1" friction="0.9"/>
          </body>
        </body>
      </body>
      <body name="thigh_left" pos="0 0 -0.2">
        <joint name="thigh_left_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_left_geom" type="capsule" pos="0 0 -0.225" size="0.05 0.225" friction="0.9"/>
        <body name="leg_left" pos="0 0 -0.7">
          <joint name="leg_left_joint" type="hinge" axis="0 -1 0" pos="0 0 0.25" range="-150 0"/>
          <geom name="leg_left_geom" type="capsule" pos="0 0 0" size="0.04 0.25" friction="0.9"/>
          <body name="foot_left" pos="0.2 0 -0.35">
            <joint name="foot_left_joint" type="hinge" axis="0 -1 0" pos="-0.2 0 0.1" range="-45 45"/>
            <geom name="foot_left_geom" type="capsule" pos="-0.1 0 0.1" quat="0.70710678118654757 0 -0.70710678118654757 0" size="0.06 0.1" friction="1.9"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="thigh_joint" gear="100"/>
    <motor joint="leg_joint" gear="100"/>
    <motor joint="foot_joint" gear="100"/>
    <motor joint="thigh_left_joint" gear="100"/>
    <motor joint="leg_left_joint" gear="100"/>
    <motor joint="foot_left_joint" gear="100"/>
  </actuator>
</mujoco>
)mjcf";

}  // namespace miqd::env::mujoco::models
