/**
 * @file
 * @brief miqd::env::mujoco::MaMuJoCo: the Multi-Agent MuJoCo tasks on the MuJoCo C API.
 *
 * Physics, reward, health, termination and reset follow Gymnasium's `*-v4` single-agent
 * environments; the split of the robot into agents and the per-agent observations follow
 * Multi-Agent MuJoCo (Peng et al., 2021, "FACMAC: Factored multi-agent centralised policy
 * gradients", NeurIPS; Gymnasium-Robotics' `mamujoco_v1` observation builder). The
 * per-step feature phi(s_t) is the feet-contact vector of the MIQD paper (section 5,
 * eq. 15), whose episode mean is the behaviour descriptor.
 */
#pragma once

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>
#include <miqd/env/mujoco/model.hpp>
#include <miqd/env/mujoco/tasks.hpp>

namespace miqd::env::mujoco {

/**
 * @brief Options of a MaMuJoCo task; every field has the usual default.
 */
struct TaskOptions {
  /// Episode length in control steps (a truncation, reported by max_episode_steps()).
  std::size_t episode_length = 1000;
  /// Observation depth in the joint graph: 0 = each agent sees its own joints (plus the
  /// shared root entries), k adds the qpos of joints up to k hyperedges away (MaMuJoCo's
  /// `agent_obsk`).
  std::size_t obs_k = 0;
  /// When true, agents observe only qpos and qvel of their joints, dropping the body rows
  /// (cfrc_ext for Ant; cinert, cvel, qfrc_actuator, cfrc_ext for Humanoid).
  bool joint_states_only = false;
  /// Path of an MJCF file to use instead of the built-in model. It must have the same
  /// joint, geom and body structure (joint and geom names, body order).
  std::string model_path;
  /// Overrides the robot's reset noise scale (Gymnasium's `reset_noise_scale`).
  std::optional<double> reset_noise_scale;
};

/**
 * @brief A Multi-Agent MuJoCo task: one robot split into agents that act on its joints.
 *
 * Models miqd::env::Environment. All copies share one immutable compiled model; each copy
 * owns its mjData, so copies are independent and may be stepped on different threads.
 *
 * @code{.cpp}
 * auto env = miqd::env::mujoco::make_task("halfcheetah-2x3");
 * miqd::Rng rng(1);
 * env.reset(rng);
 * std::vector<float> u(env.action_size(0) + env.action_size(1), 0.0f);
 * miqd::env::StepResult r = env.step(u);   // r.reward, r.terminated, r.valid
 * std::span<const float> phi = env.features();  // 1 per foot on the floor
 * @endcode
 *
 * Conventions:
 * - Actions are in [-1, 1] and are mapped affinely onto each actuator's control range
 *   (Humanoid: [-0.4, 0.4]); they are not clipped, MuJoCo clamps the force. The control
 *   cost uses the mapped controls, as Gymnasium does with the action it receives.
 * - Agent a's local action component i drives the actuator actuators(a)[i].
 * - observation(a): for depth 0..obs_k, the nodes at that depth sorted by joint name, each
 *   giving the categories of its depth (depth 0: qpos, qvel and the robot's body
 *   categories; deeper: qpos), a body row being given once per category and agent; then
 *   the root entries every agent sees (z, pitch and root velocities for planar robots;
 *   z, quaternion and the 6 root velocities otherwise). Ant body rows are clipped to
 *   [-1, 1]. Local velocities are not clipped.
 * - state(): the Gymnasium v4 observation (current x, and y for 3D robots, excluded):
 *   17 for HalfCheetah and Walker2d (Walker2d clips qvel to [-10, 10]), 27 for Ant (no
 *   contact forces), 376 for Humanoid.
 * - features(): one entry per foot, 1 when a contact pair of one of the foot's geoms with
 *   the floor is in MuJoCo's contact list, else 0. Membership in the list (distance below
 *   the margin) is the test, not distance <= 0: the Ant and Humanoid rest inside their
 *   positive margins. Feet: HalfCheetah bfoot, ffoot capsules; Walker2d foot, foot_left
 *   capsules; Ant the four lower-leg capsules, legs 1 to 4; Humanoid the right_foot, then
 *   left_foot spheres (shins not counted).
 * - Sizes (per-agent observation with obs_k = 0 / 1, per-agent action, state, feet):
 *
 *   | task            | observation            | action | state | feet |
 *   |-----------------|------------------------|--------|-------|------|
 *   | halfcheetah-2x3 | 11, 11 / 12, 12        | 3, 3   | 17    | 2    |
 *   | halfcheetah-6x1 | 7 each / 9, 9, 8, 9, 9, 8 | 1 each | 17 | 2    |
 *   | ant-2x4         | 61, 61 / 63, 63        | 4, 4   | 27    | 4    |
 *   | ant-4x2         | 39 each / 42 each      | 2 each | 27    | 4    |
 *   | walker2d-2x3    | 11, 11 / 12, 12        | 3, 3   | 17    | 2    |
 *   | humanoid-9x8    | 236, 167 / 242, 170    | 9, 8   | 376   | 2    |
 *
 *   The obs_k = 1 sizes are those of Gymnasium-Robotics' MaMuJoCo (mamujoco_v1).
 * - Reward and termination are those of Gymnasium v4, including the healthy reward being
 *   paid on the terminating step.
 * - An invalid step (non-finite action, a MuJoCo bad-number warning, a non-finite
 *   observation) returns valid = false, terminated = true, reward 0 and a problem text.
 */
class MaMuJoCo {
 public:
  /**
   * @brief Builds the task `name` (one of task_names()).
   * @param name task name, e.g. "ant-4x2".
   * @param options episode length, observation depth, model override, reset noise.
   * @throws miqd::ConfigError for an unknown name or bad options; miqd::FormatError when
   *         the model file cannot be loaded.
   */
  explicit MaMuJoCo(std::string_view name, const TaskOptions& options = {}) : name_(name) {
    detail::TaskSpec task;
    if (!detail::find_task(name, task)) {
      std::string list;
      for (auto n : task_name_list) list += (list.empty() ? "" : ", ") + std::string(n);
      throw ConfigError("MaMuJoCo: unknown task '" + std::string(name) + "'; accepted: " + list);
    }
    if (options.episode_length == 0) {
      throw ConfigError("MaMuJoCo: episode_length must be positive, got 0");
    }
    if (options.reset_noise_scale &&
        !(*options.reset_noise_scale >= 0.0 && std::isfinite(*options.reset_noise_scale))) {
      throw ConfigError("MaMuJoCo: reset_noise_scale must be finite and >= 0, got " +
                        std::to_string(*options.reset_noise_scale));
    }
    spec_ = std::move(task.robot);
    episode_length_ = options.episode_length;
    noise_ = options.reset_noise_scale.value_or(spec_.reset_noise);
    model_ = options.model_path.empty()
                 ? load_model_from_string(spec_.xml, std::string(spec_.file_name))
                 : load_model_from_file(options.model_path);
    data_ = detail::make_data(model_.get());
    build(task.agents, options);
    Rng rng(0);
    reset(rng);
  }

