// miqd.tasks(), miqd.make() and the classes Env and TeamPolicy: miqd-run's tasks as
// PettingZoo-style parallel environments, with batched C++ rollouts of team vectors.
//
// Tasks come in two C++ types (env::CoopPoint, env::mujoco::MaMuJoCo), so the Python class
// is one concrete Env over an abstract Task with one implementation template per
// Environment type. The interactive calls (reset, step) do exactly what env::evaluate does
// with the same stream, so that a Python loop and Env.rollout give the same episode bit
// for bit.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>
#include <miqd/env/concepts.hpp>
#include <miqd/env/coop_point.hpp>
#include <miqd/env/rollout.hpp>
#include <miqd/env/task_facts.hpp>
#include <miqd/nn/team.hpp>
#include <miqd/parallel/evaluator.hpp>

#include "bindings.hpp"
#include "run/config.hpp"
#include "run/tasks.hpp"

namespace miqd_python {
namespace {

using miqd::Rng;
namespace env = miqd::env;
namespace nn = miqd::nn;

// Arguments whose checks and messages are this file's, not pybind11's: the binding takes
// any object for them (so that a bad one gets a message naming it, not pybind11's
// "incompatible function arguments") and help() shows these names for their types.
template <class Name>
struct Arg {
  py::object value;
  // Implicit, so that the argument passes wherever the object does.
  operator const py::object&() const noexcept { return value; }
};
struct IntName {
  static constexpr auto name = py::detail::const_name("int");
};
struct OptionalIntName {
  static constexpr auto name = py::detail::const_name("Optional[Union[int, miqd.Rng]]");
};
struct OptionalDictName {
  static constexpr auto name = py::detail::const_name("Optional[dict]");
};
struct AgentName {
  static constexpr auto name = py::detail::const_name("Union[str, int]");
};
struct WidthsName {
  static constexpr auto name = py::detail::const_name("Sequence[int]");
};
struct ArrayName {
  static constexpr auto name = py::detail::const_name("numpy.typing.ArrayLike");
};
struct PerAgentName {
  static constexpr auto name = py::detail::const_name("Union[dict, Sequence[numpy.typing.ArrayLike]]");
};
using IntArg = Arg<IntName>;
using SeedArg = Arg<OptionalIntName>;
using OptionsArg = Arg<OptionalDictName>;
using AgentArg = Arg<AgentName>;
using WidthsArg = Arg<WidthsName>;
using ArrayArg = Arg<ArrayName>;
using PerAgentArg = Arg<PerAgentName>;

}  // namespace
}  // namespace miqd_python

namespace pybind11::detail {
template <class Name>
struct type_caster<miqd_python::Arg<Name>> {
  PYBIND11_TYPE_CASTER(miqd_python::Arg<Name>, Name::name);
  bool load(handle src, bool /*convert*/) {
    value.value = reinterpret_borrow<object>(src);
    return true;
  }
  static handle cast(const miqd_python::Arg<Name>& v, return_value_policy /*policy*/, handle /*parent*/) {
    return v.value.inc_ref();
  }
};
}  // namespace pybind11::detail

namespace miqd_python {
namespace {

std::string join(const std::vector<std::string>& items, const char* separator = ", ") {
  std::string s;
  for (const auto& item : items) s += (s.empty() ? "" : separator) + item;
  return s;
}

/// The per-agent observation box an environment guarantees: (-inf, inf) unless it is
/// known better (observation_box overloads below).
struct ObservationBox {
  std::vector<float> lower, upper;
};

template <class E>
ObservationBox observation_box(const E& e, std::size_t agent) {
  const std::size_t n = e.observation_size(agent);
  return {std::vector<float>(n, -std::numeric_limits<float>::infinity()),
          std::vector<float>(n, std::numeric_limits<float>::infinity())};
}

// CoopPoint's observation [x (d), v (d), t / T] has bounds that follow from its dynamics:
// every step moves a coordinate by at most s, the episode stops at the first step that
// leaves [-bound, bound] (with terminate_outside), and Env refuses steps past T. The
// position bound is widened by one float step for the rounding of x into the span.
ObservationBox observation_box(const env::CoopPoint& e, std::size_t agent) {
  const auto& p = e.params();
  const std::size_t d = p.dims_per_agent;
  ObservationBox box = observation_box<env::CoopPoint>(e, agent);
  const float inf = std::numeric_limits<float>::infinity();
  const float x = p.terminate_outside ? std::nextafter(static_cast<float>(p.bound + p.step_size), inf) : inf;
  const auto v = static_cast<float>(p.step_size);
  for (std::size_t k = 0; k < d; ++k) {
    box.lower[k] = -x;
    box.upper[k] = x;
    box.lower[d + k] = -v;
    box.upper[d + k] = v;
  }
  box.lower[2 * d] = 0.0f;
  box.upper[2 * d] = 1.0f;
  return box;
}

/// What Env needs of a task, whatever its C++ type.
class Task {
 public:
  virtual ~Task() = default;
  [[nodiscard]] virtual std::size_t num_agents() const = 0;
  [[nodiscard]] virtual std::size_t observation_size(std::size_t agent) const = 0;
  [[nodiscard]] virtual std::size_t action_size(std::size_t agent) const = 0;
  [[nodiscard]] virtual std::size_t state_size() const = 0;
  [[nodiscard]] virtual std::size_t feature_size() const = 0;
  [[nodiscard]] virtual std::size_t episode_length() const = 0;
  [[nodiscard]] virtual env::DescriptorBox descriptor_box() const = 0;
  [[nodiscard]] virtual std::optional<double> lowest_step_reward() const = 0;
  [[nodiscard]] virtual ObservationBox observation_box(std::size_t agent) const = 0;

  /// The interactive episode (Env.reset, Env.step).
  virtual void reset(Rng& rng) = 0;
  virtual env::StepResult step(std::span<const float> joint_action) = 0;
  [[nodiscard]] virtual std::span<const float> observation(std::size_t agent) const = 0;
  [[nodiscard]] virtual std::span<const float> state() const = 0;
  [[nodiscard]] virtual std::span<const float> features() const = 0;
  /// env::evaluate's check of the outputs: empty when all are finite.
  [[nodiscard]] virtual std::string check_outputs(const char* what, std::size_t t) const = 0;

