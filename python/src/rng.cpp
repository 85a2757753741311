// miqd.Rng: the library's random stream (xoshiro256** seeded through SplitMix64) for
// Python, so that a task written in Python draws the very numbers a C++ task draws from the
// same stream: an episode's reset and its action noise (Algorithm.ask()'s "streams").
#include <array>
#include <cstdint>
#include <cstdio>
#include <string>

#include <miqd/core/rng.hpp>

#include "bindings.hpp"

namespace miqd_python {
namespace {

using miqd::Rng;

std::uint64_t to_u64(const py::handle& obj, const std::string& what) { return u64_argument(obj, what); }

/// The draw count of a `size` argument: None (one scalar) or a non-negative integer.
py::ssize_t to_size(const py::handle& size, const std::string& what) {
  const auto n = to_u64(size, what);
  if (n > (std::uint64_t{1} << 40)) throw py::value_error(what + " is too large: " + std::to_string(n));
  return static_cast<py::ssize_t>(n);
}

/// `count` draws of `draw` in order, as a float64 array, or one Python float for None.
template <class Draw>
py::object draws(const py::object& size, const std::string& what, Draw&& draw) {
  if (size.is_none()) return py::float_(draw());
  const py::ssize_t n = to_size(size, what);
  py::array_t<double> out(n);
  double* p = out.mutable_data();
  for (py::ssize_t i = 0; i < n; ++i) p[i] = draw();
  return out;
}

py::tuple state_tuple(const Rng& r) {
  const auto& s = r.state();
  return py::make_tuple(py::int_(s[0]), py::int_(s[1]), py::int_(s[2]), py::int_(s[3]));
}

Rng from_state(const py::handle& obj, const std::string& what) {
  const auto items = py::reinterpret_borrow<py::sequence>(obj);
  if (!py::isinstance<py::sequence>(obj) || py::len(items) != 4)
    throw py::value_error(what + " must be a sequence of 4 unsigned 64-bit integers (Rng.state)");
  std::array<std::uint64_t, 4> s{};
  for (std::size_t k = 0; k < 4; ++k) s[k] = to_u64(items[k], what + "[" + std::to_string(k) + "]");
  if (s == std::array<std::uint64_t, 4>{}) throw py::value_error(what + ": the all-zero state is not a stream");
  Rng r;
  r.set_state(s);
  return r;
}

}  // namespace

void bind_rng(py::module_& m) {
  py::class_<Rng> rng(m, "Rng", R"doc(The library's seeded, splittable random stream (``miqd::Rng``).

xoshiro256** seeded through SplitMix64, with the library's own distributions, so a draw
here is the draw the C++ code makes from the same stream, on every platform. It is what a
task written in Python needs to give exactly the run a C++ task gives: ``Algorithm.ask()``
returns the batch's ``streams``, and team j's episode uses ``streams.split(j)``, its reset
drawing first and the action noise after (see ``Algorithm.ask``).

.. code-block:: python

    root = miqd.Rng(42)
    child = root.split(3)          # stream 3 of root; root does not advance
    u = child.uniform(-0.05, 0.05)
    z = child.normal(size=4)       # four standard normals, in order, as float64
)doc");
  rng.def(py::init([](const py::object& seed, const py::object& stream) {
            const auto s = to_u64(seed, "Rng: seed");
            return stream.is_none() ? Rng(s) : Rng(s, to_u64(stream, "Rng: stream"));
          }),
          py::arg("seed") = 0, py::arg("stream") = py::none(),
          R"doc(``Rng(seed)`` is ``miqd::Rng(seed)``; ``Rng(seed, stream)`` is ``miqd::Rng(seed, stream)``,
stream ``stream`` under ``seed``. Both are integers in [0, 2**64).)doc")
      .def(
          "split", [](const Rng& r, const py::object& key) { return r.split(to_u64(key, "split: key")); },
          py::arg("key"),
          "The child stream ``key`` (an integer in [0, 2**64)); this stream does not advance, so equal keys give "
          "equal children.")
      .def(
          "uniform",
          [](Rng& r, double low, double high, const py::object& size) {
            return draws(size, "uniform: size", [&] { return r.uniform(low, high); });
          },
          py::arg("low") = 0.0, py::arg("high") = 1.0, py::arg("size") = py::none(),
          "Uniform in [low, high): low + (high - low) u with u of 53 random bits. One float, or ``size`` draws "
          "in order as a float64 array.")
      .def(
          "normal",
          [](Rng& r, double mean, double std, const py::object& size) {
            return draws(size, "normal: size", [&] { return r.normal(mean, std); });
          },
          py::arg("mean") = 0.0, py::arg("std") = 1.0, py::arg("size") = py::none(),
          "Normal deviates mean + std z (Box-Muller, one uniform pair per draw, nothing cached). One float, or "
          "``size`` draws in order as a float64 array.")
      .def(
          "integers",
          [](Rng& r, const py::object& n_obj, const py::object& size) -> py::object {
            const auto n = to_u64(n_obj, "integers: n");
            if (n == 0) throw py::value_error("integers: n must be positive, got 0");
            if (size.is_none()) return py::int_(r.uniform_int(n));
            const py::ssize_t count = to_size(size, "integers: size");
            py::array_t<std::uint64_t> out(count);
            for (py::ssize_t i = 0; i < count; ++i) out.mutable_data()[i] = r.uniform_int(n);
            return out;
          },
          py::arg("n"), py::arg("size") = py::none(),
          "Unbiased uniform integers in [0, n) (``uniform_int``, Lemire's method). One int, or ``size`` draws as a "
          "uint64 array.")
      .def(
          "bits", [](Rng& r) { return py::int_(r()); },
          "The next raw 64-bit output, an int in [0, 2**64).")
      .def_property(
          "state", [](const Rng& r) { return state_tuple(r); },
          [](Rng& r, const py::object& s) { r = from_state(s, "Rng.state"); },
          "The generator's four 64-bit words (a tuple of ints); assigning one restores a saved stream.")
      .def("copy", [](const Rng& r) { return r; }, "An independent copy at the same point of the stream.")
      .def("__copy__", [](const Rng& r) { return r; })
      .def("__deepcopy__", [](const Rng& r, const py::dict&) { return r; }, py::arg("memo"))
      .def(py::pickle([](const Rng& r) { return state_tuple(r); },
                      [](const py::tuple& t) { return from_state(t, "Rng: pickled state"); }))
      .def("__eq__", [](const Rng& a, const py::object& b) {
        return py::isinstance<Rng>(b) && a == b.cast<const Rng&>();
      })
      .def("__repr__", [](const Rng& r) {
        const auto& s = r.state();
        char text[96];
        std::snprintf(text, sizeof text, "<miqd.Rng state %016llx...>", static_cast<unsigned long long>(s[0]));
        return std::string(text);
      });
  rng.attr("__hash__") = py::none();  // mutable: equal now, different after a draw
}

}  // namespace miqd_python