  /// @brief Copies the task: shares the compiled model, duplicates the simulation state.
  /// @param other the environment to copy; the copy then evolves independently.
  MaMuJoCo(const MaMuJoCo& other)
      : name_(other.name_),
        spec_(other.spec_),
        model_(other.model_),
        data_(detail::make_data(other.model_.get())),
        episode_length_(other.episode_length_),
        noise_(other.noise_),
        dt_(other.dt_),
        total_mass_(other.total_mass_),
        torso_body_(other.torso_body_),
        floor_geom_(other.floor_geom_),
        obs_offset_(other.obs_offset_),
        obs_size_(other.obs_size_),
        state_offset_(other.state_offset_),
        state_size_(other.state_size_),
        agent_act_offset_(other.agent_act_offset_),
        actuator_(other.actuator_),
        ctrl_centre_(other.ctrl_centre_),
        ctrl_half_(other.ctrl_half_),
        ops_(other.ops_),
        needs_rne_(other.needs_rne_),
        geom_foot_(other.geom_foot_),
        buffer_(other.buffer_),
        features_(other.features_) {
    mj_copyData(data_.get(), model_.get(), other.data_.get());
  }

  /// @brief Copy assignment (copy and swap).
  /// @param other the environment to copy.
  MaMuJoCo& operator=(const MaMuJoCo& other) {
    if (this != &other) {
      MaMuJoCo tmp(other);
      *this = std::move(tmp);
    }
    return *this;
  }