  /// Episode j of team j (`teams` holds them one after the other) with a copy of rngs[j],
  /// on `threads` threads; called without the GIL, so it touches nothing the interactive
  /// episode does.
  [[nodiscard]] virtual std::vector<env::EpisodeResult> rollout(const nn::TeamLayout& layout,
                                                                std::span<const float> teams,
                                                                std::span<const Rng> rngs,
                                                                const env::RolloutOptions& options,
                                                                std::size_t threads) const = 0;
};

template <env::Environment E>
class TaskOf final : public Task {
 public:
  explicit TaskOf(E e) : prototype_(std::move(e)), live_(prototype_) {}

  [[nodiscard]] std::size_t num_agents() const override { return live_.num_agents(); }
  [[nodiscard]] std::size_t observation_size(std::size_t agent) const override {
    return live_.observation_size(agent);
  }
  [[nodiscard]] std::size_t action_size(std::size_t agent) const override { return live_.action_size(agent); }
  [[nodiscard]] std::size_t state_size() const override { return live_.state_size(); }
  [[nodiscard]] std::size_t feature_size() const override { return live_.feature_size(); }
  [[nodiscard]] std::size_t episode_length() const override { return live_.max_episode_steps(); }
  [[nodiscard]] env::DescriptorBox descriptor_box() const override { return env::descriptor_box(prototype_); }
  [[nodiscard]] std::optional<double> lowest_step_reward() const override {
    return env::lowest_step_reward(prototype_);
  }
  [[nodiscard]] ObservationBox observation_box(std::size_t agent) const override {
    return miqd_python::observation_box(prototype_, agent);
  }

  void reset(Rng& rng) override { live_.reset(rng); }
  env::StepResult step(std::span<const float> joint_action) override { return live_.step(joint_action); }
  [[nodiscard]] std::span<const float> observation(std::size_t agent) const override {
    return live_.observation(agent);
  }
  [[nodiscard]] std::span<const float> state() const override { return live_.state(); }
  [[nodiscard]] std::span<const float> features() const override { return live_.features(); }
  [[nodiscard]] std::string check_outputs(const char* what, std::size_t t) const override {
    return env::detail::check_outputs(live_, what, t);
  }

  [[nodiscard]] std::vector<env::EpisodeResult> rollout(const nn::TeamLayout& layout, std::span<const float> teams,
                                                        std::span<const Rng> rngs,
                                                        const env::RolloutOptions& options,
                                                        std::size_t threads) const override {
    // The workers copy the prototype, which no episode ever steps: a rollout may run while
    // another Python thread steps the interactive episode.
    miqd::parallel::Evaluator<E> evaluator(prototype_, threads);
    const std::size_t size = layout.num_parameters();
    return evaluator.evaluate(
        rngs.size(),
        [&](std::size_t j) { return nn::TeamPolicy<float>(layout, teams.subspan(j * size, size)); }, rngs,
        options);
  }

 private:
  E prototype_;
  E live_;
};

/// A task built by name as miqd-run builds it, with its descriptor axes' names.
struct BuiltTask {
  std::shared_ptr<Task> task;
  std::vector<std::string> descriptor_names;
};

void check_task_name(const std::string& name, const char* what) {
  const auto names = run::task_names();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    throw py::value_error(std::string(what) + ": unknown task '" + name + "'; accepted: " + join(names));
  }
}

BuiltTask build_task(const std::string& name, std::size_t episode_length) {
  check_task_name(name, "make");
  BuiltTask built;
  run::with_task(name, episode_length, [&](auto&& e, const std::vector<std::string>& axes) {
    using E = std::remove_cvref_t<decltype(e)>;
    built.task = std::make_shared<TaskOf<E>>(std::forward<decltype(e)>(e));
    built.descriptor_names = axes;
    return 0;
  });
  return built;
}

std::size_t positive_count(const py::handle& value, const std::string& what) {
  if (PyBool_Check(value.ptr()) || !PyIndex_Check(value.ptr())) {
    throw py::type_error(what + " must be an integer, got " +
                         std::string(py::str(py::type::of(value).attr("__name__"))));
  }
  const auto v = py::reinterpret_steal<py::int_>(PyNumber_Index(value.ptr()));
  if (!v) throw py::error_already_set();
  if (v < py::int_(1)) throw py::value_error(what + " must be >= 1, got " + std::string(py::repr(v)));
  const unsigned long long n = PyLong_AsUnsignedLongLong(v.ptr());
  if (PyErr_Occurred()) {
    PyErr_Clear();
    throw py::value_error(what + " is too large, got " + std::string(py::repr(v)));
  }
  return static_cast<std::size_t>(n);
}

/// The hidden widths of the actors, from any iterable of positive integers.
std::vector<std::size_t> parse_hidden(const py::handle& hidden, const std::string& what) {
  if (py::isinstance<py::str>(hidden) || !py::isinstance<py::iterable>(hidden)) {
    throw py::type_error(what + ": hidden must be a sequence of layer widths such as (64, 64), got " +
                         std::string(py::str(py::repr(hidden))));
  }
  std::vector<std::size_t> widths;
  for (const auto& w : hidden) widths.push_back(positive_count(w, what + ": hidden width"));
  return widths;
}

/// The team layout the library's loops give this task's actors (QdLoop::make_layout).
nn::TeamLayout actor_layout(const Task& task, const std::vector<std::size_t>& hidden) {
  std::vector<std::size_t> obs, act;
  for (std::size_t i = 0; i < task.num_agents(); ++i) {
    obs.push_back(task.observation_size(i));
    act.push_back(task.action_size(i));
  }
  return nn::TeamLayout::actors(obs, act, hidden);
}

py::array_t<float> float_array(std::span<const float> values) {
  py::array_t<float> a(static_cast<py::ssize_t>(values.size()));
  if (!values.empty()) std::memcpy(a.mutable_data(), values.data(), values.size() * sizeof(float));
  return a;
}

template <class T>
py::array_t<T> vector_array(const std::vector<T>& values) {
  py::array_t<T> a(static_cast<py::ssize_t>(values.size()));
  if (!values.empty()) std::memcpy(a.mutable_data(), values.data(), values.size() * sizeof(T));
  return a;
}

/// The agents' names and sizes, shared by Env and TeamPolicy.
struct Agents {
  std::vector<std::string> names;
  std::vector<std::size_t> observation_sizes, action_sizes;

