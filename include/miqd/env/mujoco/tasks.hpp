/**
 * @file
 * @brief The robots and agent partitions of the Multi-Agent MuJoCo tasks (data only).
 *
 * Each robot is described by the Gymnasium v4 reward, health and reset parameters and by
 * MaMuJoCo's joint graph: one node per actuated joint, hyperedges joining joints that are
 * mechanically adjacent, and the bodies whose rows a node contributes to observations.
 * A task is a robot plus a partition of its nodes into agents.
 *
 * Sources: Brockman et al., 2016, "OpenAI Gym", arXiv:1606.01540 (the `*-v4` reward and
 * reset definitions, as maintained in Gymnasium); Peng et al., 2021, "FACMAC: Factored
 * multi-agent centralised policy gradients", NeurIPS (Multi-Agent MuJoCo partitions and
 * joint graphs, as maintained in Gymnasium-Robotics).
 */
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include <miqd/env/mujoco/models/ant.hpp>
#include <miqd/env/mujoco/models/half_cheetah.hpp>
#include <miqd/env/mujoco/models/humanoid.hpp>
#include <miqd/env/mujoco/models/walker2d.hpp>

namespace miqd::env::mujoco {

/// @brief The four robots of the MaMuJoCo tasks.
enum class Robot {
  half_cheetah,  ///< planar runner, 6 actuators, never terminates
  ant,           ///< quadruped on a free joint, 8 actuators
  walker2d,      ///< planar biped, 6 actuators
  humanoid,      ///< 3D biped, 17 actuators
};

/// @brief The names make_task() accepts, in a fixed order.
inline constexpr std::array<std::string_view, 6> task_name_list = {
    "halfcheetah-2x3", "halfcheetah-6x1", "ant-2x4", "ant-4x2", "walker2d-2x3", "humanoid-9x8"};

namespace detail {

/// Observation categories of MaMuJoCo: which mjData array an entry is read from.
enum class Category : unsigned char { qpos, qvel, cinert, cvel, qfrc_actuator, cfrc_ext };

/// How the forward progress of a robot is measured.
enum class Progress : unsigned char {
  qpos0,        ///< qpos[0] (the x slide of planar robots)
  torso_xpos,   ///< d->xpos of the "torso" body (Ant-v4)
  mass_centre,  ///< mass-weighted mean of d->xipos over all bodies (Humanoid-v4)
};

/// The health test of the robot (Gymnasium v4 `is_healthy`).
enum class Health : unsigned char {
  always,           ///< HalfCheetah: never unhealthy
  finite_z_closed,  ///< Ant: qpos, qvel finite and lo <= qpos[2] <= hi
  z1_angle_open,    ///< Walker2d: lo < qpos[1] < hi and alo < qpos[2] < ahi
  z2_open,          ///< Humanoid: lo < qpos[2] < hi
};

/// One actuated joint of the joint graph.
struct NodeSpec {
  std::string joint;        ///< joint name in the model; also the node's sort label
  std::vector<int> bodies;  ///< bodies whose cinert/cvel/cfrc_ext rows the node reports
};

/// Everything about one robot that does not depend on the partition.
struct RobotSpec {
  Robot robot = Robot::half_cheetah;       ///< which robot
  std::string_view xml;                    ///< built-in MJCF text
  std::string_view file_name;              ///< virtual file name for error messages
  int frame_skip = 1;                      ///< physics steps per control step
  double forward_weight = 1.0;             ///< weight of the forward velocity term
  double ctrl_cost_weight = 0.0;           ///< weight of the sum of squared controls
  double healthy_reward = 0.0;             ///< paid on every step (v4: also the terminal one)
  /// The lowest per-step reward the robot is expected to give (env::lowest_step_reward):
  /// QDax's per-robot reward offsets negated (HalfCheetah 9.231, Ant 3.24, Walker2d 1.413,
  /// Humanoid 0), the QD-score's offset per step and DCG-ME's reward offset.
  double lowest_step_reward = 0.0;
  Progress progress = Progress::qpos0;     ///< how x progress is read
  Health health = Health::always;          ///< which health test
  double z_lo = 0.0;                       ///< lower end of the healthy height range
  double z_hi = 0.0;                       ///< upper end of the healthy height range
  double angle_lo = 0.0;                   ///< lower end of the healthy pitch range (Walker2d)
  double angle_hi = 0.0;                   ///< upper end of the healthy pitch range (Walker2d)
  double reset_noise = 0.0;                ///< default reset noise scale
  bool qvel_noise_normal = false;          ///< qvel noise s*N(0,1) (else U(-s, s))
  int state_qpos_skip = 0;                 ///< leading qpos entries left out of the state
  double state_qvel_clip = 0.0;            ///< clip bound of qvel in the state (0 = none)
  bool state_body_rows = false;            ///< state adds cinert, cvel, qfrc_actuator, cfrc_ext
  std::vector<Category> local_categories;  ///< depth-0 categories, in emission order
  float body_clip = 0.0f;                  ///< clip bound of body rows in observations (0 = none)
  std::vector<int> global_qpos;            ///< qpos entries every agent observes (root)
  std::vector<int> global_qvel;            ///< qvel entries every agent observes (root)
  std::vector<NodeSpec> nodes;             ///< actuated joints
  std::vector<std::vector<std::string>> hyperedges;  ///< groups of adjacent joints
  std::vector<std::vector<std::string>> feet;        ///< geoms of each foot, by name
  std::vector<std::string> foot_names;               ///< one label per foot
  std::string floor_geom;                            ///< name of the ground geom
};

/// A task: a robot and its partition into agents (joint names in local action order).
struct TaskSpec {
  RobotSpec robot;                               ///< the robot
  std::vector<std::vector<std::string>> agents;  ///< joints of each agent
};

/// HalfCheetah-v4 with MaMuJoCo's chain graph bfoot-bshin-bthigh-fthigh-fshin-ffoot.
inline RobotSpec half_cheetah_spec() {
  using C = Category;
  RobotSpec s{};
  s.robot = Robot::half_cheetah;
  s.xml = models::half_cheetah_xml;
  s.file_name = "half_cheetah.xml";
  s.frame_skip = 5;
  s.forward_weight = 1.0;
  s.ctrl_cost_weight = 0.1;
  s.healthy_reward = 0.0;
  s.progress = Progress::qpos0;
  s.health = Health::always;
  s.reset_noise = 0.1;
  s.qvel_noise_normal = true;
  s.state_qpos_skip = 1;
  s.local_categories = {C::qpos, C::qvel};
  s.global_qpos = {1, 2};
  s.global_qvel = {0, 1, 2};
  s.nodes = {{"bthigh", {}}, {"bshin", {}}, {"bfoot", {}},
             {"fthigh", {}}, {"fshin", {}}, {"ffoot", {}}};
  s.hyperedges = {{"bfoot", "bshin"},
                  {"bshin", "bthigh"},
                  {"bthigh", "fthigh"},
                  {"fthigh", "fshin"},
                  {"fshin", "ffoot"}};
  s.feet = {{"bfoot"}, {"ffoot"}};
  s.foot_names = {"bfoot", "ffoot"};
  s.floor_geom = "floor";
  s.lowest_step_reward = -9.231;
  return s;
}

/// Ant-v4 (no contact forces in reward or state); the four hips form one hyperedge.
inline RobotSpec ant_spec() {
  using C = Category;
  RobotSpec s{};
  s.robot = Robot::ant;
  s.xml = models::ant_xml;
  s.file_name = "ant.xml";
  s.frame_skip = 5;
  s.forward_weight = 1.0;
  s.ctrl_cost_weight = 0.5;
  s.healthy_reward = 1.0;
  s.progress = Progress::torso_xpos;
  s.health = Health::finite_z_closed;
  s.z_lo = 0.2;
  s.z_hi = 1.0;
  s.reset_noise = 0.1;
  s.qvel_noise_normal = true;
  s.state_qpos_skip = 2;
  s.local_categories = {C::qpos, C::qvel, C::cfrc_ext};
  s.body_clip = 1.0f;  // MaMuJoCo clips the Ant's contact forces to [-1, 1]
  s.global_qpos = {2, 3, 4, 5, 6};
  s.global_qvel = {0, 1, 2, 3, 4, 5};
  s.nodes = {{"hip_1", {1, 2}},      {"ankle_1", {2, 3, 4}},   {"hip_2", {1, 5}},
             {"ankle_2", {5, 6, 7}}, {"hip_3", {1, 8}},        {"ankle_3", {8, 9, 10}},
             {"hip_4", {1, 11}},     {"ankle_4", {11, 12, 13}}};
  s.hyperedges = {{"hip_1", "ankle_1"},
                  {"hip_2", "ankle_2"},
                  {"hip_3", "ankle_3"},
                  {"hip_4", "ankle_4"},
                  {"hip_1", "hip_2", "hip_3", "hip_4"}};
  s.feet = {{"left_ankle_geom"}, {"right_ankle_geom"}, {"third_ankle_geom"}, {"fourth_ankle_geom"}};
  s.foot_names = {"leg_1", "leg_2", "leg_3", "leg_4"};
  s.floor_geom = "floor";
  s.lowest_step_reward = -3.24;
  return s;
}

/// Walker2d-v4; the two thighs are joined by a hyperedge.
inline RobotSpec walker2d_spec() {
  using C = Category;
  RobotSpec s{};
  s.robot = Robot::walker2d;
  s.xml = models::walker2d_xml;
  s.file_name = "walker2d.xml";
  s.frame_skip = 4;
  s.forward_weight = 1.0;
  s.ctrl_cost_weight = 1e-3;
  s.healthy_reward = 1.0;
  s.progress = Progress::qpos0;
  s.health = Health::z1_angle_open;
  s.z_lo = 0.8;
  s.z_hi = 2.0;
  s.angle_lo = -1.0;
  s.angle_hi = 1.0;
  s.reset_noise = 5e-3;
  s.qvel_noise_normal = false;
  s.state_qpos_skip = 1;
  s.state_qvel_clip = 10.0;
  s.local_categories = {C::qpos, C::qvel};
  s.global_qpos = {1, 2};
  s.global_qvel = {0, 1, 2};
  s.nodes = {{"thigh_joint", {}},      {"leg_joint", {}},      {"foot_joint", {}},
             {"thigh_left_joint", {}}, {"leg_left_joint", {}}, {"foot_left_joint", {}}};
  s.hyperedges = {{"foot_joint", "leg_joint"},
                  {"leg_joint", "thigh_joint"},
                  {"foot_left_joint", "leg_left_joint"},
                  {"leg_left_joint", "thigh_left_joint"},
                  {"thigh_joint", "thigh_left_joint"}};
  s.feet = {{"foot_geom"}, {"foot_left_geom"}};
  s.foot_names = {"foot", "foot_left"};
  s.floor_geom = "floor";
  s.lowest_step_reward = -1.413;
  return s;
}

/// Humanoid-v4 (no contact cost, as in the v4 code); nodes carry their body rows.
///
/// Nodes read the qpos/qvel of the joint they are named after. (Gymnasium-Robotics reads
/// abdomen_z's entries for its "abdomen_y" node and vice versa; both nodes belong to the
/// same agent, so only the order of two entries in agent 0's observation differs.)
inline RobotSpec humanoid_spec() {
  using C = Category;
  const std::vector<std::string> abd = {"abdomen_x", "abdomen_y", "abdomen_z"};
  const std::vector<std::string> rhip = {"right_hip_x", "right_hip_y", "right_hip_z"};
  const std::vector<std::string> lhip = {"left_hip_x", "left_hip_y", "left_hip_z"};
  auto join = [](std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  };
  RobotSpec s{};
  s.robot = Robot::humanoid;
  s.xml = models::humanoid_xml;
  s.file_name = "humanoid.xml";
  s.frame_skip = 5;
  s.forward_weight = 1.25;
  s.ctrl_cost_weight = 0.1;
  s.healthy_reward = 5.0;
  s.progress = Progress::mass_centre;
  s.health = Health::z2_open;
  s.z_lo = 1.0;
  s.z_hi = 2.0;
  s.reset_noise = 1e-2;
  s.qvel_noise_normal = false;
  s.state_qpos_skip = 2;
  s.state_body_rows = true;
  s.local_categories = {C::qpos, C::qvel, C::cinert, C::cvel, C::qfrc_actuator, C::cfrc_ext};
  s.global_qpos = {2, 3, 4, 5, 6};
  s.global_qvel = {0, 1, 2, 3, 4, 5};
  s.nodes = {
      {"abdomen_y", {1, 2, 3}},         {"abdomen_z", {1, 2, 3}}, {"abdomen_x", {3, 4, 7}},
      {"right_hip_x", {4, 5}},          {"right_hip_z", {4, 5}},  {"right_hip_y", {4, 5}},
      {"right_knee", {5, 6}},           {"left_hip_x", {7, 8}},   {"left_hip_z", {7, 8}},
      {"left_hip_y", {7, 8}},           {"left_knee", {8, 9}},    {"right_shoulder1", {1, 10, 11}},
      {"right_shoulder2", {1, 10, 11}}, {"right_elbow", {11}},    {"left_shoulder1", {1, 12, 13}},
      {"left_shoulder2", {1, 12, 13}},  {"left_elbow", {13}}};
  s.hyperedges = {abd,
                  rhip,
                  lhip,
                  {"left_elbow", "left_shoulder1", "left_shoulder2"},
                  {"right_elbow", "right_shoulder1", "right_shoulder2"},
                  join({"left_knee"}, lhip),
                  join({"right_knee"}, rhip),
                  join({"left_shoulder1", "left_shoulder2"}, abd),
                  join({"right_shoulder1", "right_shoulder2"}, abd),
                  join(abd, lhip),
                  join(abd, rhip)};
  s.feet = {{"right_foot"}, {"left_foot"}};
  s.foot_names = {"right_foot", "left_foot"};
  s.floor_geom = "floor";
  s.lowest_step_reward = 0.0;
  return s;
}

/// Fills `out` with the task called `name`; false when the name is unknown.
inline bool find_task(std::string_view name, TaskSpec& out) {
  if (name == "halfcheetah-2x3") {
    out = {half_cheetah_spec(), {{"bthigh", "bshin", "bfoot"}, {"fthigh", "fshin", "ffoot"}}};
  } else if (name == "halfcheetah-6x1") {
    out = {half_cheetah_spec(),
           {{"bthigh"}, {"bshin"}, {"bfoot"}, {"fthigh"}, {"fshin"}, {"ffoot"}}};
  } else if (name == "ant-2x4") {
    out = {ant_spec(),
           {{"hip_1", "ankle_1", "hip_2", "ankle_2"}, {"hip_3", "ankle_3", "hip_4", "ankle_4"}}};
  } else if (name == "ant-4x2") {
    out = {
        ant_spec(),
        {{"hip_1", "ankle_1"}, {"hip_2", "ankle_2"}, {"hip_3", "ankle_3"}, {"hip_4", "ankle_4"}}};
  } else if (name == "walker2d-2x3") {
    out = {walker2d_spec(),
           {{"foot_joint", "leg_joint", "thigh_joint"},
            {"foot_left_joint", "leg_left_joint", "thigh_left_joint"}}};
  } else if (name == "humanoid-9x8") {
    out = {humanoid_spec(),
           {{"abdomen_x", "abdomen_y", "abdomen_z", "right_shoulder1", "right_shoulder2",
             "right_elbow", "left_shoulder1", "left_shoulder2", "left_elbow"},
            {"right_hip_x", "right_hip_y", "right_hip_z", "right_knee", "left_hip_x", "left_hip_y",
             "left_hip_z", "left_knee"}}};
  } else {
    return false;
  }
  return true;
}

}  // namespace detail
}  // namespace miqd::env::mujoco