  /// @brief Moves the task; `other` is left without simulation state.
  MaMuJoCo(MaMuJoCo&&) noexcept = default;
  /// @brief Move assignment.
  MaMuJoCo& operator=(MaMuJoCo&&) noexcept = default;
  /// @brief Frees the simulation state (the model is freed with its last user).
  ~MaMuJoCo() = default;

  /// @brief Number of agents of the partition.
  [[nodiscard]] std::size_t num_agents() const noexcept { return obs_size_.size(); }
  /// @brief Size of agent i's local observation. @param i agent index.
  [[nodiscard]] std::size_t observation_size(std::size_t i) const { return obs_size_.at(i); }
  /// @brief Number of actuators agent i drives. @param i agent index.
  [[nodiscard]] std::size_t action_size(std::size_t i) const {
    return agent_act_offset_.at(i + 1) - agent_act_offset_.at(i);
  }
  /// @brief Size of the global state (the Gymnasium v4 observation).
  [[nodiscard]] std::size_t state_size() const noexcept { return state_size_; }
  /// @brief Number of feet (size of features()).
  [[nodiscard]] std::size_t feature_size() const noexcept { return features_.size(); }
  /// @brief Episode length (truncation) in control steps.
  [[nodiscard]] std::size_t max_episode_steps() const noexcept { return episode_length_; }
  /// @brief The lowest per-step reward the robot is expected to give, QDax's per-robot
  /// reward offset negated (RobotSpec::lowest_step_reward; env::lowest_step_reward).
  [[nodiscard]] double lowest_step_reward() const noexcept { return spec_.lowest_step_reward; }

  /**
   * @brief Starts an episode: qpos0 plus noise, qvel noise, then recomputes positions.
   *
   * qpos gets U(-s, s) on every component (the Ant quaternion is not renormalised, as in
   * v4); qvel gets s N(0, 1) for HalfCheetah and Ant, U(-s, s) for Walker2d and Humanoid.
   * MuJoCo's warning counters are cleared.
   *
   * @param rng the only source of randomness: equal states give equal episodes.
   */
  void reset(Rng& rng) {
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    mj_resetData(m, d);
    for (int i = 0; i < m->nq; ++i) d->qpos[i] = m->qpos0[i] + rng.uniform(-noise_, noise_);
    for (int i = 0; i < m->nv; ++i) {
      d->qvel[i] = spec_.qvel_noise_normal ? noise_ * rng.normal() : rng.uniform(-noise_, noise_);
    }
    mj_forward(m, d);
    clear_warnings();
    refresh();
  }