  explicit Agents(const Task& task) {
    for (std::size_t i = 0; i < task.num_agents(); ++i) {
      names.push_back("agent_" + std::to_string(i));
      observation_sizes.push_back(task.observation_size(i));
      action_sizes.push_back(task.action_size(i));
    }
  }
  [[nodiscard]] std::size_t size() const noexcept { return names.size(); }

  /// The index of `agent`, given as a name ("agent_1") or an index (1).
  [[nodiscard]] std::size_t index(const py::handle& agent, const std::string& what) const {
    if (py::isinstance<py::str>(agent)) {
      const auto name = agent.cast<std::string>();
      for (std::size_t i = 0; i < names.size(); ++i) {
        if (names[i] == name) return i;
      }
      throw py::value_error(what + ": unknown agent '" + name + "'; agents: " + join(names));
    }
    if (!PyBool_Check(agent.ptr()) && PyIndex_Check(agent.ptr())) {
      const auto k = py::reinterpret_steal<py::int_>(PyNumber_Index(agent.ptr()));
      if (!k) throw py::error_already_set();
      if (k >= py::int_(0) && k < py::int_(names.size())) return k.cast<std::size_t>();
      throw py::value_error(what + ": agent index " + std::string(py::repr(k)) + " is out of range; the team has " +
                            std::to_string(names.size()) + " agents");
    }
    throw py::type_error(what + ": an agent is a name such as 'agent_0' or an index, got " +
                         std::string(py::str(py::repr(agent))));
  }

  /// One value per agent from a dict keyed by agent (every agent once) or a sequence in
  /// agent order; `put(i, value)` receives them in agent order.
  template <class Put>
  void for_each_value(const py::handle& values, const std::string& what, const char* noun, Put&& put) const {
    if (py::isinstance<py::dict>(values)) {
      std::vector<py::object> by_agent(size());
      for (const auto& [key, value] : values.cast<py::dict>()) {
        const std::size_t i = index(key, what);
        if (by_agent[i]) throw py::value_error(what + ": two " + noun + "s for " + names[i]);
        by_agent[i] = py::reinterpret_borrow<py::object>(value);
      }
      for (std::size_t i = 0; i < size(); ++i) {
        if (!by_agent[i]) {
          throw py::value_error(what + ": no " + noun + " for " + names[i] + " (give one for every agent: " +
                                join(names) + ")");
        }
      }
      for (std::size_t i = 0; i < size(); ++i) put(i, by_agent[i]);
      return;
    }
    if (py::isinstance<py::str>(values) || !py::isinstance<py::sequence>(values)) {
      throw py::type_error(what + ": expected a dict agent -> " + noun + " or a list in agent order, got " +
                           std::string(py::str(py::type::of(values).attr("__name__"))));
    }
    const auto seq = py::reinterpret_borrow<py::sequence>(values);
    if (seq.size() != size()) {
      throw py::value_error(what + ": " + std::to_string(seq.size()) + " " + noun + "s for " +
                            std::to_string(size()) + " agents");
    }
    for (std::size_t i = 0; i < size(); ++i) put(i, py::reinterpret_borrow<py::object>(seq[i]));
  }
};

/// `value` as the `size` floats of a vector (a number too when size is 1); a ValueError
/// naming `what` and both sizes otherwise.
Array<float> vector_argument(const py::handle& value, const std::string& what, std::size_t size) {
  Array<float> a;
  try {
    a = Array<float>::ensure(value);
  } catch (const py::error_already_set&) {
    a = Array<float>();
  }
  if (!a) throw py::value_error(what + ": expected an array of numbers, got " + std::string(py::str(py::repr(value))));
  if (a.ndim() == 0 && size == 1) return a;
  if (a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != size) {
    throw py::value_error(what + " must have size " + std::to_string(size) + ", shape (" + std::to_string(size) +
                          ",), got shape " + shape_text(a));
  }
  return a;
}

/// The Python class TeamPolicy: nn::TeamPolicy over its own copy of a team vector.
class TeamPolicy {
 public:
  TeamPolicy(const Task& task, const Agents& agents, const py::handle& params, const py::handle& hidden)
      : agents_(agents), hidden_(parse_hidden(hidden, "TeamPolicy")), layout_(actor_layout(task, hidden_)) {
    const auto a = as_array<float>(params, "TeamPolicy: params", {static_cast<py::ssize_t>(layout_.num_parameters())});
    params_.assign(a.data(), a.data() + a.size());
    policy_ = std::make_unique<nn::TeamPolicy<float>>(layout_, std::span<const float>(params_));
  }

  [[nodiscard]] const Agents& agents() const noexcept { return agents_; }
  [[nodiscard]] const std::vector<std::size_t>& hidden() const noexcept { return hidden_; }
  [[nodiscard]] const std::vector<float>& parameters() const noexcept { return params_; }

  py::array_t<float> act_agent(std::size_t i, const py::handle& observation, const std::string& what) {
    const auto obs = vector_argument(observation, what + ": observation of " + agents_.names[i],
                                     agents_.observation_sizes[i]);
    py::array_t<float> action(static_cast<py::ssize_t>(agents_.action_sizes[i]));
    policy_->act(i, std::span<const float>(obs.data(), agents_.observation_sizes[i]),
                 std::span<float>(action.mutable_data(), agents_.action_sizes[i]));
    return action;
  }

  py::dict act(const PerAgentArg& observations) {
    py::dict actions;
    agents_.for_each_value(observations, "act", "observation", [&](std::size_t i, const py::object& o) {
      actions[py::str(agents_.names[i])] = act_agent(i, o, "act");
    });
    return actions;
  }

 private:
  Agents agents_;
  std::vector<std::size_t> hidden_;
  nn::TeamLayout layout_;
  std::vector<float> params_;
  std::unique_ptr<nn::TeamPolicy<float>> policy_;  // views params_, which never reallocates
};

/// The Python class Env.
class Env {
 public:
  Env(const std::string& name, const IntArg& episode_length)
      : Env(name, build_task(name, positive_count(episode_length, "make: episode_length"))) {}
  // A copy would share the running episode: Python holds each Env once.
  Env(const Env&) = delete;
  Env& operator=(const Env&) = delete;
  Env(Env&&) = default;
  Env& operator=(Env&&) = default;
  ~Env() = default;

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] const Agents& agents() const noexcept { return agents_; }
  [[nodiscard]] const Task& task() const noexcept { return *task_; }
  [[nodiscard]] const std::vector<std::string>& descriptor_names() const noexcept { return descriptor_names_; }
  [[nodiscard]] bool live() const noexcept { return phase_ == Phase::live; }

