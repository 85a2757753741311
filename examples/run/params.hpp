// Every hyper-parameter of miqd-run's algorithms, by name: read from the "params" object
// of a config file (unknown keys and wrong types refused, naming the key) and written back
// into the run's config.json. One field list per parameter struct serves both directions.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <miqd/io/csv.hpp>
#include <nlohmann/json.hpp>

#include "algorithms.hpp"
#include "usage_error.hpp"

namespace run {

namespace detail {

// Reads the fields a struct's field list names from one JSON object; a key the list does
// not name is refused with the accepted ones.
class ParamsReader {
 public:
  ParamsReader(const nlohmann::json& j, std::string where) : j_(j), where_(std::move(where)) {
    if (!j_.is_object()) throw UsageError(where_ + " must be a JSON object, got " + j_.dump());
  }
  template <class T>
  void operator()(const char* key, T& field) {
    accepted_.push_back(key);
    if (!j_.contains(key)) return;
    read(j_.at(key), where_ + "." + key, field);
    if constexpr (std::is_same_v<T, double>) check_fraction(key, field);
  }
  template <class F>
  void object(const char* key, F&& fields) {
    accepted_.push_back(key);
    if (!j_.contains(key)) return;
    ParamsReader sub(j_.at(key), where_ + "." + key);
    fields(sub);
    sub.finish();
  }
  // An earlier spelling of fields that now sit elsewhere (params.pg.matd3.batch_size is
  // params.pg.batch_size): read into the same fields, refused where the current spelling
  // of a key is given too. Written back in the current spelling only.
  template <class F>
  void legacy_object(const char* key, F&& fields) {
    accepted_.push_back(key);
    if (!j_.contains(key)) return;
    const nlohmann::json& sub = j_.at(key);
    if (sub.is_object()) {
      for (auto it = sub.begin(); it != sub.end(); ++it) {
        if (j_.contains(it.key()))
          throw UsageError(where_ + ": '" + key + "." + it.key() + "' and '" + it.key() + "' are both given ('" +
                           key + "' is the earlier spelling of the same fields)");
      }
    }
    ParamsReader r(sub, where_ + "." + key);
    fields(r);
    r.finish();
  }
  template <class T>
  void legacy(const char* key, T& field, const char* now) {
    if (j_.contains(key) && j_.contains(now))
      throw UsageError(where_ + ": '" + key + "' and '" + now + "' are both given ('" + key +
                       "' is the earlier spelling of '" + now + "')");
    (*this)(key, field);
  }
  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (std::find(accepted_.begin(), accepted_.end(), it.key()) != accepted_.end()) continue;
      std::string list;
      for (const auto& a : accepted_) list += " " + a;
      throw UsageError(where_ + ": unknown key '" + it.key() + "'; accepted:" + list);
    }
  }