  /**
   * @brief One control step: frame_skip physics steps under the agents' actions.
   *
   * @param u the agents' actions concatenated in agent order (size: the sum of
   *          action_size(i)).
   * @return the reward, termination and validity of the step.
   * @throws miqd::DimensionError when `u` has the wrong size.
   */
  StepResult step(std::span<const float> u) {
    miqd::detail::check_size("MaMuJoCo::step: action vector", u.size(), actuator_.size());
    StepResult r;
    for (std::size_t k = 0; k < u.size(); ++k) {
      if (!std::isfinite(u[k])) return invalid(r, bad_action_text(k, u[k]));
    }
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    for (std::size_t k = 0; k < u.size(); ++k) {
      d->ctrl[actuator_[k]] = ctrl_centre_[k] + ctrl_half_[k] * static_cast<double>(u[k]);
    }
    const double before = progress();
    for (int s = 0; s < spec_.frame_skip; ++s) {
      mj_step(m, d);
      if (const int w = bad_warning(); w >= 0) return invalid(r, warning_text(w, s));
    }
    if (needs_rne_) mj_rnePostConstraint(m, d);
    const double after = progress();
    double ctrl_sq = 0.0;
    for (int i = 0; i < m->nu; ++i) ctrl_sq += d->ctrl[i] * d->ctrl[i];
    r.reward = spec_.forward_weight * (after - before) / dt_ + spec_.healthy_reward -
               spec_.ctrl_cost_weight * ctrl_sq;
    r.terminated = !healthy();
    if (!refresh()) return invalid(r, nonfinite_text());
    return r;
  }

  /// @brief Agent i's local observation (valid until the next step or reset).
  /// @param i agent index.
  [[nodiscard]] std::span<const float> observation(std::size_t i) const {
    return {buffer_.data() + obs_offset_.at(i), obs_size_[i]};
  }
  /// @brief The global state for a centralised critic (valid until the next step/reset).
  [[nodiscard]] std::span<const float> state() const noexcept {
    return {buffer_.data() + state_offset_, state_size_};
  }
  /// @brief Feet contacts of the current state, one 0/1 entry per foot.
  [[nodiscard]] std::span<const float> features() const noexcept { return features_; }

  /**
   * @brief Sets the joint positions and velocities, like Gymnasium's `set_state`.
   *
   * Recomputes positions and contacts (mj_forward) and the observations and features.
   * Used by tests and diagnostics, e.g. to drop a robot from a height.
   *
   * @param qpos nq positions. @param qvel nv velocities.
   * @throws miqd::DimensionError on wrong sizes; miqd::NumericError on non-finite values.
   */
  void set_state(std::span<const double> qpos, std::span<const double> qvel) {
    const mjModel* m = model_.get();
    mjData* d = data_.get();
    miqd::detail::check_size("MaMuJoCo::set_state: qpos", qpos.size(),
                             static_cast<std::size_t>(m->nq));
    miqd::detail::check_size("MaMuJoCo::set_state: qvel", qvel.size(),
                             static_cast<std::size_t>(m->nv));
    auto finite = [](double x) { return std::isfinite(x); };
    if (!std::all_of(qpos.begin(), qpos.end(), finite) ||
        !std::all_of(qvel.begin(), qvel.end(), finite)) {
      throw NumericError("MaMuJoCo::set_state: qpos or qvel has a non-finite entry");
    }
    std::copy(qpos.begin(), qpos.end(), d->qpos);
    std::copy(qvel.begin(), qvel.end(), d->qvel);
    mj_forward(m, d);
    clear_warnings();
    refresh();
  }

  /// @brief Actuator index driven by each local action component of agent i.
  /// @param i agent index.
  [[nodiscard]] std::span<const int> actuators(std::size_t i) const {
    return {actuator_.data() + agent_act_offset_.at(i), action_size(i)};
  }
  /// @brief Labels of the feet, in features() order.
  [[nodiscard]] std::span<const std::string> feature_names() const noexcept {
    return spec_.foot_names;
  }
  /// @brief The task name given at construction.
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// @brief Which robot this task uses.
  [[nodiscard]] Robot robot() const noexcept { return spec_.robot; }
  /// @brief Duration of a control step: timestep times frame_skip (seconds).
  [[nodiscard]] double dt() const noexcept { return dt_; }
  /// @brief Physics steps per control step.
  [[nodiscard]] int frame_skip() const noexcept { return spec_.frame_skip; }
  /// @brief The shared compiled model.
  [[nodiscard]] const ModelPtr& model() const noexcept { return model_; }
  /// @brief The simulation state (read-only; use set_state to change it).
  [[nodiscard]] const mjData& data() const noexcept { return *data_; }