  std::size_t agent(const py::handle& a, const std::string& what) const { return agents_.index(a, what); }

  py::tuple reset(const SeedArg& seed_arg, const OptionsArg& options_arg) {
    const py::object& seed = seed_arg;
    const py::object& options = options_arg;
    if (!options.is_none() && !(py::isinstance<py::dict>(options) && py::len(options) == 0)) {
      throw py::value_error("reset: options are not supported (the tasks take none), got " +
                            std::string(py::str(py::repr(options))));
    }
    if (py::isinstance<Rng>(seed)) rng_ = seed.cast<Rng>();  // e.g. Algorithm.ask()'s streams.split(j)
    else if (!seed.is_none()) rng_ = Rng(parse_seed(seed, "reset: seed"));
    // A failure leaves the episode unusable: nothing counts as live until reset succeeds.
    phase_ = Phase::failed;
    problem_ = "the reset did not complete";
    task_->reset(rng_);
    t_ = 0;
    constexpr auto no_step = static_cast<std::size_t>(-1);
    if (std::string why = task_->check_outputs("after reset", no_step); !why.empty()) {
      problem_ = why;
      throw std::runtime_error("reset: " + why);
    }
    phase_ = Phase::live;
    return py::make_tuple(observations(), infos());
  }

  py::tuple step(const PerAgentArg& actions) {
    require_live("step");
    std::vector<float> joint;
    std::vector<std::size_t> offsets;
    std::size_t total = 0;
    for (std::size_t size : agents_.action_sizes) {
      offsets.push_back(total);
      total += size;
    }
    joint.resize(total);
    agents_.for_each_value(actions, "step", "action", [&](std::size_t i, const py::object& value) {
      const std::string what = "step: action of " + agents_.names[i];
      const auto a = vector_argument(value, what, agents_.action_sizes[i]);
      const float* u = a.data();
      for (std::size_t k = 0; k < agents_.action_sizes[i]; ++k) {
        if (!std::isfinite(u[k])) {
          throw py::value_error(what + ", component " + std::to_string(k) + " is " +
                                std::string(py::str(py::float_(u[k]))) +
                                "; actions must be finite");
        }
        // What env::evaluate does to every action component before the step.
        joint[offsets[i] + k] = static_cast<float>(std::clamp(static_cast<double>(u[k]), -1.0, 1.0));
      }
    });

    const env::StepResult r = task_->step(std::span<const float>(joint));
    std::string why;
    if (!r.valid) {
      why = "environment step failed at step " + std::to_string(t_) + ": " + r.problem;
    } else if (!std::isfinite(r.reward)) {
      why = "non-finite reward (" + std::to_string(r.reward) + ") at step " + std::to_string(t_);
    } else {
      why = task_->check_outputs("after step", t_);
    }
    if (!why.empty()) {
      phase_ = Phase::failed;
      problem_ = why;
      throw std::runtime_error("step: " + why + "; the episode is over, call reset()");
    }
    ++t_;
    const bool truncated = t_ >= task_->episode_length();
    if (r.terminated || truncated) {
      phase_ = Phase::over;
      problem_ = r.terminated ? "terminated at step " + std::to_string(t_) : "truncated at step " + std::to_string(t_);
    }
    py::dict rewards, terminations, truncations;
    for (const auto& n : agents_.names) {
      rewards[py::str(n)] = py::float_(r.reward);
      terminations[py::str(n)] = py::bool_(r.terminated);
      truncations[py::str(n)] = py::bool_(truncated);
    }
    return py::make_tuple(observations(), rewards, terminations, truncations, infos());
  }

  py::array_t<float> state(const char* what) const {
    require_started(what);
    return float_array(task_->state());
  }

  [[nodiscard]] std::size_t steps() const noexcept { return t_; }

  py::dict rollout(const ArrayArg& teams, const ArrayArg& seeds, bool transitions, const WidthsArg& hidden,
                   double action_noise, const IntArg& threads) const {
    const nn::TeamLayout layout = actor_layout(*task_, parse_hidden(hidden, "rollout"));
    const auto size = static_cast<py::ssize_t>(layout.num_parameters());
    const auto team_array = as_array<float>(teams, "rollout: teams (one team vector of team_size() floats per row)",
                                            {-1, size});
    const auto n = static_cast<std::size_t>(team_array.shape(0));
    const std::vector<std::uint64_t> seed_values = parse_seeds(seeds, n);
    const std::size_t thread_count = positive_count(threads, "rollout: threads");
    if (!(std::isfinite(action_noise) && action_noise >= 0.0)) {
      throw py::value_error("rollout: action_noise must be finite and >= 0, got " + std::to_string(action_noise));
    }

    // Copies: the arrays may change under another Python thread while the GIL is released.
    const std::vector<float> team_values(team_array.data(), team_array.data() + team_array.size());
    std::vector<Rng> rngs;
    rngs.reserve(n);
    for (std::uint64_t s : seed_values) rngs.emplace_back(s);
    env::RolloutOptions options;
    options.episode_length = task_->episode_length();
    options.action_noise = action_noise;
    options.record_transitions = transitions;

    std::vector<env::EpisodeResult> results;
    {
      py::gil_scoped_release release;
      // More threads than teams would only copy environments that never run.
      results = task_->rollout(layout, team_values, rngs, options, std::max<std::size_t>(1, std::min(thread_count, n)));
    }

    return results_dict(results, task_->feature_size(), transitions);
  }

 private:
  enum class Phase { unset, live, over, failed };

  Env(std::string name, BuiltTask built)
      : name_(std::move(name)),
        task_(std::move(built.task)),
        descriptor_names_(std::move(built.descriptor_names)),
        agents_(*task_) {}

  static std::uint64_t parse_seed(const py::handle& seed, const std::string& what) {
    return u64_argument(seed, what, ", a miqd.Rng or None");
  }