 private:
  // The shares of the batch and the probabilities are fractions: refused here, naming the
  // key, rather than by the emitter whose own share they leave negative.
  void check_fraction(const std::string& key, double x) const {
    const bool positive = key == "elite_fraction";  // a CEM refit on no elite is undefined
    if (key != "share" && key != "injection_share" && key != "crossover_probability" && key != "swap_probability" &&
        !positive)
      return;
    if (x < 0 || x > 1 || (positive && x == 0))
    {
      std::string got;
      miqd::io::detail::append_number(got, x);
      throw UsageError(where_ + "." + key + " must be a fraction " + (positive ? "in (0, 1]" : "in [0, 1]") +
                       ", got " + got);
    }
  }
  static void read(const nlohmann::json& v, const std::string& what, double& x) {
    if (!v.is_number() || !std::isfinite(v.get<double>())) throw UsageError(what + " must be a finite number, got " + v.dump());
    x = v.get<double>();
  }
  static void read(const nlohmann::json& v, const std::string& what, std::size_t& x) {
    if (!v.is_number_unsigned()) throw UsageError(what + " must be an unsigned integer, got " + v.dump());
    x = v.get<std::size_t>();
  }
  // null: unset (the part derives the value, e.g. DCG-ME's reward offset from the task).
  static void read(const nlohmann::json& v, const std::string& what, std::optional<double>& x) {
    if (v.is_null()) {
      x.reset();
      return;
    }
    double d = 0;
    read(v, what + " (a number, or null for the task's)", d);
    x = d;
  }
  static void read(const nlohmann::json& v, const std::string& what, bool& x) {
    if (!v.is_boolean()) throw UsageError(what + " must be true or false, got " + v.dump());
    x = v.get<bool>();
  }
  static void read(const nlohmann::json& v, const std::string& what, std::vector<std::size_t>& x) {
    if (!v.is_array()) throw UsageError(what + " must be an array of unsigned integers, got " + v.dump());
    std::vector<std::size_t> out;
    for (const auto& e : v) {
      if (!e.is_number_unsigned() || e.get<std::size_t>() == 0) {
        throw UsageError(what + " must hold positive integers, got " + v.dump());
      }
      out.push_back(e.get<std::size_t>());
    }
    x = std::move(out);
  }
  static void read(const nlohmann::json& v, const std::string& what, std::vector<double>& x) {
    if (!v.is_array()) throw UsageError(what + " must be an array of numbers, got " + v.dump());
    std::vector<double> out;
    for (const auto& e : v) {
      if (!e.is_number() || !std::isfinite(e.get<double>())) {
        throw UsageError(what + " must hold finite numbers, got " + v.dump());
      }
      out.push_back(e.get<double>());
    }
    x = std::move(out);
  }
  static void read(const nlohmann::json& v, const std::string& what, miqd::intrinsic::DescriptorSource& x) {
    const std::string s = v.is_string() ? v.get<std::string>() : std::string();
    if (s == "feature") x = miqd::intrinsic::DescriptorSource::feature;
    else if (s == "fragment") x = miqd::intrinsic::DescriptorSource::fragment;
    else if (s == "episode") x = miqd::intrinsic::DescriptorSource::episode;
    else throw UsageError(what + " must be \"feature\", \"fragment\" or \"episode\", got " + v.dump());
  }
  static void read(const nlohmann::json& v, const std::string& what, miqd::algorithm::TargetDescriptor& x) {
    const std::string s = v.is_string() ? v.get<std::string>() : std::string();
    if (s == "archive_elite") x = miqd::algorithm::TargetDescriptor::archive_elite;
    else if (s == "uniform_box") x = miqd::algorithm::TargetDescriptor::uniform_box;
    else throw UsageError(what + " must be \"archive_elite\" or \"uniform_box\", got " + v.dump());
  }

  static void read(const nlohmann::json& v, const std::string& what, miqd::algorithm::IntrinsicScale& x) {
    const std::string s = v.is_string() ? v.get<std::string>() : std::string();
    if (s == "none") x = miqd::algorithm::IntrinsicScale::none;
    else if (s == "reward_std") x = miqd::algorithm::IntrinsicScale::reward_std;
    else throw UsageError(what + " must be \"none\" or \"reward_std\", got " + v.dump());
  }
  static void read(const nlohmann::json& v, const std::string& what, miqd::algorithm::CemParents& x) {
    const std::string s = v.is_string() ? v.get<std::string>() : std::string();
    if (s == "batch") x = miqd::algorithm::CemParents::batch;
    else if (s == "own_samples") x = miqd::algorithm::CemParents::own_samples;
    else if (s == "others") x = miqd::algorithm::CemParents::others;
    else throw UsageError(what + " must be \"batch\", \"own_samples\" or \"others\", got " + v.dump());
  }

  const nlohmann::json& j_;
  std::string where_;
  std::vector<std::string> accepted_;
};