 private:
  // One gathered observation/state entry: buffer_[k] = clip(field[index]).
  struct Op {
    std::uint32_t index;
    detail::Category field;
    float bound;  // 0: no clipping
  };

  void build(const std::vector<std::vector<std::string>>& agents, const TaskOptions& opt) {
    const mjModel* m = model_.get();
    dt_ = m->opt.timestep * spec_.frame_skip;
    auto fail = [this](const std::string& what) {
      throw ConfigError("MaMuJoCo task '" + name_ + "': " + what);
    };
    // Joint graph nodes, resolved in the compiled model.
    struct Node {
      std::string label;
      int qpos, qvel, act;
      std::vector<int> bodies;
    };
    std::vector<Node> nodes;
    for (const auto& n : spec_.nodes) {
      const int j = mj_name2id(m, mjOBJ_JOINT, n.joint.c_str());
      if (j < 0) fail("the model has no joint named '" + n.joint + "'");
      int act = -1;
      for (int a = 0; a < m->nu; ++a) {
        if (m->actuator_trntype[a] == mjTRN_JOINT && m->actuator_trnid[2 * a] == j) act = a;
      }
      if (act < 0) fail("no actuator drives joint '" + n.joint + "'");
      for (int b : n.bodies) {
        if (b >= m->nbody) fail("body id " + std::to_string(b) + " is not in the model");
      }
      nodes.push_back({n.joint, m->jnt_qposadr[j], m->jnt_dofadr[j], act, n.bodies});
    }
    auto node_of = [&](const std::string& joint) -> std::size_t {
      for (std::size_t k = 0; k < nodes.size(); ++k) {
        if (nodes[k].label == joint) return k;
      }
      fail("'" + joint + "' is not a node of the joint graph");
      return 0;
    };
    std::vector<std::vector<std::size_t>> edges;
    for (const auto& e : spec_.hyperedges) {
      std::vector<std::size_t> ids;
      for (const auto& j : e) ids.push_back(node_of(j));
      edges.push_back(std::move(ids));
    }
    for (int q : spec_.global_qpos) {
      if (q >= m->nq) fail("root qpos index " + std::to_string(q) + " exceeds nq");
    }
    for (int v : spec_.global_qvel) {
      if (v >= m->nv) fail("root qvel index " + std::to_string(v) + " exceeds nv");
    }

    // Actions: agent order, then local order.
    agent_act_offset_.assign(1, 0);
    std::vector<int> drives(static_cast<std::size_t>(m->nu), 0);
    for (const auto& agent : agents) {
      for (const auto& j : agent) {
        const Node& n = nodes[node_of(j)];
        actuator_.push_back(n.act);
        ++drives[static_cast<std::size_t>(n.act)];
        const bool limited = m->actuator_ctrllimited[n.act] != 0;
        const double lo = m->actuator_ctrlrange[2 * n.act];
        const double hi = m->actuator_ctrlrange[2 * n.act + 1];
        ctrl_centre_.push_back(limited ? 0.5 * (lo + hi) : 0.0);
        ctrl_half_.push_back(limited ? 0.5 * (hi - lo) : 1.0);
      }
      agent_act_offset_.push_back(actuator_.size());
    }
    for (int a = 0; a < m->nu; ++a) {
      if (drives[static_cast<std::size_t>(a)] != 1) {
        fail("actuator " + std::to_string(a) + " is driven by " +
             std::to_string(drives[static_cast<std::size_t>(a)]) +
             " agents; the partition must cover each actuator once");
      }
    }

    // Observations: MaMuJoCo's build_obs as an index plan.
    using C = detail::Category;
    const std::vector<C> deep = {C::qpos};
    const std::vector<C> local0 =
        opt.joint_states_only ? std::vector<C>{C::qpos, C::qvel} : spec_.local_categories;
    auto by_label = [&](std::size_t a, std::size_t b) { return nodes[a].label < nodes[b].label; };
    for (const auto& agent : agents) {
      obs_offset_.push_back(ops_.size());
      std::set<std::size_t> seen;
      std::vector<std::size_t> level;
      for (const auto& j : agent) level.push_back(node_of(j));
      std::set<std::pair<C, int>> emitted;  // (category, body) rows already given
      for (std::size_t depth = 0; depth <= opt.obs_k && !level.empty(); ++depth) {
        std::sort(level.begin(), level.end(), by_label);
        level.erase(std::unique(level.begin(), level.end()), level.end());
        seen.insert(level.begin(), level.end());
        for (std::size_t k : level) {
          const Node& n = nodes[k];
          for (C c : depth == 0 ? local0 : deep) emit_node(n.qpos, n.qvel, n.bodies, c, emitted);
        }
        std::vector<std::size_t> next;
        for (std::size_t k : level) {
          for (const auto& e : edges) {
            if (std::find(e.begin(), e.end(), k) == e.end()) continue;
            for (std::size_t o : e) {
              if (!seen.count(o)) next.push_back(o);
            }
          }
        }
        level = std::move(next);
      }
      for (int q : spec_.global_qpos) push(C::qpos, q, 0.0f);
      for (int v : spec_.global_qvel) push(C::qvel, v, 0.0f);
      obs_size_.push_back(ops_.size() - obs_offset_.back());
    }

    // State: the Gymnasium v4 observation.
    state_offset_ = ops_.size();
    for (int q = spec_.state_qpos_skip; q < m->nq; ++q) push(C::qpos, q, 0.0f);
    for (int v = 0; v < m->nv; ++v) {
      push(C::qvel, v, static_cast<float>(spec_.state_qvel_clip));
    }
    if (spec_.state_body_rows) {
      for (int k = 0; k < 10 * m->nbody; ++k) push(C::cinert, k, 0.0f);
      for (int k = 0; k < 6 * m->nbody; ++k) push(C::cvel, k, 0.0f);
      for (int k = 0; k < m->nv; ++k) push(C::qfrc_actuator, k, 0.0f);
      for (int k = 0; k < 6 * m->nbody; ++k) push(C::cfrc_ext, k, 0.0f);
    }
    state_size_ = ops_.size() - state_offset_;
    buffer_.assign(ops_.size(), 0.0f);
    needs_rne_ =
        std::any_of(ops_.begin(), ops_.end(), [](const Op& o) { return o.field == C::cfrc_ext; });

    // Progress and feet.
    torso_body_ = mj_name2id(m, mjOBJ_BODY, "torso");
    if (spec_.progress == detail::Progress::torso_xpos && torso_body_ < 0) {
      fail("the model has no body named 'torso'");
    }
    total_mass_ = 0.0;
    for (int b = 0; b < m->nbody; ++b) total_mass_ += m->body_mass[b];
    floor_geom_ = mj_name2id(m, mjOBJ_GEOM, spec_.floor_geom.c_str());
    if (floor_geom_ < 0) fail("the model has no geom named '" + spec_.floor_geom + "'");
    geom_foot_.assign(static_cast<std::size_t>(m->ngeom), -1);
    for (std::size_t f = 0; f < spec_.feet.size(); ++f) {
      for (const auto& g : spec_.feet[f]) {
        const int id = mj_name2id(m, mjOBJ_GEOM, g.c_str());
        if (id < 0) fail("the model has no foot geom named '" + g + "'");
        geom_foot_[static_cast<std::size_t>(id)] = static_cast<int>(f);
      }
    }
    features_.assign(spec_.feet.size(), 0.0f);
  }

