// miqd.Algorithm, miqd.algorithms() and the run program (miqd.run(), Run.evaluate()) for
// Python. The program is miqd-run's own (run/program.hpp), compiled into the module, so that
// a run started from Python is the run miqd-run gives with the same settings.
#include <algorithm>
#include <chrono>
#include <cstring>
#include <csignal>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "run/program.hpp"

#include "bindings.hpp"

namespace miqd_python {
namespace {

using run::Config;

/// A JSON value as the Python object json.loads gives.
py::object to_python(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

/// A Python object (dict, list, numbers, strings) as JSON, through json.dumps: what the
/// config file would hold. `what` names it in messages.
nlohmann::json to_json(const py::handle& obj, const std::string& what) {
  std::string text;
  try {
    text = py::module_::import("json").attr("dumps")(obj).cast<std::string>();
  } catch (const py::error_already_set& e) {
    throw py::value_error(what + ": not representable as JSON (" + std::string(e.what()) + ")");
  }
  return nlohmann::json::parse(text);
}

/// The metrics.csv row of `row` as a dict: the same columns, counts as ints.
py::dict row_dict(const run::Row& row, std::size_t emitters) {
  const run::MetricsCsv csv("metrics.csv", emitters);  // names and values only: nothing is opened
  const auto& columns = csv.columns();
  const auto values = csv.values(row);
  py::dict d;
  for (std::size_t k = 0; k < columns.size(); ++k) {
    const std::string& c = columns[k];
    const bool count = c == "iteration" || c == "evaluations" || c == "added" || c == "improved" || c == "invalid" ||
                       c.ends_with("_offspring") || c.ends_with("_added") || c.ends_with("_improved");
    if (count) d[py::str(c)] = py::int_(static_cast<long long>(values[k]));
    else d[py::str(c)] = py::float_(values[k]);
  }
  return d;
}

/// A float32 numpy array of `shape` holding a copy of `data`.
py::array_t<float> float_array(const float* data, std::vector<py::ssize_t> shape) {
  py::array_t<float> a(shape);
  std::size_t n = 1;
  for (const auto s : shape) n *= static_cast<std::size_t>(s);
  if (n != 0) std::memcpy(a.mutable_data(), data, n * sizeof(float));
  return a;
}

/// One column-major (rows x steps) array from a (steps, rows) array of `t`.
std::vector<float> column_major(const py::dict& t, const char* key, std::size_t steps, std::size_t rows,
                                const std::string& where) {
  if (!t.contains(key)) throw py::value_error(where + ": missing '" + key + "'");
  const auto a = rows == 1 && py::array::ensure(t[key]).ndim() == 1
                     ? as_array<float>(t[key], where + "['" + key + "']", {static_cast<py::ssize_t>(steps)})
                     : as_array<float>(t[key], where + "['" + key + "']",
                                       {static_cast<py::ssize_t>(steps), static_cast<py::ssize_t>(rows)});
  return std::vector<float>(a.data(), a.data() + steps * rows);
}

/**
 * The results dict `results` (fitness, descriptors; optionally valid, problem, steps,
 * transitions) as the loop's results, checked against the batch of `n` teams.
 */
std::vector<miqd::env::EpisodeResult> results_from(const py::handle& obj, std::size_t n, std::size_t dims,
                                                   const std::vector<std::size_t>& obs_sizes,
                                                   const std::vector<std::size_t>& act_sizes, std::size_t state_size,
                                                   bool need_transitions) {
  if (!py::isinstance<py::dict>(obj))
    throw py::value_error("tell: results must be a dict with 'fitness' and 'descriptors' (and 'transitions' for this "
                          "algorithm), as Algorithm.evaluate() returns");
  const auto d = py::reinterpret_borrow<py::dict>(obj);
  for (const char* key : {"fitness", "descriptors"})
    if (!d.contains(key)) throw py::value_error(std::string("tell: results has no '") + key + "'");
  const auto rows = static_cast<py::ssize_t>(n);
  const auto fitness = as_array<double>(d["fitness"], "tell: results['fitness']", {rows});
  const auto descriptors =
      as_array<float>(d["descriptors"], "tell: results['descriptors']", {rows, static_cast<py::ssize_t>(dims)});
  std::optional<Array<bool>> valid;
  if (d.contains("valid")) valid = as_array<bool>(d["valid"], "tell: results['valid']", {rows});
  std::vector<miqd::env::EpisodeResult> out(n);
  std::size_t obs_total = 0, act_total = 0;
  for (auto s : obs_sizes) obs_total += s;
  for (auto s : act_sizes) act_total += s;
  py::list transitions;
  if (need_transitions) {
    if (!d.contains("transitions"))
      throw py::value_error("tell: this algorithm learns from transitions: results needs 'transitions', one dict per "
                            "team (rollout(..., transitions=True) gives them)");
    transitions = py::list(d["transitions"]);
    if (transitions.size() != n)
      throw py::value_error("tell: results['transitions'] has " + std::to_string(transitions.size()) +
                            " entries for a batch of " + std::to_string(n) + " teams");
  }
  for (std::size_t j = 0; j < n; ++j) {
    auto& r = out[j];
    r.fitness = fitness.at(static_cast<py::ssize_t>(j));
    r.descriptor.assign(descriptors.data(static_cast<py::ssize_t>(j), 0),
                        descriptors.data(static_cast<py::ssize_t>(j), 0) + dims);
    r.valid = valid ? valid->at(static_cast<py::ssize_t>(j)) : true;
    if (!r.valid) r.problem = "reported invalid by the caller";
    if (need_transitions) {
      const std::string where = "tell: results['transitions'][" + std::to_string(j) + "]";
      if (!py::isinstance<py::dict>(transitions[j])) throw py::value_error(where + " must be a dict of arrays");
      const auto t = py::reinterpret_borrow<py::dict>(transitions[j]);
      if (!t.contains("rewards")) throw py::value_error(where + ": missing 'rewards'");
      const auto steps = static_cast<std::size_t>(py::array::ensure(t["rewards"]).size());
      auto& tr = r.transitions;
      tr.steps = steps;
      tr.state_size = state_size;
      tr.observation_size = obs_total;
      tr.action_size = act_total;
      tr.feature_size = dims;
      tr.observation_sizes = obs_sizes;
      tr.action_sizes = act_sizes;
      tr.states = column_major(t, "states", steps, state_size, where);
      tr.observations = column_major(t, "observations", steps, obs_total, where);
      tr.actions = column_major(t, "actions", steps, act_total, where);
      tr.rewards = column_major(t, "rewards", steps, 1, where);
      tr.next_states = column_major(t, "next_states", steps, state_size, where);
      tr.next_observations = column_major(t, "next_observations", steps, obs_total, where);
      tr.dones = column_major(t, "dones", steps, 1, where);
      tr.features = column_major(t, "features", steps, dims, where);
      r.steps = steps;
      r.terminated = steps > 0 && tr.dones.back() != 0.0f;
    } else if (d.contains("steps")) {
      r.steps = static_cast<std::size_t>(as_array<std::int64_t>(d["steps"], "tell: results['steps']", {rows})
                                             .at(static_cast<py::ssize_t>(j)));
    }
  }
  return out;
}

/// What Python sees of one algorithm's loop, whatever its C++ types.
class AnyAlgorithm {
 public:
  virtual ~AnyAlgorithm() = default;
  virtual py::dict initialise() = 0;
  virtual py::dict step() = 0;
  virtual py::dict ask() = 0;
  virtual py::dict evaluate_pending() = 0;
  virtual py::dict tell(const py::handle& results) = 0;
  virtual void save(const std::string& path) const = 0;
  virtual void load_file(const std::string& path) = 0;
  virtual void load_folder(const std::string& folder) = 0;
  virtual py::dict metrics() const = 0;
  virtual py::dict archive() const = 0;
  virtual py::list history() const = 0;
  virtual std::size_t iteration() const = 0;
  virtual std::size_t evaluations() const = 0;
  virtual bool initialised() const = 0;
  virtual bool pending() const = 0;
  virtual double fitness_offset() const = 0;
  virtual std::size_t team_size() const = 0;
  virtual py::dict layout() const = 0;
  virtual const Config& config() const = 0;
};

template <class Loop>
class Model final : public AnyAlgorithm {
 public:
  Model(std::unique_ptr<Loop> loop, Config cfg) : loop_(std::move(loop)), cfg_(std::move(cfg)) {}

  py::dict initialise() override {
    if (initialised()) throw py::value_error("initialise: the algorithm is already initialised");
    miqd::algorithm::IterationStats stats;
    {
      py::gil_scoped_release release;
      stats = loop_->initialise();
    }
    return record(stats, false);
  }

  py::dict step() override {
    if (!initialised()) (void)initialise();
    if (loop_->pending())
      throw std::runtime_error("step: a batch was asked and not told; tell() its results first");
    miqd::algorithm::IterationStats stats;
    {
      py::gil_scoped_release release;
      stats = loop_->step();
    }
    return record(stats, true);
  }

  py::dict ask() override {
    const miqd::algorithm::EvaluationRequest* req = nullptr;
    {
      py::gil_scoped_release release;  // an iteration's emitters train their critics here
      req = &loop_->ask();
    }
    py::dict d;
    const auto n = static_cast<py::ssize_t>(req->teams.cols());
    const auto p = static_cast<py::ssize_t>(req->teams.rows());
    // Column j of the column-major P x n batch is row j of a row-major (n, P) array.
    d["teams"] = float_array(req->teams.data(), {n, p});
    d["iteration"] = req->iteration;
    d["episode_length"] = req->options.episode_length;
    d["action_noise"] = req->options.action_noise;
    d["transitions"] = req->options.record_transitions;
    d["streams"] = py::cast(req->streams);  // a copy: team j's episode stream is streams.split(j)
    return d;
  }

  py::dict evaluate_pending() override {
    if (!loop_->pending()) throw std::runtime_error("evaluate: no batch is pending; ask() for one first");
    const auto& req = loop_->request();
    std::vector<miqd::env::EpisodeResult> results;
    {
      py::gil_scoped_release release;
      results = loop_->evaluate_pending();
    }
    return results_dict(results, loop_->environment().feature_size(), req.options.record_transitions);
  }

  py::dict tell(const py::handle& obj) override {
    if (!loop_->pending()) throw std::runtime_error("tell: no batch is pending; ask() for one first");
    const auto& req = loop_->request();
    const auto& env = loop_->environment();
    std::vector<std::size_t> obs, act;
    for (std::size_t i = 0; i < env.num_agents(); ++i) {
      obs.push_back(env.observation_size(i));
      act.push_back(env.action_size(i));
    }
    auto results = results_from(obj, static_cast<std::size_t>(req.teams.cols()), env.feature_size(), obs, act,
                                env.state_size(), req.options.record_transitions);
    const bool initialisation = loop_->evaluations() == 0;
    miqd::algorithm::IterationStats stats;
    {
      py::gil_scoped_release release;
      stats = loop_->tell(std::move(results));
    }
    return record(stats, !initialisation);
  }

  void save(const std::string& path) const override {
    if (loop_->pending()) throw std::runtime_error("save: a batch was asked and not told; tell() its results first");
    if (!initialised()) throw std::runtime_error("save: nothing to save before initialise()");
    miqd::io::CheckpointWriter writer(path);
    py::gil_scoped_release release;
    write_checkpoint(writer, *loop_, cfg_, rows_, origins_);
  }

  void load_file(const std::string& path) override {
    py::gil_scoped_release release;
    adopt(load_checkpoint_file(*loop_, cfg_, path, "load"));
  }

  void load_folder(const std::string& folder) override {
    py::gil_scoped_release release;
    adopt(load_checkpoint(*loop_, cfg_, folder, "resume"));
  }

  py::dict metrics() const override {
    const auto m = loop_->metrics();
    py::dict d;
    d["qd_score"] = m.qd_score;
    d["coverage"] = m.coverage;
    d["max_fitness"] = m.max_fitness;
    return d;
  }

  py::dict archive() const override {
    const auto& a = loop_->archive();
    // In increasing cell order, as archive/cells.npy holds them (the archive keeps them in
    // the order they were filled).
    std::vector<std::size_t> cells(a.occupied_cells().begin(), a.occupied_cells().end());
    std::sort(cells.begin(), cells.end());
    const auto n = static_cast<py::ssize_t>(cells.size());
    const auto dims = static_cast<py::ssize_t>(a.descriptor_size());
    const auto size = static_cast<py::ssize_t>(a.solution_size());
    py::array_t<std::int64_t> cell(n);
    py::array_t<double> fitness(n);
    py::array_t<float> descriptors({n, dims});
    py::array_t<float> solutions({n, size});
    for (py::ssize_t i = 0; i < n; ++i) {
      const std::size_t c = cells[static_cast<std::size_t>(i)];
      cell.mutable_at(i) = static_cast<std::int64_t>(c);
      fitness.mutable_at(i) = a.fitness(c);
      const auto desc = a.descriptor(c);
      std::copy(desc.begin(), desc.end(), descriptors.mutable_data(i, 0));
      const auto sol = a.solution(c);
      std::copy(sol.begin(), sol.end(), solutions.mutable_data(i, 0));
    }
    py::dict d;
    d["cells"] = cell;
    d["fitness"] = fitness;
    d["descriptors"] = descriptors;
    d["solutions"] = solutions;
    d["capacity"] = a.capacity();
    return d;
  }

  py::list history() const override {
    py::list l;
    for (const auto& r : rows_) l.append(row_dict(r, emitters()));
    return l;
  }

  std::size_t iteration() const override { return loop_->iteration(); }
  std::size_t evaluations() const override { return loop_->evaluations(); }
  bool initialised() const override { return loop_->evaluations() != 0; }
  bool pending() const override { return loop_->pending(); }
  double fitness_offset() const override { return loop_->fitness_offset(); }
  std::size_t team_size() const override { return loop_->layout().num_parameters(); }
  py::dict layout() const override {
    const auto& env = loop_->environment();
    std::vector<std::size_t> obs, act;
    for (std::size_t i = 0; i < env.num_agents(); ++i) {
      obs.push_back(env.observation_size(i));
      act.push_back(env.action_size(i));
    }
    py::dict d;
    d["observation_sizes"] = obs;
    d["action_sizes"] = act;
    d["hidden"] = cfg_.params.loop.actor_hidden;
    d["parameters"] = loop_->layout().num_parameters();
    return d;
  }
  const Config& config() const override { return cfg_; }

 private:
  std::size_t emitters() const { return loop_->emitter_counts().size(); }

  /// Adds the row of an iteration just run to the history, as miqd-run does.
  py::dict record(const miqd::algorithm::IterationStats& stats, bool learned) {
    const double seconds = rows_.empty() ? 0.0 : rows_.back().seconds;
    rows_.push_back(run::to_row(stats, seconds + elapsed()));
    if (learned) run::add_learning(rows_.back(), *loop_);
    origins_.observe(loop_->archive(), loop_->iteration());
    return row_dict(rows_.back(), emitters());
  }

  /// Seconds since the last row (the run's clock counts only time spent in iterations).
  double elapsed() {
    const auto now = std::chrono::steady_clock::now();
    const double s = last_ ? std::chrono::duration<double>(now - *last_).count() : 0.0;
    last_ = now;
    return s;
  }

  void adopt(Loaded loaded) {
    rows_ = std::move(loaded.rows);
    rows_.resize(std::min<std::size_t>(rows_.size(), loop_->iteration() + 1));
    origins_ = std::move(loaded.origins);
  }

  std::unique_ptr<Loop> loop_;
  Config cfg_;
  std::vector<run::Row> rows_;
  run::EliteOrigins origins_;
  std::optional<std::chrono::steady_clock::time_point> last_;
};

/// Takes the loop run::with_algorithm builds (run::hand_over gives it to a use that takes
/// a std::unique_ptr) into a Model.
struct Adopt {
  std::unique_ptr<AnyAlgorithm>* out;
  const Config* cfg;
  template <class Loop>
  int operator()(std::unique_ptr<Loop> loop) {
    *out = std::make_unique<Model<Loop>>(std::move(loop), *cfg);
    return 0;
  }
};

/// Builds the algorithm `cfg` describes, as miqd-run does (the same memory check first).
std::unique_ptr<AnyAlgorithm> build(const Config& cfg) {
  std::unique_ptr<AnyAlgorithm> made;
  run::with_task(cfg.task, cfg.episode_length, [&](auto env, const std::vector<std::string>&) {
    const auto shape = run::parse_archive(cfg.archive, env.feature_size());
    refuse_too_big(cfg, env, shape);
    const std::size_t dims = env.feature_size();
    return run::with_archive(shape, dims, cfg.seed, [&](auto archive, const std::vector<int>&) {
      Adopt adopt{&made, &cfg};
      return run::with_algorithm(cfg.algo, loop_params(cfg), std::move(env), std::move(archive), cfg.params.emitters,
                                 adopt);
    });
  });
  return made;
}

/// The config of a run from the keyword arguments of Algorithm() / miqd.run(): the keys of
/// a config file (underscores for dashes), `params` the config's "params" object.
Config config_from(const std::string& algo, const py::dict& kwargs) {
  nlohmann::json j = nlohmann::json::object();
  j["algo"] = algo;
  for (const auto& [key, value] : kwargs) {
    std::string k = py::str(key);
    if (value.is_none()) continue;
    for (auto& ch : k)
      if (ch == '_') ch = '-';
    if (k == "params") {
      j["params"] = to_json(value, "params");
    } else if (py::isinstance<py::bool_>(value)) {
      throw py::value_error(py::str(key).cast<std::string>() + ": expected a number or a string, got a bool");
    } else if (py::isinstance<py::int_>(value)) {
      const auto v = value.cast<long long>();
      if (v < 0) throw py::value_error(py::str(key).cast<std::string>() + ": must be >= 0, got " + std::to_string(v));
      j[k] = static_cast<std::uint64_t>(v);
    } else {
      j[k] = py::str(value).cast<std::string>();
    }
  }
  Config cfg;
  cfg.threads = 1;  // Python: one thread unless asked (results never depend on it)
  run::apply_json(cfg, j, "Algorithm");
  return cfg;
}

/// The Python object: an AnyAlgorithm and what it was built from.
class Algorithm {
 public:
  Algorithm(const std::string& name, const py::kwargs& kwargs) {
    std::vector<std::string> names = run::algorithm_names();
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      std::string all;
      for (const auto& n : names) all += " " + n;
      throw py::value_error("Algorithm: unknown algorithm '" + name + "'; accepted:" + all);
    }
    py::dict d;
    for (const auto& [k, v] : kwargs) d[k] = v;
    const std::vector<std::string> accepted = {"task", "seed", "batch", "init_teams", "episode_length", "threads",
                                               "archive", "params"};
    for (const auto& [k, v] : d) {
      const std::string key = py::str(k);
      if (std::find(accepted.begin(), accepted.end(), key) == accepted.end()) {
        std::string all;
        for (const auto& a : accepted) all += " " + a;
        throw py::type_error("Algorithm: unexpected keyword argument '" + key + "'; accepted:" + all);
      }
    }
    const Config cfg = config_from(name, d);
    task_check(cfg.task);
    impl_ = build(cfg);
  }

  static Algorithm resume(const std::string& folder, std::optional<std::size_t> threads) {
    namespace fs = std::filesystem;
    if (!run::exists_at(fs::path(folder) / "config.json"))
      throw py::value_error("resume: '" + folder + "' holds no config.json (not a run folder)");
    Config cfg;
    run::load_file(cfg, (fs::path(folder) / "config.json").string());
    cfg.threads = threads.value_or(1);
    Algorithm a(build(cfg));
    a.impl_->load_folder(folder);
    return a;
  }

  AnyAlgorithm& operator*() const { return *impl_; }
  AnyAlgorithm* operator->() const { return impl_.get(); }

 private:
  explicit Algorithm(std::unique_ptr<AnyAlgorithm> impl) : impl_(std::move(impl)) {}
  static void task_check(const std::string& task) {
    const auto names = run::task_names();
    if (std::find(names.begin(), names.end(), task) == names.end()) {
      std::string all;
      for (const auto& n : names) all += " " + n;
      throw py::value_error("Algorithm: unknown task '" + task + "'; accepted:" + all);
    }
  }
  std::shared_ptr<AnyAlgorithm> impl_;
};

/// The replay of one elite of a run folder (Run.evaluate()).
py::dict evaluate_run(const std::string& folder, std::optional<std::size_t> cell, std::optional<std::uint64_t> seed,
                      std::optional<std::size_t> episode_length) {
  run::EvaluateRequest request;
  request.out = folder;
  request.cell = cell;
  request.seed = seed;
  request.episode_length = episode_length;
  std::optional<Replayed> r;
  {
    py::gil_scoped_release release;
    r = replay(request);
  }
  py::dict d;
  d["cell"] = r->elite.cell;
  d["archive_fitness"] = r->elite.fitness;
  d["fitness"] = r->episode.fitness;
  d["descriptor"] = float_array(r->episode.descriptor.data(), {static_cast<py::ssize_t>(r->episode.descriptor.size())});
  d["steps"] = r->episode.steps;
  d["iteration"] = r->stream.iteration ? py::object(py::int_(*r->stream.iteration)) : py::object(py::none());
  d["batch_index"] = r->stream.batch_index ? py::object(py::int_(*r->stream.batch_index)) : py::object(py::none());
  d["transitions"] = transitions_dict(r->episode.transitions);
  return d;
}

/// A command line of miqd-run's program: "miqd.run" then `args`, as main() receives it.
class CommandLineArgs {
 public:
  explicit CommandLineArgs(const std::vector<std::string>& args) : text_{"miqd.run"} {
    text_.insert(text_.end(), args.begin(), args.end());
    for (auto& a : text_) argv_.push_back(a.data());
    argv_.push_back(nullptr);
  }
  [[nodiscard]] int argc() const { return static_cast<int>(text_.size()); }
  [[nodiscard]] char** argv() { return argv_.data(); }