// Writes the same fields into a JSON object.
class ParamsWriter {
 public:
  explicit ParamsWriter(nlohmann::json& j) : j_(j) { j_ = nlohmann::json::object(); }
  template <class T>
  void operator()(const char* key, const T& field) {
    if constexpr (std::is_same_v<T, miqd::algorithm::TargetDescriptor>) {
      j_[key] = field == miqd::algorithm::TargetDescriptor::archive_elite ? "archive_elite" : "uniform_box";
    } else if constexpr (std::is_same_v<T, miqd::algorithm::CemParents>) {
      j_[key] = field == miqd::algorithm::CemParents::batch         ? "batch"
                : field == miqd::algorithm::CemParents::own_samples ? "own_samples"
                                                                    : "others";
    } else if constexpr (std::is_same_v<T, miqd::algorithm::IntrinsicScale>) {
      j_[key] = field == miqd::algorithm::IntrinsicScale::none ? "none" : "reward_std";
    } else if constexpr (std::is_same_v<T, std::optional<double>>) {
      j_[key] = field ? nlohmann::json(*field) : nlohmann::json(nullptr);
    } else if constexpr (std::is_same_v<T, miqd::intrinsic::DescriptorSource>) {
      j_[key] = field == miqd::intrinsic::DescriptorSource::feature    ? "feature"
                : field == miqd::intrinsic::DescriptorSource::fragment ? "fragment"
                                                                       : "episode";
    } else {
      j_[key] = field;
    }
  }
  template <class F>
  void object(const char* key, F&& fields) {
    ParamsWriter sub(j_[key]);
    fields(sub);
  }
  /// Earlier spellings are not written.
  template <class F>
  void legacy_object(const char*, F&&) {}
  template <class T>
  void legacy(const char*, const T&, const char*) {}

 private:
  nlohmann::json& j_;
};