  void push(detail::Category c, int index, float bound) {
    ops_.push_back({static_cast<std::uint32_t>(index), c, bound});
  }

  void emit_node(int qpos, int qvel, const std::vector<int>& bodies, detail::Category c,
                 std::set<std::pair<detail::Category, int>>& emitted) {
    using C = detail::Category;
    switch (c) {
      case C::qpos:
        push(c, qpos, 0.0f);
        return;
      case C::qvel:
        push(c, qvel, 0.0f);
        return;
      case C::qfrc_actuator:
        push(c, qvel, 0.0f);
        return;
      default:
        break;
    }
    const int width = c == C::cinert ? 10 : 6;
    for (int b : bodies) {
      if (!emitted.insert({c, b}).second) continue;
      for (int k = 0; k < width; ++k) push(c, width * b + k, spec_.body_clip);
    }
  }

  // Gathers observations and state, then feet contacts; false if a value is not finite.
  bool refresh() noexcept {
    const mjData* d = data_.get();
    const mjtNum* base[6] = {d->qpos, d->qvel, d->cinert, d->cvel, d->qfrc_actuator, d->cfrc_ext};
    bool finite = true;
    for (std::size_t k = 0; k < ops_.size(); ++k) {
      const Op& o = ops_[k];
      float x = static_cast<float>(base[static_cast<int>(o.field)][o.index]);
      if (o.bound > 0.0f) x = std::clamp(x, -o.bound, o.bound);
      finite = finite && std::isfinite(x);
      buffer_[k] = x;
    }
    std::fill(features_.begin(), features_.end(), 0.0f);
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      int other = -1;
      if (con.geom1 == floor_geom_)
        other = con.geom2;
      else if (con.geom2 == floor_geom_)
        other = con.geom1;
      if (other < 0) continue;
      const int f = geom_foot_[static_cast<std::size_t>(other)];
      if (f >= 0) features_[static_cast<std::size_t>(f)] = 1.0f;
    }
    return finite;
  }