  // Seeds as unsigned 64-bit integers, from any array of integers (never rounded floats).
  static std::vector<std::uint64_t> parse_seeds(const py::handle& seeds, std::size_t n) {
    const std::string what = "rollout: seeds (one unsigned integer per team)";
    py::array a;
    try {
      a = py::array::ensure(seeds);
    } catch (const py::error_already_set&) {
      a = py::array();
    }
    if (!a) {
      throw py::value_error(what + ": expected an array of integers, got " + std::string(py::str(py::repr(seeds))));
    }
    const char kind = a.dtype().kind();
    if (a.size() > 0 && kind != 'i' && kind != 'u') {
      throw py::value_error(what + ": expected integers, got dtype " + std::string(py::str(a.dtype())));
    }
    if (a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != n) {
      throw py::value_error(what + " must have shape (" + std::to_string(n) + ",) like teams' rows, got " +
                            shape_text(a));
    }
    std::vector<std::uint64_t> out(n);
    if (n == 0) return out;
    if (kind == 'i') {
      const auto s = Array<std::int64_t>::ensure(a);
      for (std::size_t j = 0; j < n; ++j) {
        if (s.data()[j] < 0) {
          throw py::value_error(what + ": seed " + std::to_string(j) + " is negative (" + std::to_string(s.data()[j]) +
                                ")");
        }
        out[j] = static_cast<std::uint64_t>(s.data()[j]);
      }
    } else {
      const auto s = Array<std::uint64_t>::ensure(a);
      std::copy(s.data(), s.data() + n, out.begin());
    }
    return out;
  }


  void require_started(const char* what) const {
    if (phase_ == Phase::unset) throw std::runtime_error(std::string(what) + ": no episode yet; call reset() first");
  }

  void require_live(const char* what) const {
    require_started(what);
    if (phase_ == Phase::over) {
      throw std::runtime_error(std::string(what) + ": the episode is over (" + problem_ + "); call reset() first");
    }
    if (phase_ == Phase::failed) {
      throw std::runtime_error(std::string(what) + ": the episode failed (" + problem_ + "); call reset() first");
    }
  }

  py::dict observations() const {
    py::dict obs;
    for (std::size_t i = 0; i < agents_.size(); ++i) {
      obs[py::str(agents_.names[i])] = float_array(task_->observation(i));
    }
    return obs;
  }

  // Every agent's info holds the same two arrays (one object each, not one per agent).
  py::dict infos() const {
    const auto features = float_array(task_->features());
    const auto state = float_array(task_->state());
    py::dict infos;
    for (const auto& n : agents_.names) {
      py::dict info;
      info["features"] = features;
      info["state"] = state;
      info["step"] = t_;
      infos[py::str(n)] = info;
    }
    return infos;
  }

  std::string name_;
  std::shared_ptr<Task> task_;
  std::vector<std::string> descriptor_names_;
  Agents agents_;
  Rng rng_{0};
  Phase phase_ = Phase::unset;
  std::size_t t_ = 0;
  std::string problem_;  // why the episode is over or failed
};

py::list names_list(const std::vector<std::string>& names) {
  py::list l;
  for (const auto& n : names) l.append(n);
  return l;
}

py::object lowest_reward_object(const Task& task) {
  const auto r = task.lowest_step_reward();
  return r ? py::object(py::float_(*r)) : py::object(py::none());
}

py::dict task_facts(const std::string& name, const Task& task, const std::vector<std::string>& axes) {
  const Agents agents(task);
  const env::DescriptorBox box = task.descriptor_box();
  py::dict d;
  d["name"] = name;
  d["agents"] = agents.size();
  d["observation_sizes"] = agents.observation_sizes;
  d["action_sizes"] = agents.action_sizes;
  d["state_size"] = task.state_size();
  d["descriptor_size"] = task.feature_size();
  d["descriptor_names"] = axes;
  d["descriptor_lower"] = box.lower;
  d["descriptor_upper"] = box.upper;
  d["lowest_step_reward"] = lowest_reward_object(task);
  d["archive_auto"] = run::archive_text(run::parse_archive("auto", task.feature_size()));
  d["episode_length"] = task.episode_length();
  return d;
}

py::tuple bounds_tuple(const std::vector<float>& lower, const std::vector<float>& upper) {
  return py::make_tuple(vector_array(lower), vector_array(upper));
}

/// gymnasium.spaces.Box(lower, upper), for code that expects PettingZoo's spaces.
py::object gymnasium_box(const py::tuple& bounds, const char* what) {
  py::object gymnasium;
  try {
    gymnasium = py::module_::import("gymnasium");
  } catch (const py::error_already_set& e) {
    if (!e.matches(PyExc_ImportError)) throw;
    PyErr_SetString(PyExc_ImportError,
                    (std::string(what) + " needs the gymnasium package; " + what +
                     "_bounds(agent) gives the same box as two numpy arrays")
                        .c_str());
    throw py::error_already_set();
  }
  const py::object float32 = py::module_::import("numpy").attr("float32");
  return gymnasium.attr("spaces").attr("Box")(bounds[0], bounds[1], py::arg("dtype") = float32);
}

}  // namespace

