// What the binding's translation units share: the pybind11 headers, the functions that add
// each part to the module, and the conversions of numpy arguments with errors that name the
// argument.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <string>
#include <vector>

#include <miqd/env/rollout.hpp>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

namespace miqd_python {

namespace py = pybind11;

/// Rng (rng.cpp); bound first, as the others take and return it.
void bind_rng(py::module_& m);
/// tasks(), make() and Env (tasks.cpp).
void bind_tasks(py::module_& m);
/// GridArchive and CvtArchive (archives.cpp).
void bind_archives(py::module_& m);
/// algorithms(), Algorithm, the run program (algorithms.cpp).
void bind_algorithms(py::module_& m);

/// A C-contiguous array of T, converted from anything numpy reads as one (a copy only where
/// the dtype or layout differ).
template <class T>
using Array = py::array_t<T, py::array::c_style | py::array::forcecast>;

/// The shape of `a` as text, "(3, 4)".
inline std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

/**
 * `obj` as a C-contiguous array of T of `shape` (-1: any length there); a ValueError naming
 * `what` otherwise, e.g. "add: descriptors must have shape (n, 2), got (5, 3)".
 */
template <class T>
Array<T> as_array(const py::handle& obj, const std::string& what, std::initializer_list<py::ssize_t> shape) {
  Array<T> a;
  try {
    a = Array<T>::ensure(obj);
  } catch (const py::error_already_set&) {
    throw py::value_error(what + ": expected an array of numbers");
  }
  if (!a) throw py::value_error(what + ": expected an array of numbers, got " + std::string(py::str(py::type::of(obj))));
  bool ok = a.ndim() == static_cast<py::ssize_t>(shape.size());
  std::string expected = "(";
  py::ssize_t k = 0;
  for (const py::ssize_t n : shape) {
    expected += (k ? ", " : "") + (n < 0 ? std::string(k == 0 ? "n" : "m") : std::to_string(n));
    if (ok && n >= 0 && a.shape(k) != n) ok = false;
    ++k;
  }
  expected += shape.size() == 1 ? ",)" : ")";
  if (!ok) throw py::value_error(what + " must have shape " + expected + ", got " + shape_text(a));
  return a;
}

/**
 * `obj` as an unsigned 64-bit integer (a seed, a stream key): a TypeError naming `what` when
 * it is not an integer (a float is refused: a rounded seed is another stream; `alternatives`,
 * e.g. " or None", completes the message), a ValueError when it is outside [0, 2**64).
 */
inline std::uint64_t u64_argument(const py::handle& obj, const std::string& what, const char* alternatives = "") {
  if (PyBool_Check(obj.ptr()) || !PyIndex_Check(obj.ptr()))
    throw py::type_error(what + " must be an integer" + alternatives + ", got " + std::string(py::str(py::repr(obj))));
  const auto v = py::reinterpret_steal<py::int_>(PyNumber_Index(obj.ptr()));
  if (!v) throw py::error_already_set();
  const unsigned long long s = v >= py::int_(0) ? PyLong_AsUnsignedLongLong(v.ptr()) : 0;
  if (v < py::int_(0) || PyErr_Occurred()) {
    PyErr_Clear();
    throw py::value_error(what + " must be in [0, 2**64), got " + std::string(py::repr(v)));
  }
  return static_cast<std::uint64_t>(s);
}

/// A column-major rows x steps array of env::Transitions as a (steps, rows) float32 array:
/// the same memory order, step t being row t.
inline py::array_t<float> steps_array(const std::vector<float>& values, std::size_t rows, std::size_t steps) {
  py::array_t<float> a({static_cast<py::ssize_t>(steps), static_cast<py::ssize_t>(rows)});
  if (!values.empty()) std::memcpy(a.mutable_data(), values.data(), values.size() * sizeof(float));
  return a;
}

/// An episode's transitions as a dict of (steps, rows) float32 arrays (rewards and dones
/// (steps,)), with `steps` and the agents' sizes: what Env.rollout() returns per team and
/// Algorithm.tell() takes back.
inline py::dict transitions_dict(const miqd::env::Transitions& tr) {
  py::dict d;
  d["steps"] = tr.steps;
  d["states"] = steps_array(tr.states, tr.state_size, tr.steps);
  d["observations"] = steps_array(tr.observations, tr.observation_size, tr.steps);
  d["actions"] = steps_array(tr.actions, tr.action_size, tr.steps);
  d["rewards"] = steps_array(tr.rewards, 1, tr.steps).attr("reshape")(static_cast<py::ssize_t>(tr.steps));
  d["next_states"] = steps_array(tr.next_states, tr.state_size, tr.steps);
  d["next_observations"] = steps_array(tr.next_observations, tr.observation_size, tr.steps);
  d["dones"] = steps_array(tr.dones, 1, tr.steps).attr("reshape")(static_cast<py::ssize_t>(tr.steps));
  d["features"] = steps_array(tr.features, tr.feature_size, tr.steps);
  d["observation_sizes"] = std::vector<py::ssize_t>(tr.observation_sizes.begin(), tr.observation_sizes.end());
  d["action_sizes"] = std::vector<py::ssize_t>(tr.action_sizes.begin(), tr.action_sizes.end());
  return d;
}

/**
 * Episode results as one dict of arrays: fitness (n,) float64, descriptors (n, dims)
 * float32, valid, terminated (n,) bool, steps (n,) int64, problem (list of str) and, with
 * `transitions`, one transitions_dict() per episode. Env.rollout() and Algorithm.evaluate()
 * return it; Algorithm.tell() takes it.
 */
inline py::dict results_dict(const std::vector<miqd::env::EpisodeResult>& results, std::size_t dims,
                             bool transitions) {
  const auto n = static_cast<py::ssize_t>(results.size());
  py::array_t<double> fitness(n);
  py::array_t<float> descriptors({n, static_cast<py::ssize_t>(dims)});
  py::array_t<bool> valid(n), terminated(n);
  py::array_t<std::int64_t> steps(n);
  py::list problems, episodes;
  for (py::ssize_t j = 0; j < n; ++j) {
    const auto& r = results[static_cast<std::size_t>(j)];
    fitness.mutable_at(j) = r.fitness;
    for (std::size_t k = 0; k < dims; ++k)
      descriptors.mutable_at(j, static_cast<py::ssize_t>(k)) = k < r.descriptor.size() ? r.descriptor[k] : 0.0f;
    valid.mutable_at(j) = r.valid;
    terminated.mutable_at(j) = r.terminated;
    steps.mutable_at(j) = static_cast<std::int64_t>(r.steps);
    problems.append(r.problem);
    if (transitions) episodes.append(transitions_dict(r.transitions));
  }
  py::dict d;
  d["fitness"] = fitness;
  d["descriptors"] = descriptors;
  d["valid"] = valid;
  d["problem"] = problems;
  d["steps"] = steps;
  d["terminated"] = terminated;
  if (transitions) d["transitions"] = episodes;
  return d;
}

}  // namespace miqd_python