  [[nodiscard]] double progress() const noexcept {
    const mjModel* m = model_.get();
    const mjData* d = data_.get();
    switch (spec_.progress) {
      case detail::Progress::qpos0:
        return d->qpos[0];
      case detail::Progress::torso_xpos:
        return d->xpos[3 * torso_body_];
      case detail::Progress::mass_centre: {
        double s = 0.0;
        for (int b = 0; b < m->nbody; ++b) s += m->body_mass[b] * d->xipos[3 * b];
        return s / total_mass_;
      }
    }
    return 0.0;
  }

  [[nodiscard]] bool healthy() const noexcept {
    const mjModel* m = model_.get();
    const mjData* d = data_.get();
    switch (spec_.health) {
      case detail::Health::always:
        return true;
      case detail::Health::finite_z_closed: {
        for (int i = 0; i < m->nq; ++i) {
          if (!std::isfinite(d->qpos[i])) return false;
        }
        for (int i = 0; i < m->nv; ++i) {
          if (!std::isfinite(d->qvel[i])) return false;
        }
        return spec_.z_lo <= d->qpos[2] && d->qpos[2] <= spec_.z_hi;
      }
      case detail::Health::z1_angle_open:
        return spec_.z_lo < d->qpos[1] && d->qpos[1] < spec_.z_hi && spec_.angle_lo < d->qpos[2] &&
               d->qpos[2] < spec_.angle_hi;
      case detail::Health::z2_open:
        return spec_.z_lo < d->qpos[2] && d->qpos[2] < spec_.z_hi;
    }
    return true;
  }

  // MuJoCo fixes bad numbers silently (it zeroes a bad control and resets mjData on a bad
  // qpos/qvel/qacc), so its warning counters are the only trace: any count means invalid.
  [[nodiscard]] int bad_warning() const noexcept {
    for (int w : {mjWARN_BADQPOS, mjWARN_BADQVEL, mjWARN_BADQACC, mjWARN_BADCTRL}) {
      if (data_->warning[w].number > 0) return w;
    }
    return -1;
  }