void bind_tasks(py::module_& m) {
  const std::string names = join(run::task_names());
  const std::size_t default_length = run::Config{}.episode_length;
  const std::string default_text = std::to_string(default_length);

  // Both classes are registered before any method, so that signatures name them as Python types.
  py::class_<TeamPolicy> policy_class(m, "TeamPolicy",
                                      R"doc(A team's decentralised policy: each agent acts on its own observation.

The C++ ``nn::TeamPolicy`` over a copy of a flat team vector laid out as the library's loops
lay out their actors (``TeamLayout::actors``): agent after agent, each an MLP of
``observation_size -> hidden... -> action_size`` with relu hidden layers and a tanh output
(actions in [-1, 1]), each layer's weight matrix (out x in, column-major) followed by its
bias. Deterministic: it is the policy ``Env.rollout`` runs (without its action noise), and
archives' elites are such vectors.

Parameters
----------
env : Env
    The task the team acts in (for the agents' sizes).
params : array_like of float32, shape (env.team_size(hidden),)
    The team vector (copied).
hidden : sequence of int, default (64, 64)
    Hidden layer widths, shared by every agent; () gives linear (tanh) policies.

Raises
------
ValueError
    When ``params`` has the wrong shape (the message gives the expected size).
)doc");

  py::class_<Env> env_class(m, "Env", (R"doc(A task of miqd-run as a PettingZoo-style parallel multi-agent environment.

Build it with ``make(name, episode_length)``. Every agent acts at every step; the team
shares one reward. Agents are named ``"agent_0"``, ``"agent_1"``, ...; methods taking an
agent accept the name or the index.

Observations, actions and states are float32 numpy arrays (copies); actions are in
[-1, 1] per component (larger values are clipped, as the library's rollouts do). An episode
is ``obs, infos = env.reset(seed)`` then ``env.step(actions)`` until a termination or the
truncation at ``episode_length`` steps:

.. code-block:: python

    env = miqd.make("halfcheetah-2x3", episode_length=100)
    policy = miqd.TeamPolicy(env, params)          # params: a team vector of env.team_size()
    obs, infos = env.reset(seed=3)
    fitness = 0.0
    while env.agents:
        obs, rewards, terminations, truncations, infos = env.step(policy.act(obs))
        fitness += rewards["agent_0"]
    # == env.rollout(params[None, :], [3])["fitness"][0], bit for bit

``reset(seed)`` starts from ``miqd::Rng(seed)`` exactly as the library's rollout
(``env::evaluate``) does, so such a loop gives the episode ``Env.rollout`` gives for that
seed (without action noise): the same observations, actions, rewards and features, hence the
same fitness (the sum of the rewards, in float64) and descriptor (the mean of the features
``phi(s_1) .. phi(s_T)`` of the states the steps reached, summed in float64 and rounded
to float32; the reset state's feature is not in it, paper eq. 15).

The tasks: )doc" + names + R"doc(.
)doc")
                                .c_str());

  policy_class
      .def(py::init([](const Env& e, const ArrayArg& params, const WidthsArg& hidden) {
             return TeamPolicy(e.task(), e.agents(), params, hidden);
           }),
           py::arg("env"), py::arg("params"), py::arg("hidden") = py::make_tuple(64, 64))
      .def("act", &TeamPolicy::act, py::arg("observations"),
           R"doc(The team's actions for the agents' observations.

Parameters
----------
observations : dict or sequence
    Agent (name such as ``"agent_0"``, or index) -> observation, every agent once, or the
    observations in agent order (what ``Env.reset`` and ``Env.step`` return); each of
    ``observation_size(agent)`` floats (converted to float32).

Returns
-------
dict of str to numpy.ndarray
    Agent name -> action, float32 of shape (action_size(agent),), in [-1, 1].

Raises
------
ValueError
    When an agent is missing or unknown, or an observation has the wrong size.
)doc")
      .def(
          "act_agent",
          [](TeamPolicy& p, const AgentArg& agent, const ArrayArg& observation) {
            return p.act_agent(p.agents().index(agent, "act_agent"), observation, "act_agent");
          },
          py::arg("agent"), py::arg("observation"),
          R"doc(One agent's action (float32, shape (action_size(agent),)) for its observation.

Parameters
----------
agent : str or int
    ``"agent_0"`` ... or the agent's index.
observation : array_like of float32, shape (observation_size(agent),)
)doc")
      .def_property_readonly(
          "agents", [](const TeamPolicy& p) { return names_list(p.agents().names); },
          "The agents' names, ``['agent_0', ...]``.")
      .def_property_readonly(
          "num_agents", [](const TeamPolicy& p) { return p.agents().size(); }, "Number of agents.")
      .def_property_readonly(
          "hidden", [](const TeamPolicy& p) { return py::tuple(py::cast(p.hidden())); },
          "Hidden layer widths of every agent's network (tuple of int).")
      .def_property_readonly(
          "num_parameters", [](const TeamPolicy& p) { return p.parameters().size(); },
          "Size of the team vector, ``Env.team_size(hidden)``.")
      .def_property_readonly(
          "parameters", [](const TeamPolicy& p) { return vector_array(p.parameters()); },
          "A copy of the team vector (float32, shape (num_parameters,)).")
      .def("__repr__", [](const TeamPolicy& p) {
        std::string h;
        for (std::size_t w : p.hidden()) h += (h.empty() ? "" : ", ") + std::to_string(w);
        return "<miqd.TeamPolicy: " + std::to_string(p.agents().size()) + " agents, hidden (" + h + "), " +
               std::to_string(p.parameters().size()) + " parameters>";
      });

  env_class
      .def(py::init([](const std::string& name, const IntArg& episode_length) { return Env(name, episode_length); }),
           py::arg("name"), py::arg("episode_length") = default_length, "The same as ``make(name, episode_length)``.")
      .def_property_readonly("name", &Env::name, "The task's name, as ``make()`` took it.")
      .def_property_readonly(
          "possible_agents", [](const Env& e) { return names_list(e.agents().names); },
          "Every agent's name, ``['agent_0', ...]``, in agent order.")
      .def_property_readonly(
          "agents", [](const Env& e) { return e.live() ? names_list(e.agents().names) : py::list(); },
          R"doc(The agents of the running episode: every agent's name while an episode runs; [] before
the first ``reset()`` and once the episode has ended (terminated, truncated or failed), so
that ``while env.agents:`` runs one episode.)doc")
      .def_property_readonly(
          "num_agents", [](const Env& e) { return e.agents().size(); },
          "The team's size, ``len(possible_agents)`` (it stays so between episodes).")
      .def_property_readonly(
          "max_num_agents", [](const Env& e) { return e.agents().size(); }, "The team's size, as ``num_agents``.")
      .def_property_readonly(
          "state_size", [](const Env& e) { return e.task().state_size(); },
          "Size of the global state ``state()`` (for centralised critics).")
      .def_property_readonly(
          "descriptor_size", [](const Env& e) { return e.task().feature_size(); },
          "Dimension of the behaviour descriptor, the size of each step's ``features``.")
      .def_property_readonly(
          "descriptor_names", [](const Env& e) { return names_list(e.descriptor_names()); },
          "The descriptor's axes, e.g. ``['foot 0 contact', 'foot 1 contact']``.")
      .def_property_readonly(
          "descriptor_bounds",
          [](const Env& e) {
            const env::DescriptorBox box = e.task().descriptor_box();
            return py::make_tuple(vector_array(box.lower), vector_array(box.upper));
          },
          "``(lower, upper)``: the box the descriptors lie in, two float64 arrays of shape (descriptor_size,).")
      .def_property_readonly(
          "lowest_step_reward", [](const Env& e) { return lowest_reward_object(e.task()); },
          "The lowest reward one step is expected to give (float), None where the task declares none.")
      .def_property_readonly(
          "episode_length", [](const Env& e) { return e.task().episode_length(); },
          "Steps per episode: the truncation.")
      .def_property_readonly(
          "steps", &Env::steps, "Steps taken in the current (or last) episode.")
      .def_property_readonly(
          "metadata",
          [](const Env& e) {
            py::dict d;
            d["name"] = e.name();
            d["render_modes"] = py::list();
            return d;
          },
          "PettingZoo's metadata: the task's name; no render modes.")
      .def_property_readonly(
          "render_mode", [](const Env&) { return py::none(); }, "None: the tasks do not render.")
      .def(
          "observation_size",
          [](const Env& e, const AgentArg& a) { return e.task().observation_size(e.agent(a, "observation_size")); },
          py::arg("agent"), "Size of the agent's observation (agent: name or index).")
      .def(
          "action_size",
          [](const Env& e, const AgentArg& a) { return e.task().action_size(e.agent(a, "action_size")); },
          py::arg("agent"), "Size of the agent's action (agent: name or index).")
      .def(
          "action_bounds",
          [](const Env& e, const AgentArg& a) {
            const std::size_t n = e.task().action_size(e.agent(a, "action_bounds"));
            return bounds_tuple(std::vector<float>(n, -1.0f), std::vector<float>(n, 1.0f));
          },
          py::arg("agent"),
          R"doc(``(low, high)``: the agent's action box, float32 arrays of shape (action_size(agent),), all -1 and 1.

Every task takes actions in [-1, 1] per component (MaMuJoCo maps them onto the actuators'
control ranges); ``step`` clips larger ones, as the library's rollouts do.)doc")
      .def(
          "observation_bounds",
          [](const Env& e, const AgentArg& a) {
            const ObservationBox box = e.task().observation_box(e.agent(a, "observation_bounds"));
            return bounds_tuple(box.lower, box.upper);
          },
          py::arg("agent"),
          R"doc(``(low, high)``: bounds of the agent's observation, float32 arrays of shape (observation_size(agent),).

-inf and inf where the task guarantees nothing. coop-point's observation ``[x, v, t / T]``
is bounded by its dynamics: ``|x| <= bound + step_size`` (the episode ends at the first step
out of the box), ``|v| <= step_size``, ``0 <= t / T <= 1``.)doc")
      .def(
          "action_space",
          [](const Env& e, const AgentArg& a) {
            const std::size_t n = e.task().action_size(e.agent(a, "action_space"));
            return gymnasium_box(bounds_tuple(std::vector<float>(n, -1.0f), std::vector<float>(n, 1.0f)), "action");
          },
          py::arg("agent"),
          "``gymnasium.spaces.Box`` of ``action_bounds(agent)`` (float32); needs the gymnasium package.")
      .def(
          "observation_space",
          [](const Env& e, const AgentArg& a) {
            const ObservationBox box = e.task().observation_box(e.agent(a, "observation_space"));
            return gymnasium_box(bounds_tuple(box.lower, box.upper), "observation");
          },
          py::arg("agent"),
          "``gymnasium.spaces.Box`` of ``observation_bounds(agent)`` (float32); needs the gymnasium package.")
      .def(
          "team_size",
          [](const Env& e, const WidthsArg& hidden) {
            return actor_layout(e.task(), parse_hidden(hidden, "team_size")).num_parameters();
          },
          py::arg("hidden") = py::make_tuple(64, 64),
          R"doc(Size P of a team vector of this task for actors with these hidden widths.

Parameters
----------
hidden : sequence of int, default (64, 64)
    Hidden layer widths of every agent's network (the library's ``actor_hidden``).

Returns
-------
int
    The sum over agents of the MLP ``observation_size -> hidden... -> action_size``'s weights
    and biases.)doc")
      .def("reset", &Env::reset, py::arg("seed") = py::none(), py::arg("options") = py::none(),
           R"doc(Starts an episode.

Parameters
----------
seed : int in [0, 2**64), miqd.Rng or None
    The episode's random stream is ``miqd::Rng(seed)`` (a ``miqd.Rng``: a copy of that
    stream, e.g. ``Algorithm.ask()["streams"].split(j)``), which the reset draws from exactly
    as the library's rollout does (so that ``rollout(..., seeds=[seed])`` runs this episode).
    None continues the env's stream where the last reset left it (a new env's stream is
    ``miqd::Rng(0)``): still reproducible, not from the system's entropy.
options : None
    Accepted for PettingZoo; the tasks take no options.

Returns
-------
observations : dict of str to numpy.ndarray
    Agent name -> observation, float32 of shape (observation_size(agent),).
infos : dict of str to dict
    Agent name -> ``{"features": phi(s_0), "state": s_0, "step": 0}``: the feature of the
    reset state (float32, shape (descriptor_size,); not part of the descriptor) and the
    global state (float32, shape (state_size,)); every agent's dict holds the same two arrays.

Raises
------
ValueError
    For a negative or too large seed, or options.
RuntimeError
    When the reset state holds NaN or inf (the message says where).
)doc")
      .def("step", &Env::step, py::arg("actions"),
           R"doc(One step of the team.

Parameters
----------
actions : dict or sequence
    Agent (name or index) -> action, every agent once, or the actions in agent order; each
    of ``action_size(agent)`` numbers (converted to float32; a number for an action of size
    1). Components outside [-1, 1] are clipped to it, as the library's rollouts do.

Returns
-------
observations : dict of str to numpy.ndarray
    Agent name -> observation after the step, float32 of shape (observation_size(agent),).
rewards : dict of str to float
    The team's shared reward, the same float (float64) for every agent.
terminations : dict of str to bool
    Whether the step reached a true terminal state (e.g. the robot fell), for every agent.
truncations : dict of str to bool
    Whether the episode reached ``episode_length`` steps (true with a termination on the
    last step too, as Gymnasium's time limit does).
infos : dict of str to dict
    Agent name -> ``{"features": phi(s_{t+1}), "state": s_{t+1}, "step": t + 1}``: the
    per-step descriptor feature of the state the step reached (float32, shape
    (descriptor_size,); e.g. 1 per foot touching the ground; the episode's descriptor is its
    mean over the steps), the global state (float32, shape (state_size,)) and the number of
    steps taken; every agent's dict holds the same two arrays.

Raises
------
ValueError
    When an agent is missing or unknown, an action has the wrong size (the message names
    the agent and both sizes) or holds NaN or inf (the message names the agent and the
    component); the episode is left as it was.
RuntimeError
    Before ``reset()``, after the episode ended, and when the physics produced NaN or inf
    (the message is the task's; the episode is then over).
)doc")
      .def(
          "state", [](const Env& e) { return e.state("state"); },
          "The global state of the current step, float32 of shape (state_size,) (a copy); RuntimeError before reset().")
      .def(
          "close", [](const Env&) {}, "Does nothing: the tasks hold no window or file (PettingZoo's API).")
      .def("rollout", &Env::rollout, py::arg("teams"), py::arg("seeds"), py::arg("transitions") = false,
           py::arg("hidden") = py::make_tuple(64, 64), py::arg("action_noise") = 0.0, py::arg("threads") = 1,
           R"doc(Evaluates teams, one episode each, in C++ threads (the library's ``parallel::Evaluator``).

Episode j runs team j's ``TeamPolicy`` with ``env::evaluate`` from the stream
``miqd::Rng(seeds[j])`` for ``episode_length`` steps (or until a termination). The results
do not depend on ``threads``, and an episode equals the one a ``reset(seed=seeds[j])`` /
``step`` loop of ``TeamPolicy(env, teams[j], hidden)`` gives when ``action_noise`` is 0.
The GIL is released while the episodes run.

Parameters
----------
teams : array_like of float32, shape (n, team_size(hidden))
    One team vector per row.
seeds : array_like of unsigned int, shape (n,)
    Team j's stream.
transitions : bool, default False
    Whether to return every step of every episode.
hidden : sequence of int, default (64, 64)
    Hidden layer widths of the teams' networks.
action_noise : float, default 0.0
    Standard deviation of the Gaussian noise added to every action component (drawn from
    the episode's stream after the reset) before clipping to [-1, 1].
threads : int, default 1
    Number of threads (at most n are used).

Returns
-------
dict
    - ``fitness``: float64 (n,), the sum of the rewards; -inf for an invalid episode;
    - ``descriptors``: float32 (n, descriptor_size), the mean of the features of the states
      the steps reached (paper eq. 15);
    - ``valid``: bool (n,), False where NaN or inf appeared (the episode then stopped there);
    - ``problem``: list of n str, empty where valid, else what went wrong and at which step;
    - ``steps``: int64 (n,), steps taken;
    - ``terminated``: bool (n,), whether the episode ended in a true terminal state;
    - ``transitions`` (with transitions=True): a list of n dicts, one per episode of T steps,
      of ``states`` (T, state_size), ``observations`` (T, sum of observation sizes: the
      agents' observations side by side in agent order), ``actions`` (T, sum of action sizes:
      the actions applied, noise added and clipped), ``rewards`` (T,), ``next_states``,
      ``next_observations``, ``dones`` (T,): 1 for a true terminal, ``features`` (T,
      descriptor_size): phi(s_{t+1}), all float32, with ``steps``, ``observation_sizes`` and
      ``action_sizes`` (lists of int).

Raises
------
ValueError
    When ``teams`` does not have team_size(hidden) columns (the message gives it), ``seeds``
    does not hold n non-negative integers, ``threads`` < 1, or ``action_noise`` is negative
    or not finite.
)doc")
      .def(
          "policy",
          [](const Env& e, const ArrayArg& params, const WidthsArg& hidden) {
            return TeamPolicy(e.task(), e.agents(), params, hidden);
          },
          py::arg("params"), py::arg("hidden") = py::make_tuple(64, 64),
          "``TeamPolicy(env, params, hidden)``: the team vector ``params`` as a policy of this task.")
      .def("__repr__", [](const Env& e) {
        return "<miqd.Env " + e.name() + ": " + std::to_string(e.agents().size()) + " agents, episode_length " +
               std::to_string(e.task().episode_length()) + ">";
      });

  // After the classes, so that the signatures name them as Python types.
  m.def(
      "tasks",
      []() {
        py::list out;
        for (const auto& name : run::task_names()) {
          run::with_task(name, run::Config{}.episode_length, [&](auto&& e, const std::vector<std::string>& axes) {
            using E = std::remove_cvref_t<decltype(e)>;
            const TaskOf<E> task{E(std::forward<decltype(e)>(e))};
            out.append(task_facts(name, task, axes));
            return 0;
          });
        }
        return out;
      },
      (R"doc(The tasks miqd-run offers (``miqd-run --list``), in its order.

Returns
-------
list of dict
    One dict per task, with keys

    - ``name`` (str): what ``make()`` and ``miqd-run --task`` take;
    - ``agents`` (int): the number of agents;
    - ``observation_sizes``, ``action_sizes`` (list of int): per agent, in agent order;
    - ``state_size`` (int): size of the global state (``Env.state()``);
    - ``descriptor_size`` (int): dimension of the behaviour descriptor (the size of the
      per-step feature, e.g. one foot contact per foot);
    - ``descriptor_names`` (list of str): the descriptor's axes;
    - ``descriptor_lower``, ``descriptor_upper`` (list of float): the box the descriptors
      lie in (where archives built without bounds are put);
    - ``lowest_step_reward`` (float or None): the lowest reward a step is expected to give
      (the QD-score's offset is this times the episode length), None where the task
      declares none;
    - ``archive_auto`` (str): the archive ``--archive auto`` gives, e.g. ``"grid:32x32"``;
    - ``episode_length`` (int): miqd-run's default episode length ()doc" +
       default_text + R"doc( steps).
)doc")
          .c_str());

  m.def(
      "make", [](const std::string& name, const IntArg& episode_length) { return Env(name, episode_length); },
      py::arg("name"), py::arg("episode_length") = default_length,
      (R"doc(Builds task ``name`` as miqd-run builds it, as a parallel multi-agent environment.

Parameters
----------
name : str
    One of )doc" +
       names + R"doc( (``tasks()`` describes them).
episode_length : int, default )doc" +
       default_text + R"doc(
    Steps per episode (the truncation; miqd-run's ``--episode-length``). The MaMuJoCo tasks
    are Gymnasium's v4 robots, whose usual length is 1000.

Returns
-------
Env

Raises
------
ValueError
    For an unknown name (the message lists the accepted ones) or an episode length < 1.
)doc")
          .c_str());
}

}  // namespace miqd_python