 private:
  std::vector<std::string> text_;
  std::vector<char*> argv_;
};

/// miqd-run's program with `args` as its command line (without the program's name), the
/// GIL released; returns its exit status.
int run_program(const std::vector<std::string>& args) {
  CommandLineArgs cl(args);
  py::gil_scoped_release release;
  std::fflush(stdout);
  const int rc = run_main(cl.argc(), cl.argv());
  std::fflush(stdout);
  std::fflush(stderr);
  return rc;
}

/// The folder `args` would train into (None: a new one the run takes), after the program's
/// own checks of the command line (a UsageError, raised as ValueError).
std::optional<std::string> parse_run(const std::vector<std::string>& args) {
  CommandLineArgs args_text(args);
  const run::CommandLine cl = run::parse_command_line(args_text.argc(), args_text.argv(), run::task_names());
  if (cl.command != run::CommandLine::Command::train)
    throw py::value_error("miqd.run: these arguments do not ask for a training run");
  if (!cl.out_given && !cl.config.resume) return std::nullopt;
  return cl.config.out;
}

}  // namespace

void bind_algorithms(py::module_& m) {
  m.def(
      "algorithms",
      [] {
        py::list l;
        for (const auto& a : run::algorithms()) {
          py::dict d;
          d["name"] = a.name;
          d["description"] = a.description;
          l.append(d);
        }
        return l;
      },
      "The algorithms of ``miqd-run --list``: a list of dicts with 'name' and 'description'.");
  m.def(
      "default_params", [] { return to_python(run::write_params(run::AlgorithmSettings{})); },
      "Every hyper-parameter with its default: the ``params`` object of a config file (and of "
      "``Algorithm(params=...)``), as config.json writes it. A dict holds only the keys it changes.");
  m.def(
      "default_config",
      [] {
        Config cfg;
        return to_python(nlohmann::json::parse(run::to_json(cfg)));
      },
      "miqd-run's defaults as config.json writes them (task, algo, seed, iterations, batch, ...).");

  py::class_<Algorithm>(m, "Algorithm", R"doc(
One algorithm of ``miqd-run --list`` on one task: the loop miqd-run runs, built from the same
settings, driven from Python.

    algo = miqd.Algorithm("miqd", task="halfcheetah-2x3", seed=1, episode_length=1000,
                          params={"miqd": {"intrinsic_weight": 0.3}}, threads=2)
    row = algo.step()          # one iteration; its metrics.csv row as a dict

Keyword arguments are the keys of miqd-run's config (underscores for dashes): task, seed,
batch, init_teams, episode_length, threads (default 1 here; results never depend on it),
archive ("auto", "grid:32x32", "cvt:1024") and params (the config's "params" object; only the
keys it changes, ``miqd.default_params()`` lists them all). Bad values raise ValueError naming
the key.
)doc")
      .def(py::init<const std::string&, const py::kwargs&>(), py::arg("name"))
      .def_static("resume", &Algorithm::resume, py::arg("folder"), py::arg("threads") = py::none(),
                  "The algorithm of a miqd-run folder at its last checkpoint, with its settings (config.json); "
                  "step() continues it as ``miqd-run --resume`` would (the folder itself is not written).")
      .def(
          "initialise", [](const Algorithm& a) { return a->initialise(); },
          "Evaluates the random initial teams and inserts them (iteration 0); returns its row. step() does it "
          "first when it was not done.")
      .def(
          "step", [](const Algorithm& a) { return a->step(); },
          "Runs one iteration (emitters, evaluation in C++ threads, insertion) and returns its metrics.csv row "
          "as a dict. Initialises first when needed.")
      .def(
          "ask", [](const Algorithm& a) { return a->ask(); },
          R"doc(The next batch to evaluate, as a dict:

- ``teams``: (n, P) float32, one flat team vector per row (``nn::TeamLayout`` order; ``TeamPolicy``
  reads it);
- ``iteration`` (0: the initialisation's random teams), ``episode_length``;
- ``action_noise``: the standard deviation of the Gaussian noise the episode adds to every action
  component before clipping to [-1, 1] (0: the deterministic actor);
- ``transitions``: whether tell() needs each episode's transitions;
- ``streams``: a ``miqd.Rng``; team j's episode uses ``streams.split(j)``, the task's reset drawing
  from it first, then, at every step, one ``normal()`` per action component in agent order
  (``a = clip(a + action_noise * z, -1, 1)``, rounded to float32) when ``action_noise`` > 0.

A task written in Python that computes the C++ task's numbers from these streams gives exactly the run
``step()`` gives (tests/python/test_python_task.py).)doc")
      .def(
          "evaluate", [](const Algorithm& a) { return a->evaluate_pending(); },
          "Evaluates the pending batch as step() would (the same episode streams) and returns the results "
          "dict tell() takes: 'fitness' (n,), 'descriptors' (n, d), 'valid', 'steps', 'problem' and, when "
          "asked for, 'transitions' (one dict of (steps, rows) float32 arrays per team).")
      .def(
          "tell", [](const Algorithm& a, const py::object& r) { return a->tell(r); }, py::arg("results"),
          "Takes the results of the pending batch (a dict as evaluate() returns: 'fitness', 'descriptors', "
          "optionally 'valid', and 'transitions' when ask() said so), inserts them and lets the emitters learn; "
          "returns the iteration's row. Nothing is inserted when the results do not fit the batch.")
      .def(
          "save", [](const Algorithm& a, const std::string& path) { a->save(path); }, py::arg("path"),
          "Writes a checkpoint (miqd-run's format: the run's identity, the metrics rows and the loop's whole "
          "state) to ``path``, atomically.")
      .def(
          "load", [](const Algorithm& a, const std::string& path) { a->load_file(path); }, py::arg("path"),
          "Loads a checkpoint written by save() (or a run folder's checkpoint.bin) of this same run (algorithm, "
          "task, seed, sizes and params); refuses another run's.")
      .def_property_readonly("metrics", [](const Algorithm& a) { return a->metrics(); },
                             "QD-score (with fitness_offset), coverage and max fitness of the archive now.")
      .def_property_readonly("archive", [](const Algorithm& a) { return a->archive(); },
                             "The elites, copied: 'cells' (int64), 'fitness' (float64), 'descriptors' and "
                             "'solutions' (float32 rows), in cell order, and 'capacity'.")
      .def_property_readonly("history", [](const Algorithm& a) { return a->history(); },
                             "Every row so far (iteration 0 first), as metrics.csv holds them.")
      .def_property_readonly("iteration", [](const Algorithm& a) { return a->iteration(); })
      .def_property_readonly("evaluations", [](const Algorithm& a) { return a->evaluations(); })
      .def_property_readonly("pending", [](const Algorithm& a) { return a->pending(); },
                             "Whether a batch was asked and not told.")
      .def_property_readonly("fitness_offset", [](const Algorithm& a) { return a->fitness_offset(); },
                             "The offset subtracted from every fitness in the QD-score (the task's lowest "
                             "per-step reward times the episode length, unless set).")
      .def_property_readonly("team_size", [](const Algorithm& a) { return a->team_size(); },
                             "P, the length of one flat team vector.")
      .def_property_readonly("layout", [](const Algorithm& a) { return a->layout(); },
                             "The team's actors: per-agent observation and action sizes, hidden widths, P.")
      .def_property_readonly(
          "config", [](const Algorithm& a) { return to_python(nlohmann::json::parse(run::to_json(a->config()))); },
          "The settings as miqd-run's config.json would hold them.");

  m.def("_run_program", &run_program, py::arg("args"),
        "miqd-run's program with this command line (no program name); returns its exit status.");
  m.def("_parse_run", &parse_run, py::arg("args"),
        "The folder miqd-run's program would train into with this command line (None: a new one), after "
        "its checks of the command line.");
  m.def(
      "_last_run_folder", [] { return g_run_folder; }, "The folder of the last run _run_program trained.");
  m.def("_evaluate_run", &evaluate_run, py::arg("folder"), py::arg("cell") = py::none(),
        py::arg("seed") = py::none(), py::arg("episode_length") = py::none(),
        "Replays one elite of a run folder as ``miqd-run evaluate`` does.");
}

}  // namespace miqd_python