  void clear_warnings() noexcept {
    for (int w = 0; w < mjNWARNING; ++w) data_->warning[w] = mjWarningStat{0, 0};
  }

  static StepResult& invalid(StepResult& r, std::string problem) {
    r.reward = 0.0;
    r.terminated = true;
    r.valid = false;
    r.problem = std::move(problem);
    return r;
  }

  [[nodiscard]] std::string bad_action_text(std::size_t k, float v) const {
    std::size_t agent = 0;
    while (agent_act_offset_[agent + 1] <= k) ++agent;
    return "MaMuJoCo '" + name_ + "': action component " +
           std::to_string(k - agent_act_offset_[agent]) + " of agent " + std::to_string(agent) +
           " is " + (std::isnan(v) ? "NaN" : "infinite") + "; the step was not simulated";
  }

  [[nodiscard]] std::string warning_text(int w, int substep) const {
    const char* names[] = {"INERTIA", "CONTACTFULL", "CNSTRFULL", "VGEOMFULL",
                           "BADQPOS", "BADQVEL",     "BADQACC",   "BADCTRL"};
    return "MaMuJoCo '" + name_ + "': MuJoCo warning mjWARN_" + names[w] + " (index " +
           std::to_string(data_->warning[w].lastinfo) + ") in physics substep " +
           std::to_string(substep) + " of " + std::to_string(spec_.frame_skip) +
           "; MuJoCo replaced the bad numbers, the episode is corrupt";
  }

  [[nodiscard]] std::string nonfinite_text() const {
    std::size_t k = 0;
    while (k < buffer_.size() && std::isfinite(buffer_[k])) ++k;
    if (k >= state_offset_) {
      return "MaMuJoCo '" + name_ + "': state entry " + std::to_string(k - state_offset_) +
             " is not finite";
    }
    std::size_t agent = 0;
    while (agent + 1 < obs_offset_.size() && obs_offset_[agent + 1] <= k) ++agent;
    return "MaMuJoCo '" + name_ + "': observation entry " + std::to_string(k - obs_offset_[agent]) +
           " of agent " + std::to_string(agent) + " is not finite";
  }

  std::string name_;
  detail::RobotSpec spec_;
  ModelPtr model_;
  detail::DataPtr data_;
  std::size_t episode_length_ = 0;
  double noise_ = 0.0;
  double dt_ = 0.0;
  double total_mass_ = 0.0;
  int torso_body_ = -1;
  int floor_geom_ = -1;
  std::vector<std::size_t> obs_offset_, obs_size_;
  std::size_t state_offset_ = 0, state_size_ = 0;
  std::vector<std::size_t> agent_act_offset_;
  std::vector<int> actuator_;
  std::vector<double> ctrl_centre_, ctrl_half_;
  std::vector<Op> ops_;
  bool needs_rne_ = false;
  std::vector<int> geom_foot_;
  std::vector<float> buffer_;
  std::vector<float> features_;
};

static_assert(miqd::env::Environment<MaMuJoCo>);

/// @brief The accepted task names, e.g. "halfcheetah-2x3", "humanoid-9x8" (MaMuJoCo's 9|8).
inline std::span<const std::string_view> task_names() noexcept { return task_name_list; }

/**
 * @brief Builds a MaMuJoCo task by name.
 *
 * @code{.cpp}
 * miqd::env::mujoco::TaskOptions options;
 * options.obs_k = 1;  // also observe the neighbouring joints' positions
 * auto env = miqd::env::mujoco::make_task("ant-4x2", options);
 * @endcode
 *
 * @param name one of task_names().
 * @param options episode length, observation depth, model override, reset noise.
 * @return the environment, reset with a zero-seeded stream (call reset() before use).
 * @throws miqd::ConfigError listing the accepted names when `name` is unknown.
 */
inline MaMuJoCo make_task(std::string_view name, const TaskOptions& options = {}) {
  return MaMuJoCo(name, options);
}

}  // namespace miqd::env::mujoco