// The field lists. `P` is the struct or the same struct const (for writing).
template <class V, class P>
void fields_critic(V& v, P& p) {
  v("hidden_sizes", p.hidden_sizes);
  v("learning_rate", p.learning_rate);
  v("gamma", p.gamma);
  v("tau", p.tau);
  v("reward_scale", p.reward_scale);
}
template <class V, class P>
void fields_smoothing(V& v, P& p) {
  v("noise_std", p.noise_std);
  v("noise_clip", p.noise_clip);
}
// The critic and its training, the same names in every gradient emitter that has them.
template <class V, class P>
void fields_critic_training(V& v, P& p) {
  v("batch_size", p.batch_size);
  v.object("critic", [&](auto& s) { fields_critic(s, p.critic); });
  v.object("actor", [&](auto& s) {
    s("learning_rate", p.actor.learning_rate);
    s("tau", p.actor.tau);
  });
  v.object("smoothing", [&](auto& s) { fields_smoothing(s, p.smoothing); });
  v("policy_delay", p.policy_delay);
  v("critic_target_every_step", p.critic_target_every_step);
}
template <class V, class P>
void fields_pg_operator(V& v, P& p) {
  v("steps", p.steps);
  v("learning_rate", p.learning_rate);
  v("batch_size", p.batch_size);
}
template <class V, class P>
void fields_pg(V& v, P& p) {
  v("share", p.share);
  v("inject_greedy_actor", p.inject_greedy_actor);
  v("critic_steps", p.critic_steps);
  v("buffer_capacity", p.buffer_capacity);
  fields_critic_training(v, p);
  v.legacy_object("matd3", [&](auto& s) { fields_critic_training(s, p); });
  v.object("policy_gradient", [&](auto& s) { fields_pg_operator(s, p.policy_gradient); });
  v.object("novelty", [&](auto& s) {
    s("k", p.novelty.k);
    s("capacity", p.novelty.capacity);
    s("threshold", p.novelty.threshold);
    s("scale", p.novelty.scale);
    s("source", p.novelty.source);
  });
  v("half_window", p.fragments.half_window);
  v("intrinsic_weight", p.intrinsic_weight);  // lambda where the reward is added (RewardUse::add)
}
template <class V, class P>
void fields_dcg(V& v, P& p) {
  v("share", p.share);
  v("injection_share", p.injection_share);
  v("critic_steps", p.critic_steps);
  v("buffer_capacity", p.buffer_capacity);
  v("lengthscale", p.lengthscale);
  v("reward_offset", p.reward_offset);
  v("descriptor_lower", p.descriptor_lower);
  v("descriptor_upper", p.descriptor_upper);
  fields_critic_training(v, p);
  v.legacy_object("matd3", [&](auto& s) { fields_critic_training(s, p); });
  v.object("policy_gradient", [&](auto& s) { fields_pg_operator(s, p.policy_gradient); });
}
template <class V, class S>
void fields_miqd(V& v, S& s) {
  auto& p = s.miqd;
  v("share", p.share);
  v("critic_steps", p.critic_steps);
  v("batch_size", p.batch_size);
  v("buffer_capacity", p.buffer_capacity);
  v("intrinsic_weight", p.intrinsic_weight);
  v("intrinsic_scale", p.intrinsic_scale);
  v.legacy("mi_weight", p.intrinsic_weight, "intrinsic_weight");
  v.legacy("mi_scale", p.intrinsic_scale, "intrinsic_scale");
  v("target", p.target);
  v("target_groups", p.target_groups);
  v("half_window", s.fragments.half_window);
  v("target_teams", s.target_teams);
  v.object("critic", [&](auto& c) { fields_critic(c, p.critic); });
  v.object("smoothing", [&](auto& c) { fields_smoothing(c, p.smoothing); });
  v.object("mine", [&](auto& c) {
    c("hidden", p.mine.hidden);
    c("lr", p.mine.lr);
    c("alpha", p.mine.alpha);
    c("max_grad_norm", p.mine.max_grad_norm);
  });
  v.object("policy_gradient", [&](auto& c) { fields_pg_operator(c, p.policy_gradient); });
}
template <class V, class P>
void fields_cem(V& v, P& p) {
  v("share", p.share);
  v("initial_variance", p.cem.initial_variance);
  v("elite_fraction", p.cem.elite_fraction);
  v("noise_initial", p.cem.noise_initial);
  v("noise_final", p.cem.noise_final);
  v("noise_decay", p.cem.noise_decay);
  v("parents", p.parents);
}
template <class V, class P>
void fields_ga(V& v, P& p) {
  v("crossover_probability", p.crossover_probability);
  v("swap_probability", p.crossover.swap_probability);
  v("iso_sigma", p.mutation.iso_sigma);
  v("line_sigma", p.mutation.line_sigma);
}
template <class V, class A>
void fields_all(V& v, A& a) {
  v.object("loop", [&](auto& s) {
    s("actor_hidden", a.loop.actor_hidden);
    s("init_gain", a.loop.init_gain);
    s("action_noise", a.loop.action_noise);
  });
  v.object("ga", [&](auto& s) { fields_ga(s, a.emitters.ga); });
  v.object("pg", [&](auto& s) { fields_pg(s, a.emitters.pg); });
  v.object("dcg", [&](auto& s) { fields_dcg(s, a.emitters.dcg); });
  v.object("dcrl", [&](auto& s) { fields_dcg(s, a.emitters.dcrl); });
  v.object("miqd", [&](auto& s) { fields_miqd(s, a.emitters); });
  v.object("cem", [&](auto& s) { fields_cem(s, a.emitters.cem); });
}

}  // namespace detail

/// Sets the fields `j` names (a "params" object); `where` prefixes messages.
inline void read_params(AlgorithmSettings& a, const nlohmann::json& j, const std::string& where) {
  detail::ParamsReader r(j, where);
  detail::fields_all(r, a);
  r.finish();
}

/// Every field, as the "params" object of config.json.
inline nlohmann::json write_params(const AlgorithmSettings& a) {
  nlohmann::json j;
  detail::ParamsWriter w(j);
  detail::fields_all(w, a);
  return j;
}

/// A "params" object (as a checkpoint's identity holds it, in any spelling read_params
/// accepts) in the current spelling, every field written: the form two runs' parameters
/// are compared in. @throws UsageError when it does not read.
inline nlohmann::json canonical_params(const nlohmann::json& j) {
  AlgorithmSettings a;
  read_params(a, j, "params");
  return write_params(a);
}

}  // namespace run
