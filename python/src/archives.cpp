// GridArchive and CvtArchive: the library's MAP-Elites archives (archive::Grid and
// archive::Cvt) for Python, with batch inserts of numpy arrays, the QD metrics, uniform
// sampling, the elites as numpy arrays, and the library's archive file format.
//
// Every array handed to Python is a copy, never a view of the archive's storage: the elites
// of the occupied cells are scattered over per-cell arrays (so an array of them is a gather
// anyway), add() rewrites that storage in place (a view would change under its reader), and
// load() replaces it (a view would dangle). Only `centroids` is shared between calls: a
// read-only copy made once, since the centroids never change.
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <system_error>
#include <tuple>
#include <utility>
#include <vector>

#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>
#include <miqd/archive/insert_status.hpp>
#include <miqd/archive/metrics.hpp>
#include <miqd/core/error.hpp>
#include <miqd/core/rng.hpp>

#include "bindings.hpp"

namespace miqd_python {
namespace {

using miqd::archive::Cvt;
using miqd::archive::CvtParams;
using miqd::archive::CvtTessellation;
using miqd::archive::Grid;
using miqd::archive::GridParams;
using miqd::archive::InsertStatus;

// ---------------------------------------------------------------------------------------
// The archive as Python holds it
// ---------------------------------------------------------------------------------------

/**
 * An archive and the lock that serialises Python's calls on it. add(), save() and load()
 * run without the GIL, so two Python threads can reach one archive at the same time; every
 * call takes the mutex, and waits for it only without the GIL (lock() below), so that the
 * thread holding it can always take the GIL back.
 */
template <class A>
struct Holder {
  explicit Holder(A a)
      : archive(std::move(a)),
        solution_dim(archive.solution_size()),
        descriptor_dim(archive.descriptor_size()),
        cells(archive.capacity()) {}

  A archive;
  // The shape, which nothing changes (load() refuses a file of another shape): read without
  // the lock to check arguments before the batch is converted.
  const std::size_t solution_dim;
  const std::size_t descriptor_dim;
  const std::size_t cells;
  std::mutex mutex;
  py::object centroids;  // CvtArchive.centroids, made on first use
};

/// Takes `h`'s lock; a thread that has to wait for it waits without the GIL.
template <class A>
std::unique_lock<std::mutex> lock(Holder<A>& h) {
  std::unique_lock<std::mutex> guard(h.mutex, std::try_to_lock);
  if (!guard.owns_lock()) {
    py::gil_scoped_release nogil;
    guard.lock();
  }
  return guard;
}

// ---------------------------------------------------------------------------------------
// Arguments
// ---------------------------------------------------------------------------------------

/// The shortest text that reads back as `x` ("0.1", "inf", "nan").
std::string number_text(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

std::string type_name(py::handle obj) { return py::str(py::type::of(obj).attr("__name__")); }

/// `obj` as an integer (anything with __index__: int, numpy integers); a ValueError naming
/// `what` otherwise. Floats are refused rather than truncated: cells=2.5 is a mistake.
long long to_integer(py::handle obj, const std::string& what) {
  auto index = py::reinterpret_steal<py::object>(PyNumber_Index(obj.ptr()));
  if (!index) {
    PyErr_Clear();
    throw py::value_error(what + " must be an integer, got " + type_name(obj));
  }
  int overflow = 0;
  const long long v = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow != 0) throw py::value_error(what + " is out of range: " + std::string(py::str(index)));
  return v;
}

/// `obj` as a count of at least `least`; a ValueError naming `what` otherwise.
std::size_t to_count(py::handle obj, const std::string& what, std::size_t least) {
  const long long v = to_integer(obj, what);
  if (v < static_cast<long long>(least)) {
    throw py::value_error(what + " must be at least " + std::to_string(least) + ", got " + std::to_string(v));
  }
  return static_cast<std::size_t>(v);
}

/// `obj` as a 64-bit seed, any integer in [0, 2**64).
std::uint64_t to_seed(py::handle obj, const std::string& what) {
  auto index = py::reinterpret_steal<py::object>(PyNumber_Index(obj.ptr()));
  if (!index) {
    PyErr_Clear();
    throw py::value_error(what + " must be an integer, got " + type_name(obj));
  }
  const unsigned long long v = PyLong_AsUnsignedLongLong(index.ptr());
  if (v == static_cast<unsigned long long>(-1) && PyErr_Occurred()) {
    PyErr_Clear();
    throw py::value_error(what + " must be in [0, 2**64), got " + std::string(py::str(index)));
  }
  return v;
}

/// A finite float argument (an offset); a ValueError naming `what` otherwise.
double to_finite(double x, const std::string& what) {
  if (!std::isfinite(x)) throw py::value_error(what + " must be finite, got " + number_text(x));
  return x;
}

/// A path argument (str, bytes or os.PathLike) as the file name the streams open.
std::string to_path(py::handle path) {
  return py::cast<std::string>(py::module_::import("os").attr("fspath")(path));
}

/// GridArchive's `cells`: one count >= 1 per descriptor dimension.
std::vector<std::size_t> grid_cells(py::handle obj) {
  const std::string what = "GridArchive: cells";
  const py::ssize_t n = py::isinstance<py::str>(obj) || py::isinstance<py::bytes>(obj)
                            ? -1
                            : (PySequence_Check(obj.ptr()) ? PySequence_Size(obj.ptr()) : -1);
  if (n < 0) {
    PyErr_Clear();
    throw py::value_error(what + " must be a sequence of cell counts, one per descriptor dimension (e.g. [32, 32]), got " +
                          type_name(obj));
  }
  if (n == 0) throw py::value_error(what + " is empty: give one cell count per descriptor dimension (e.g. [32, 32])");
  const auto seq = py::reinterpret_borrow<py::sequence>(obj);
  std::vector<std::size_t> out;
  for (py::ssize_t k = 0; k < n; ++k) {
    const py::object item = seq[static_cast<std::size_t>(k)];
    out.push_back(to_count(item, what + "[" + std::to_string(k) + "]", 1));
  }
  return out;
}

/// The bounds given as `ranges` ((dims, 2) numbers: lower and upper per dimension), checked
/// here so that the error names the argument; None gives empty bounds, which the library
/// fills with its default box, [0, 1] in every dimension.
std::pair<std::vector<double>, std::vector<double>> bounds_of(py::handle ranges, std::size_t dims,
                                                              const std::string& owner) {
  if (ranges.is_none()) return {};
  const auto r = as_array<double>(ranges, owner + ": ranges", {-1, 2});
  if (static_cast<std::size_t>(r.shape(0)) != dims) {
    throw py::value_error(owner + ": ranges has " + std::to_string(r.shape(0)) + " (lower, upper) pairs for " +
                          std::to_string(dims) + " descriptor dimensions");
  }
  std::vector<double> lower(dims), upper(dims);
  for (std::size_t k = 0; k < dims; ++k) {
    lower[k] = r.data()[2 * k];
    upper[k] = r.data()[2 * k + 1];
    if (!std::isfinite(lower[k]) || !std::isfinite(upper[k]) || !(lower[k] < upper[k])) {
      throw py::value_error(owner + ": ranges[" + std::to_string(k) + "] is (" + number_text(lower[k]) + ", " +
                            number_text(upper[k]) + "); each range needs finite lower < upper");
    }
  }
  return {std::move(lower), std::move(upper)};
}

/// CvtArchive(centroids=...): the tessellation of the given centroids (CvtTessellation's
/// constructor from centroids), the other arguments checked against them.
std::unique_ptr<Holder<Cvt>> from_centroids(const py::object& cells, const py::object& ranges,
                                            const py::object& solution_dim, const py::object& descriptor_dim,
                                            const py::object& samples, const py::object& iterations,
                                            const py::object& seed, const py::object& centroids) {
  if (!samples.is_none() || !iterations.is_none() || !seed.is_none()) {
    throw py::value_error("CvtArchive: samples, iterations and seed compute centroids; with centroids given, "
                          "leave them out");
  }
  const auto c = as_array<float>(centroids, "CvtArchive: centroids", {-1, -1});
  const auto k = static_cast<std::size_t>(c.shape(0)), d = static_cast<std::size_t>(c.shape(1));
  if (k == 0 || d == 0) throw py::value_error("CvtArchive: centroids has shape " + shape_text(c) + "; need (cells >= 1, "
                                              "descriptor_dim >= 1)");
  if (!cells.is_none() && to_count(cells, "CvtArchive: cells", 1) != k) {
    throw py::value_error("CvtArchive: cells is " + std::string(py::str(cells)) + " but centroids has " +
                          std::to_string(k) + " rows");
  }
  if (!descriptor_dim.is_none() && to_count(descriptor_dim, "CvtArchive: descriptor_dim", 1) != d) {
    throw py::value_error("CvtArchive: descriptor_dim is " + std::string(py::str(descriptor_dim)) +
                          " but centroids has " + std::to_string(d) + " columns");
  }
  auto [lower, upper] = bounds_of(ranges, d, "CvtArchive");
  if (lower.empty()) {
    lower.assign(d, 0.0);
    upper.assign(d, 1.0);
  }
  const std::size_t s = to_count(solution_dim, "CvtArchive: solution_dim", 1);
  CvtTessellation t = [&] {
    try {
      return CvtTessellation(std::span<const float>(c.data(), k * d), d, std::move(lower), std::move(upper));
    } catch (const miqd::ConfigError& e) {  // "cvt archive: centroid 3 component 1 is ..."
      throw py::value_error(std::string("CvtArchive: centroids: ") + e.what());
    }
  }();
  return std::make_unique<Holder<Cvt>>(Cvt(std::move(t), s));
}

// ---------------------------------------------------------------------------------------
// Insertion
// ---------------------------------------------------------------------------------------

/// A batch of candidates as the archive reads them: n rows, each contiguous.
struct Rows {
  const float* solutions;
  const double* objectives;
  const float* descriptors;
  std::size_t n;
};

/// Where insert() writes its per-row results.
struct Results {
  std::int32_t* status;
  double* improvement;
  std::int64_t* cell;
};

/// The first non-finite objective or descriptor component of `r`, as the message of the
/// ValueError that refuses the batch; empty when every value is finite. `single`: the
/// arguments of add_one(), named without a row index.
std::string first_non_finite(const Rows& r, std::size_t dims, bool single) {
  const std::string fn = single ? "add_one: " : "add: ";
  for (std::size_t i = 0; i < r.n; ++i) {
    if (!std::isfinite(r.objectives[i])) {
      return fn + (single ? "objective" : "objectives[" + std::to_string(i) + "]") + " is " +
             number_text(r.objectives[i]) + "; objectives must be finite";
    }
    for (std::size_t k = 0; k < dims; ++k) {
      const float v = r.descriptors[i * dims + k];
      if (!std::isfinite(v)) {
        return fn + (single ? "descriptor[" : "descriptors[" + std::to_string(i) + ", ") + std::to_string(k) +
               "] is " + number_text(v) + " (as float32); descriptors must be finite";
      }
    }
  }
  return {};
}

/**
 * Offers `r` to the archive with the C++ batch insert and reports, per row, its status, its
 * improvement and its cell. The batch is checked first and refused whole (a ValueError, the
 * archive untouched) on a non-finite objective or descriptor. Runs without the GIL: the
 * caller has obtained every buffer.
 */
template <class A>
void insert(Holder<A>& h, const Rows& r, const Results& out, bool single) {
  std::string refused;
  {
    py::gil_scoped_release nogil;
    const std::size_t d = h.descriptor_dim;
    // The C++ insert checks every value before it changes anything and throws NumericError
    // on the first non-finite one; the message that names the argument is made only then.
    try {
      std::lock_guard<std::mutex> guard(h.mutex);
      // The insert reports each row's cell and the elite it competed with (the cell's
      // before the call) as it goes: int64 and size_t are the same 64 bits (the cells are
      // below 2**63), and the occupant lands where the improvement is then computed.
      static_assert(sizeof(std::int64_t) == sizeof(std::size_t));
      std::vector<InsertStatus> status(r.n);
      h.archive.add(std::span<const float>(r.solutions, r.n * h.solution_dim),
                    std::span<const double>(r.objectives, r.n), std::span<const float>(r.descriptors, r.n * d),
                    std::span<InsertStatus>(status), std::span<std::size_t>(reinterpret_cast<std::size_t*>(out.cell), r.n),
                    std::span<double>(out.improvement, r.n));
      for (std::size_t i = 0; i < r.n; ++i) {
        out.status[i] = static_cast<std::int32_t>(status[i]);
        const double occupant = out.improvement[i];  // -inf for an empty cell
        out.improvement[i] = std::isfinite(occupant) ? r.objectives[i] - occupant : r.objectives[i];
      }
    } catch (const miqd::NumericError&) {
      refused = first_non_finite(r, d, single);
      if (refused.empty()) throw;
    }
  }
  if (!refused.empty()) throw py::value_error(refused);
}

// ---------------------------------------------------------------------------------------
// Elites as numpy arrays
// ---------------------------------------------------------------------------------------

py::array_t<float> float_copy(std::span<const float> values) {
  py::array_t<float> out(static_cast<py::ssize_t>(values.size()));
  if (!values.empty()) std::memcpy(out.mutable_data(), values.data(), values.size_bytes());
  return out;
}

py::array_t<double> double_copy(std::span<const double> values) {
  py::array_t<double> out(static_cast<py::ssize_t>(values.size()));
  if (!values.empty()) std::memcpy(out.mutable_data(), values.data(), values.size_bytes());
  return out;
}

py::array_t<std::int64_t> index_array(std::span<const std::size_t> cells) {
  py::array_t<std::int64_t> out(static_cast<py::ssize_t>(cells.size()));
  std::int64_t* p = out.mutable_data();
  for (std::size_t i = 0; i < cells.size(); ++i) p[i] = static_cast<std::int64_t>(cells[i]);
  return out;
}

/// The elite of one occupied cell as a dict of copies. The caller holds the lock.
template <class A>
py::dict elite_dict(const A& a, std::size_t cell) {
  py::dict e;
  e["cell"] = cell;
  e["objective"] = a.fitness(cell);
  e["descriptor"] = float_copy(a.descriptor(cell));
  e["solution"] = float_copy(a.solution(cell));
  return e;
}

/// The elites of `cells` (occupied cells; repeats allowed) as a dict of arrays, row i for
/// cells[i]: copies gathered from the per-cell storage. The caller holds the lock.
template <class A>
py::dict gather(const A& a, std::span<const std::size_t> cells) {
  const auto k = static_cast<py::ssize_t>(cells.size());
  const std::size_t d = a.descriptor_size(), s = a.solution_size();
  py::array_t<double> objective(k);
  py::array_t<float> descriptor(std::vector<py::ssize_t>{k, static_cast<py::ssize_t>(d)});
  py::array_t<float> solution(std::vector<py::ssize_t>{k, static_cast<py::ssize_t>(s)});
  double* o = objective.mutable_data();
  float* dd = descriptor.mutable_data();
  float* ss = solution.mutable_data();
  for (std::size_t i = 0; i < cells.size(); ++i) {
    o[i] = a.fitness(cells[i]);
    std::memcpy(dd + i * d, a.descriptor(cells[i]).data(), d * sizeof(float));
    std::memcpy(ss + i * s, a.solution(cells[i]).data(), s * sizeof(float));
  }
  py::dict out;
  out["cells"] = index_array(cells);
  out["objectives"] = objective;
  out["descriptors"] = descriptor;
  out["solutions"] = solution;
  return out;
}

/// `cell` checked against the archive's cells; a ValueError naming the argument otherwise.
std::size_t to_cell(py::handle obj, std::size_t cells, const std::string& what) {
  const long long v = to_integer(obj, what);
  if (v < 0 || static_cast<unsigned long long>(v) >= cells) {
    throw py::value_error(what + " is " + std::to_string(v) + ", out of range [0, " + std::to_string(cells) + ")");
  }
  return static_cast<std::size_t>(v);
}

/// Descriptors for index_of() and nearest() (n rows of `dims`), refused when a component is
/// not finite; `what` names the argument, `single` a 1-D one (named without a row index).
void check_descriptors(const float* values, std::size_t n, std::size_t dims, const std::string& what, bool single) {
  for (std::size_t i = 0; i < n * dims; ++i) {
    if (!std::isfinite(values[i])) {
      const std::string where = single ? std::to_string(i) : std::to_string(i / dims) + ", " + std::to_string(i % dims);
      throw py::value_error(what + "[" + where + "] is " + number_text(values[i]) +
                            " (as float32); descriptors must be finite");
    }
  }
}

// ---------------------------------------------------------------------------------------
// Files
// ---------------------------------------------------------------------------------------

/// Raises Python's OSError for `err` (FileNotFoundError, PermissionError, ... by errno).
[[noreturn]] void raise_os_error(int err, const std::string& file) {
  errno = err != 0 ? err : EIO;
  PyErr_SetFromErrnoWithFilename(PyExc_OSError, file.c_str());
  throw py::error_already_set();
}

/// Writes `a` to `file` through a temporary file beside it that is then renamed over it, so
/// that an interrupted or failed save leaves the previous file (or none), never a part of
/// one. Runs without the GIL; returns the errno of a failure, 0 on success.
template <class A>
int write_file(const A& a, const std::string& file) {
  const std::string tmp = file + ".tmp";
  int err = 0;
  errno = 0;
  {
    std::ofstream os(tmp, std::ios::binary | std::ios::trunc);
    if (!os) return errno != 0 ? errno : EIO;
    try {
      a.write(os);
      os.close();
      if (!os) err = errno != 0 ? errno : EIO;
    } catch (const miqd::FormatError&) {
      err = errno != 0 ? errno : EIO;  // the stream failed: an I/O error, not a bad argument
    } catch (...) {
      os.close();
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw;
    }
  }
  std::error_code ec;
  if (err == 0) {
    std::filesystem::rename(tmp, file, ec);
    if (ec) err = ec.value();
  }
  if (err != 0) std::filesystem::remove(tmp, ec);
  return err;
}

// ---------------------------------------------------------------------------------------
// Docstrings shared by both classes (numpy conventions: Parameters / Returns / Raises)
// ---------------------------------------------------------------------------------------

constexpr const char* kAddDoc = R"doc(Offers a batch of candidates to the archive (the MAP-Elites update).

A candidate enters its cell if the cell is empty or if its objective is strictly greater
than the occupant's. Within one batch the candidates of a cell compete first: the highest
objective wins and, among equal objectives, the earliest row; a tie with the occupant
keeps the occupant. Only the winner is stored, so at most one row per cell has a status
other than ``REJECTED``. Descriptors outside the ranges belong to the nearest edge cell
(they are clipped for the lookup); the elite keeps its own unclipped descriptor.

The whole batch is checked before anything is stored: on any error the archive is left
exactly as it was. The insert itself runs without the GIL.

Parameters
----------
solutions : array_like, shape (n, solution_dim)
    The candidates' solutions, stored as float32 (converted as ``numpy.asarray(x,
    dtype=numpy.float32)`` would). Not checked for NaN: they are stored as given.
objectives : array_like, shape (n,)
    Their objectives (higher is better), as float64; each must be finite.
descriptors : array_like, shape (n, descriptor_dim)
    Their descriptors, as float32; each component must be finite.

Returns
-------
dict
    ``status`` : numpy.ndarray of int32, shape (n,)
        What the archive did with each row: ``InsertStatus.REJECTED`` (0),
        ``InsertStatus.ADDED`` (1, entered an empty cell) or ``InsertStatus.IMPROVED`` (2,
        replaced a worse elite); exactly what the C++ batch insert reports.
    ``improvement`` : numpy.ndarray of float64, shape (n,)
        Each row's objective minus that of the elite its cell held before this call, or the
        raw objective when the cell was empty before this call (pyribs' ``value`` with its
        defaults; no QD-score offset is subtracted). It compares every row with the archive
        as it was, like pyribs: a row that lost its cell to a better row of the same batch
        is ``REJECTED`` yet can have a positive improvement.
    ``cells`` : numpy.ndarray of int64, shape (n,)
        The cell each row falls into (as ``index_of(descriptors)``).

Raises
------
ValueError
    A shape that does not match (the message names ``solutions``, ``objectives`` or
    ``descriptors``), an array of something other than numbers, or a non-finite objective
    or descriptor component (the message names the row).
)doc";

constexpr const char* kAddOneDoc = R"doc(Offers one candidate to the archive: ``add()`` with a batch of one.

Parameters
----------
solution : array_like, shape (solution_dim,)
    Stored as float32.
objective : float
    Finite; as float64.
descriptor : array_like, shape (descriptor_dim,)
    Finite components; as float32.

Returns
-------
dict
    ``status`` (an ``InsertStatus``), ``improvement`` (float: the objective minus the
    previous elite's, or the objective for an empty cell) and ``cell`` (int).

Raises
------
ValueError
    A wrong shape (naming ``solution`` or ``descriptor``), or a non-finite objective or
    descriptor component.
)doc";

// ---------------------------------------------------------------------------------------
// The members both archives share
// ---------------------------------------------------------------------------------------

template <class A>
void bind_common(py::class_<Holder<A>>& cls, const py::object& status_enum) {
  using H = Holder<A>;

  cls.def(
      "add",
      [](H& h, py::object solutions, py::object objectives, py::object descriptors) {
        const auto s = static_cast<py::ssize_t>(h.solution_dim), d = static_cast<py::ssize_t>(h.descriptor_dim);
        const auto sol = as_array<float>(solutions, "add: solutions", {-1, s});
        const py::ssize_t n = sol.shape(0);
        const auto obj = as_array<double>(objectives, "add: objectives", {n});
        const auto desc = as_array<float>(descriptors, "add: descriptors", {n, d});
        py::array_t<std::int32_t> status(n);
        py::array_t<double> improvement(n);
        py::array_t<std::int64_t> cell(n);
        insert(h, Rows{sol.data(), obj.data(), desc.data(), static_cast<std::size_t>(n)},
               Results{status.mutable_data(), improvement.mutable_data(), cell.mutable_data()}, false);
        py::dict out;
        out["status"] = status;
        out["improvement"] = improvement;
        out["cells"] = cell;
        return out;
      },
      py::arg("solutions"), py::arg("objectives"), py::arg("descriptors"), kAddDoc);

  cls.def(
      "add_one",
      [status_enum](H& h, py::object solution, py::object objective, py::object descriptor) {
        const auto s = static_cast<py::ssize_t>(h.solution_dim), d = static_cast<py::ssize_t>(h.descriptor_dim);
        const auto sol = as_array<float>(solution, "add_one: solution", {s});
        const auto obj = as_array<double>(objective, "add_one: objective", {});
        const auto desc = as_array<float>(descriptor, "add_one: descriptor", {d});
        std::int32_t status = 0;
        double improvement = 0.0;
        std::int64_t cell = 0;
        insert(h, Rows{sol.data(), obj.data(), desc.data(), 1}, Results{&status, &improvement, &cell}, true);
        py::dict out;
        out["status"] = status_enum(status);
        out["improvement"] = improvement;
        out["cell"] = cell;
        return out;
      },
      py::arg("solution"), py::arg("objective"), py::arg("descriptor"), kAddOneDoc);

  cls.def(
      "index_of",
      [](H& h, py::object descriptors) {
        const auto d = static_cast<py::ssize_t>(h.descriptor_dim);
        const auto desc = as_array<float>(descriptors, "index_of: descriptors", {-1, d});
        const auto n = static_cast<std::size_t>(desc.shape(0));
        check_descriptors(desc.data(), n, h.descriptor_dim, "index_of: descriptors", false);
        py::array_t<std::int64_t> out(desc.shape(0));
        std::int64_t* p = out.mutable_data();
        const auto guard = lock(h);
        for (std::size_t i = 0; i < n; ++i) {
          p[i] = static_cast<std::int64_t>(h.archive.tessellation().cell_of(
              std::span<const float>(desc.data() + i * h.descriptor_dim, h.descriptor_dim)));
        }
        return out;
      },
      py::arg("descriptors"), R"doc(The cells of a batch of descriptors.

Descriptors outside the ranges belong to the nearest edge cell, as in ``add()``.

Parameters
----------
descriptors : array_like, shape (n, descriptor_dim)
    Finite values, converted to float32 (the precision the archive compares in).

Returns
-------
numpy.ndarray of int64, shape (n,)
    Cell indices in [0, cells).

Raises
------
ValueError
    A wrong shape or a non-finite value (naming ``descriptors``).
)doc");

  cls.def(
      "index_of_single",
      [](H& h, py::object descriptor) {
        const auto d = static_cast<py::ssize_t>(h.descriptor_dim);
        const auto desc = as_array<float>(descriptor, "index_of_single: descriptor", {d});
        check_descriptors(desc.data(), 1, h.descriptor_dim, "index_of_single: descriptor", true);
        const auto guard = lock(h);
        return h.archive.tessellation().cell_of(std::span<const float>(desc.data(), h.descriptor_dim));
      },
      py::arg("descriptor"), R"doc(The cell of one descriptor, shape (descriptor_dim,); ``index_of()`` for one row.

Returns
-------
int
)doc");

  cls.def(
      "nearest",
      [](H& h, py::object descriptor, py::object k) {
        const auto d = static_cast<py::ssize_t>(h.descriptor_dim);
        const auto desc = as_array<float>(descriptor, "nearest: descriptor", {d});
        check_descriptors(desc.data(), 1, h.descriptor_dim, "nearest: descriptor", true);
        const std::size_t count = to_count(k, "nearest: k", 0);
        const auto guard = lock(h);
        const auto cells = h.archive.nearest(std::span<const float>(desc.data(), h.descriptor_dim), count);
        return index_array(cells);
      },
      py::arg("descriptor"), py::arg("k") = 1,
      R"doc(The cells of the ``k`` elites whose stored descriptors are nearest to ``descriptor``.

Euclidean distance in descriptor space, nearest first; equal distances are ordered by cell
index. Fewer than ``k`` when the archive holds fewer elites.

Parameters
----------
descriptor : array_like, shape (descriptor_dim,)
    Finite values (need not lie within the ranges).
k : int, default 1
    Number of neighbours.

Returns
-------
numpy.ndarray of int64, shape (min(k, num_elites),)
)doc");

  cls.def(
      "qd_score",
      [](H& h, double offset) {
        to_finite(offset, "qd_score: offset");
        const auto guard = lock(h);
        return miqd::archive::qd_score(h.archive, offset);
      },
      py::arg("offset") = 0.0, R"doc(The QD-score: the sum over elites of (objective - offset).

``offset`` is the lowest possible objective, so that every elite counts positively, as
pyribs' ``qd_score_offset`` (QDax adds the offset instead: the same with the sign flipped).
An elite below the offset contributes negatively; nothing is clamped. 0 for an empty
archive.

Parameters
----------
offset : float, default 0.0
    Subtracted from each elite's objective; must be finite.

Returns
-------
float
)doc");

  cls.def(
      "stats",
      [](H& h, double offset) {
        to_finite(offset, "stats: offset");
        const auto guard = lock(h);
        const auto m = miqd::archive::metrics(h.archive, offset);
        py::dict out;
        out["num_elites"] = m.size;
        out["cells"] = m.capacity;
        out["coverage"] = m.coverage;
        out["qd_score"] = m.qd_score;
        out["max_objective"] = m.max_fitness;
        out["mean_objective"] = m.mean_fitness;
        return out;
      },
      py::arg("offset") = 0.0, R"doc(The archive's metrics in one pass (``miqd::archive::metrics``).

Parameters
----------
offset : float, default 0.0
    The QD-score offset, as in ``qd_score()``.

Returns
-------
dict
    ``num_elites`` (int), ``cells`` (int), ``coverage`` (float, num_elites / cells),
    ``qd_score`` (float), ``max_objective`` (float; -inf when empty) and
    ``mean_objective`` (float; nan when empty).
)doc");

  cls.def_property_readonly(
      "coverage",
      [](H& h) {
        const auto guard = lock(h);
        return miqd::archive::coverage(h.archive);
      },
      "float: the fraction of cells holding an elite, num_elites / cells, in [0, 1].");
  cls.def_property_readonly(
      "num_elites",
      [](H& h) {
        const auto guard = lock(h);
        return h.archive.size();
      },
      "int: the number of occupied cells.");
  cls.def_property_readonly(
      "empty",
      [](H& h) {
        const auto guard = lock(h);
        return h.archive.empty();
      },
      "bool: whether no cell holds an elite.");
  cls.def("__len__", [](H& h) {
    const auto guard = lock(h);
    return h.archive.size();
  }, "The number of occupied cells (``num_elites``).");
  cls.def_property_readonly("cells", [](const H& h) { return h.cells; }, "int: the number of cells (the capacity).");
  cls.def_property_readonly("solution_dim", [](const H& h) { return h.solution_dim; },
                            "int: floats per solution.");
  cls.def_property_readonly("descriptor_dim", [](const H& h) { return h.descriptor_dim; },
                            "int: the dimension of the descriptor space.");

  // The bounds never change (load() refuses other bounds), but load() replaces the object
  // that holds them: read under the lock.
  cls.def_property_readonly(
      "lower_bounds",
      [](H& h) {
        const auto guard = lock(h);
        return double_copy(h.archive.tessellation().params().lower);
      },
      "numpy.ndarray of float64, shape (descriptor_dim,): the lower bound of each dimension (a copy).");
  cls.def_property_readonly(
      "upper_bounds",
      [](H& h) {
        const auto guard = lock(h);
        return double_copy(h.archive.tessellation().params().upper);
      },
      "numpy.ndarray of float64, shape (descriptor_dim,): the upper bound of each dimension (a copy).");
  cls.def_property_readonly(
      "ranges",
      [](H& h) {
        const auto guard = lock(h);
        const auto& p = h.archive.tessellation().params();
        const auto d = static_cast<py::ssize_t>(h.descriptor_dim);
        py::array_t<double> out(std::vector<py::ssize_t>{d, 2});
        double* o = out.mutable_data();
        for (std::size_t k = 0; k < h.descriptor_dim; ++k) {
          o[2 * k] = p.lower[k];
          o[2 * k + 1] = p.upper[k];
        }
        return out;
      },
      "numpy.ndarray of float64, shape (descriptor_dim, 2): (lower, upper) per dimension, as the "
      "constructor's ``ranges`` (a copy; [0, 1] per dimension when ``ranges`` was None).");

  cls.def(
      "elite",
      [](H& h, py::object cell) -> py::object {
        const std::size_t c = to_cell(cell, h.cells, "elite: cell");
        const auto guard = lock(h);
        if (!h.archive.occupied(c)) return py::none();
        return elite_dict(h.archive, c);
      },
      py::arg("cell"), R"doc(The elite of one cell, or None when the cell is empty.

Parameters
----------
cell : int
    A cell index in [0, cells).

Returns
-------
dict or None
    ``cell`` (int), ``objective`` (float), ``descriptor`` (float32 array, shape
    (descriptor_dim,), the elite's own unclipped descriptor) and ``solution`` (float32
    array, shape (solution_dim,)); the arrays are copies.

Raises
------
ValueError
    ``cell`` out of range.
)doc");

  cls.def(
      "best",
      [](H& h) -> py::object {
        const auto guard = lock(h);
        const auto cells = h.archive.occupied_cells();
        if (cells.empty()) return py::none();
        std::size_t best = cells[0];
        for (const std::size_t c : cells) {
          if (h.archive.fitness(c) > h.archive.fitness(best)) best = c;
        }
        return elite_dict(h.archive, best);
      },
      R"doc(The elite with the highest objective, or None when the archive is empty.

Among equal objectives, the one whose cell was filled first (first in ``occupied_cells``).

Returns
-------
dict or None
    As ``elite()``: ``cell``, ``objective``, ``descriptor`` and ``solution`` (copies).
)doc");

  cls.def(
      "elites",
      [](H& h) {
        const auto guard = lock(h);
        // In increasing cell order, as a run folder's archive/cells.npy and Algorithm.archive
        // hold them (the archive keeps them in the order they were filled).
        std::vector<std::size_t> cells(h.archive.occupied_cells().begin(), h.archive.occupied_cells().end());
        std::sort(cells.begin(), cells.end());
        return gather(h.archive, cells);
      },
      R"doc(Every elite, as numpy arrays, one row per occupied cell, in increasing cell order.

Every array is a copy owned by the caller: later calls to ``add()``, ``clear()`` or
``load()`` do not change it, and writing into it does not change the archive. (The
archive stores each cell's elite at the cell's position, so the elites of the occupied
cells are never contiguous in its storage, and ``load()`` replaces that storage: a view
could neither be one array nor outlive the next load.)

Returns
-------
dict
    ``cells`` : numpy.ndarray of int64, shape (num_elites,)
        The occupied cells, increasing (as a run folder's ``archive/cells.npy``).
    ``objectives`` : numpy.ndarray of float64, shape (num_elites,)
    ``descriptors`` : numpy.ndarray of float32, shape (num_elites, descriptor_dim)
        Each elite's own (unclipped) descriptor.
    ``solutions`` : numpy.ndarray of float32, shape (num_elites, solution_dim)
)doc");

  cls.def_property_readonly(
      "occupied_cells",
      [](H& h) {
        const auto guard = lock(h);
        return index_array(h.archive.occupied_cells());
      },
      "numpy.ndarray of int64, shape (num_elites,): the occupied cells in the order they were first "
      "filled, the order ``sample()`` draws from (a copy).");

  cls.def(
      "sample",
      [](H& h, py::object n, py::object seed) {
        const std::size_t count = to_count(n, "sample: n", 0);
        miqd::Rng rng(to_seed(seed, "sample: seed"));
        std::vector<std::size_t> cells(count);
        const auto guard = lock(h);
        h.archive.sample(rng, std::span<std::size_t>(cells));
        return index_array(cells);
      },
      py::arg("n"), py::arg("seed"), R"doc(Draws ``n`` occupied cells uniformly, with replacement.

Exactly the C++ ``archive.sample(rng, out)`` with ``miqd::Rng rng(seed)``: draw i is
``occupied_cells[rng.uniform_int(num_elites)]``, the i-th unbiased (Lemire) draw of the
xoshiro256** stream seeded with ``seed``. The same seed and the same archive give the
same cells.

Parameters
----------
n : int
    Number of draws, >= 0.
seed : int
    In [0, 2**64).

Returns
-------
numpy.ndarray of int64, shape (n,)
    Cell indices, each an occupied cell.

Raises
------
RuntimeError
    ``n > 0`` and the archive is empty.
)doc");

  cls.def(
      "sample_elites",
      [](H& h, py::object n, py::object seed) {
        const std::size_t count = to_count(n, "sample_elites: n", 0);
        miqd::Rng rng(to_seed(seed, "sample_elites: seed"));
        std::vector<std::size_t> cells(count);
        const auto guard = lock(h);
        h.archive.sample(rng, std::span<std::size_t>(cells));
        return gather(h.archive, cells);
      },
      py::arg("n"), py::arg("seed"), R"doc(The elites of ``sample(n, seed)``, row i for draw i (copies).

Returns
-------
dict
    ``cells``, ``objectives``, ``descriptors`` and ``solutions``, as ``elites()`` names
    them; a cell drawn twice appears twice.
)doc");

  cls.def(
      "clear",
      [](H& h) {
        const auto guard = lock(h);
        h.archive.clear();
      },
      "Empties every cell. The cells, ranges and solution_dim stay.");

  cls.def(
      "save",
      [](H& h, py::object path) {
        const std::string file = to_path(path);
        int err = 0;
        {
          py::gil_scoped_release nogil;
          std::lock_guard<std::mutex> guard(h.mutex);
          err = write_file(h.archive, file);
        }
        if (err != 0) raise_os_error(err, file);
      },
      py::arg("path"), R"doc(Writes the archive to a file in the library's binary archive format.

The format is miqd-run's (one checksummed ``archive`` record: the tessellation, CVT
centroids included, then every elite; docs/pages/formats.md). The file is written beside
``path`` and renamed over it, so a failed save leaves any previous file intact. Runs
without the GIL.

Parameters
----------
path : str or os.PathLike

Raises
------
OSError
    The file cannot be written.
)doc");

  cls.def(
      "load",
      [](H& h, py::object path) {
        const std::string file = to_path(path);
        std::ifstream is(file, std::ios::binary);
        if (!is) raise_os_error(errno, file);
        py::gil_scoped_release nogil;
        std::lock_guard<std::mutex> guard(h.mutex);
        h.archive.load(is);
      },
      py::arg("path"), R"doc(Replaces the elites with those of a file written by ``save()``.

The file must hold an archive of the same kind, cells, ranges (and centroids), descriptor
and solution dimension. On any error the archive is left exactly as it was.

Parameters
----------
path : str or os.PathLike

Raises
------
OSError
    The file cannot be opened.
ValueError
    The file is not an archive of this kind, is truncated or corrupt (checksum), or holds
    an archive of another shape.
)doc");

  cls.def_static(
      "from_file",
      [](py::object path) {
        const std::string file = to_path(path);
        std::ifstream is(file, std::ios::binary);
        if (!is) raise_os_error(errno, file);
        py::gil_scoped_release nogil;
        return std::make_unique<H>(A::read(is));
      },
      py::arg("path"), R"doc(A new archive read from a file written by ``save()`` (or by miqd-run).

The cells, ranges, centroids and solution_dim are those stored in the file.

Parameters
----------
path : str or os.PathLike

Raises
------
OSError
    The file cannot be opened.
ValueError
    The file is not an archive of this kind, or is truncated or corrupt.
)doc");
}

std::string ranges_text(const std::vector<double>& lower, const std::vector<double>& upper) {
  std::string s = "[";
  for (std::size_t k = 0; k < lower.size(); ++k) {
    s += (k ? ", (" : "(") + number_text(lower[k]) + ", " + number_text(upper[k]) + ")";
  }
  return s + "]";
}

}  // namespace

void bind_archives(py::module_& m) {
  // An IntEnum, so that the int32 status arrays of add() compare with its members directly
  // (status == miqd.InsertStatus.ADDED) and a member prints its name.
  py::list members;
  members.append(py::make_tuple("REJECTED", static_cast<int>(InsertStatus::rejected)));
  members.append(py::make_tuple("ADDED", static_cast<int>(InsertStatus::added)));
  members.append(py::make_tuple("IMPROVED", static_cast<int>(InsertStatus::improved)));
  py::object status_enum = py::module_::import("enum").attr("IntEnum")("InsertStatus", members, py::arg("module") = "miqd");
  status_enum.attr("__doc__") = R"doc(What an archive did with one offered candidate (the values of ``add()``'s ``status``).

REJECTED = 0
    Did not enter: its cell holds an objective >= its own, or a better row of the same
    batch took the cell (pyribs' NOT_ADDED).
ADDED = 1
    Entered a cell that was empty (pyribs' NEW; note pyribs numbers it 2).
IMPROVED = 2
    Replaced an elite with a strictly lower objective (pyribs' IMPROVE_EXISTING, there 1).
)doc";
  m.attr("InsertStatus") = status_enum;

  // --- GridArchive ---------------------------------------------------------------------
  py::class_<Holder<Grid>> grid(m, "GridArchive", R"doc(A MAP-Elites archive over a regular grid of the descriptor space.

Each dimension k of [lower_k, upper_k] is cut into ``cells[k]`` equal bins; a descriptor
falls into bin floor((x - lower) / (upper - lower) * cells[k]), clipped to
[0, cells[k] - 1], so values outside the ranges (and on the upper bound) belong to the
edge bins. A value within four float32 ulps below a bin edge counts as on the edge (float
rounding of an exact fraction must not move it down a bin). The cell index is row-major
with the first dimension most significant, as ``numpy.ravel_multi_index``: for two
dimensions, cell = i_0 * cells[1] + i_1.

The archive stores at most one elite per cell: its objective (float64), its descriptor
(float32) and its solution (float32, ``solution_dim`` values), the C++ archive::Grid.
Every array it returns is a copy.

Parameters
----------
cells : sequence of int
    Cells along each descriptor dimension (its length is ``descriptor_dim``); each >= 1,
    at most 2**32 cells in all.
ranges : array_like of (float, float), shape (descriptor_dim, 2), optional
    (lower, upper) per dimension, finite with lower < upper; default [0, 1] in every
    dimension.
solution_dim : int
    Floats per solution, >= 1 (keyword only).

Raises
------
ValueError
    A bad ``cells``, ``ranges`` or ``solution_dim`` (the message names it).

Examples
--------
>>> archive = miqd.GridArchive([32, 32], [(-1, 1), (0, 5)], solution_dim=10)
>>> result = archive.add(solutions, objectives, descriptors)
>>> archive.qd_score(offset=-100.0), archive.coverage
)doc");
  grid.def(py::init([](py::object cells, py::object ranges, py::object solution_dim) {
             GridParams p;
             p.cells_per_dim = grid_cells(cells);
             std::tie(p.lower, p.upper) = bounds_of(ranges, p.cells_per_dim.size(), "GridArchive");
             const std::size_t s = to_count(solution_dim, "GridArchive: solution_dim", 1);
             return std::make_unique<Holder<Grid>>(Grid(p, s));
           }),
           py::arg("cells"), py::arg("ranges") = py::none(), py::kw_only(), py::arg("solution_dim"));
  grid.def_property_readonly(
      "shape",
      [](Holder<Grid>& h) {
        const auto guard = lock(h);
        const auto c = h.archive.tessellation().cells_per_dim();
        py::tuple out(c.size());
        for (std::size_t k = 0; k < c.size(); ++k) out[k] = c[k];
        return out;
      },
      "tuple of int: cells along each dimension (the constructor's ``cells``).");
  grid.def("__repr__", [](Holder<Grid>& h) {
    const auto guard = lock(h);
    const auto& p = h.archive.tessellation().params();
    std::string cells = "[";
    for (std::size_t k = 0; k < p.cells_per_dim.size(); ++k) cells += (k ? ", " : "") + std::to_string(p.cells_per_dim[k]);
    return "<miqd.GridArchive cells=" + cells + "] ranges=" + ranges_text(p.lower, p.upper) +
           " solution_dim=" + std::to_string(h.solution_dim) + " num_elites=" + std::to_string(h.archive.size()) + ">";
  });
  bind_common(grid, status_enum);

  // --- CvtArchive ----------------------------------------------------------------------
  py::class_<Holder<Cvt>> cvt(m, "CvtArchive", R"doc(A MAP-Elites archive over a centroidal Voronoi tessellation (CVT-MAP-Elites).

Following Vassiliades, Chatzilygeroudis & Mouret (2018, IEEE TEVC): ``samples`` points are
drawn uniformly in the box from a miqd Rng seeded with ``seed``, the first ``cells`` of
them are the initial centroids, and at most ``iterations`` Lloyd (k-means) iterations move
each centroid to the mean of its samples. A descriptor belongs to its nearest centroid
(Euclidean, in float32; ties to the lower index). Every centroid lies in the box, so a
descriptor outside the ranges lands in a cell at the box's edge (the CVT form of
clipping). The same arguments give the same centroids (within one build of the module).

The construction runs without the GIL; with the defaults (1024 cells from 50,000 samples)
it takes about a second. The archive stores at most one elite per cell as
``GridArchive`` does (objective float64, descriptor and solution float32), the C++
archive::Cvt. ``centroids=`` gives the tessellation itself instead.

Parameters
----------
cells : int
    Number of cells (centroids), >= 1.
ranges : array_like of (float, float), shape (descriptor_dim, 2), optional
    (lower, upper) per dimension; default [0, 1] in every dimension.
solution_dim : int
    Floats per solution, >= 1 (keyword only).
descriptor_dim : int, optional
    The descriptor dimension when ``ranges`` is None (default 2); when both are given,
    it must equal len(ranges).
samples : int, default 50000
    Uniform samples the k-means runs on, >= cells.
iterations : int, default 30
    Maximum Lloyd iterations (stops early when no sample changes cell); 0 keeps the
    initial centroids.
seed : int, default 0
    Seed of the samples, in [0, 2**64).
centroids : array_like, shape (cells, descriptor_dim), optional
    The centroids themselves (stored as float32; e.g. another library's CVT or a k-means
    of one's own) instead of samples, iterations and seed, which must then be left out.
    ``cells`` and ``descriptor_dim``, when given, must match the array's shape. Every
    centroid must lie in the ranges (default [0, 1] in every dimension). ``samples`` then
    reports ``cells`` and ``iterations`` 0.

Raises
------
ValueError
    A bad argument (the message names it).
)doc");
  cvt.def(py::init([](py::object cells, py::object ranges, py::object solution_dim, py::object descriptor_dim,
                      py::object samples, py::object iterations, py::object seed, py::object centroids) {
            if (!centroids.is_none()) return from_centroids(cells, ranges, solution_dim, descriptor_dim, samples,
                                                            iterations, seed, centroids);
            if (cells.is_none()) throw py::value_error("CvtArchive: give cells (or centroids)");
            const CvtParams built;  // the library's defaults
            if (samples.is_none()) samples = py::int_(built.num_samples);
            if (iterations.is_none()) iterations = py::int_(built.kmeans_iterations);
            if (seed.is_none()) seed = py::int_(built.seed);
            CvtParams p;
            p.num_cells = to_count(cells, "CvtArchive: cells", 1);
            // The lookup packs the cell index into 32 bits.
            if (p.num_cells > (std::size_t{1} << 32)) {
              throw py::value_error("CvtArchive: cells must be at most 2**32, got " + std::to_string(p.num_cells));
            }
            if (!descriptor_dim.is_none()) {
              p.dims = to_count(descriptor_dim, "CvtArchive: descriptor_dim", 1);
            } else if (!ranges.is_none()) {
              p.dims = static_cast<std::size_t>(as_array<double>(ranges, "CvtArchive: ranges", {-1, 2}).shape(0));
              if (p.dims == 0) {
                throw py::value_error("CvtArchive: ranges is empty: give one (lower, upper) pair per dimension");
              }
            }
            std::tie(p.lower, p.upper) = bounds_of(ranges, p.dims, "CvtArchive");
            const std::size_t s = to_count(solution_dim, "CvtArchive: solution_dim", 1);
            p.num_samples = to_count(samples, "CvtArchive: samples", 1);
            if (p.num_samples < p.num_cells) {
              throw py::value_error("CvtArchive: samples (" + std::to_string(p.num_samples) +
                                    ") must be at least cells (" + std::to_string(p.num_cells) + ")");
            }
            p.kmeans_iterations = to_count(iterations, "CvtArchive: iterations", 0);
            p.seed = to_seed(seed, "CvtArchive: seed");
            py::gil_scoped_release nogil;
            return std::make_unique<Holder<Cvt>>(Cvt(CvtTessellation(p), s));
          }),
          py::arg("cells") = py::none(), py::arg("ranges") = py::none(), py::kw_only(), py::arg("solution_dim"),
          py::arg("descriptor_dim") = py::none(), py::arg("samples") = py::none(), py::arg("iterations") = py::none(),
          py::arg("seed") = py::none(), py::arg("centroids") = py::none());
  cvt.def_property_readonly(
      "centroids",
      [](Holder<Cvt>& h) {
        if (!h.centroids) {
          const auto guard = lock(h);
          const auto c = h.archive.tessellation().centroids();
          py::array_t<float> out(
              std::vector<py::ssize_t>{static_cast<py::ssize_t>(h.cells), static_cast<py::ssize_t>(h.descriptor_dim)});
          std::memcpy(out.mutable_data(), c.data(), c.size_bytes());
          out.attr("setflags")(py::arg("write") = false);
          h.centroids = out;
        }
        return h.centroids;
      },
      "numpy.ndarray of float32, shape (cells, descriptor_dim), read-only: the centroid of each cell. "
      "A copy made on first use and returned again on every access (the centroids never change).");
  cvt.def_property_readonly(
      "samples", [](Holder<Cvt>& h) { const auto guard = lock(h); return h.archive.tessellation().params().num_samples; },
      "int: the uniform samples the k-means ran on.");
  cvt.def_property_readonly(
      "iterations",
      [](Holder<Cvt>& h) { const auto guard = lock(h); return h.archive.tessellation().params().kmeans_iterations; },
      "int: the maximum number of Lloyd iterations.");
  cvt.def_property_readonly(
      "seed", [](Holder<Cvt>& h) { const auto guard = lock(h); return h.archive.tessellation().params().seed; },
      "int: the seed of the samples.");
  cvt.def("__repr__", [](Holder<Cvt>& h) {
    const auto guard = lock(h);
    const auto& p = h.archive.tessellation().params();
    return "<miqd.CvtArchive cells=" + std::to_string(p.num_cells) + " ranges=" + ranges_text(p.lower, p.upper) +
           " solution_dim=" + std::to_string(h.solution_dim) + " samples=" + std::to_string(p.num_samples) +
           " seed=" + std::to_string(p.seed) + " num_elites=" + std::to_string(h.archive.size()) + ">";
  });
  bind_common(cvt, status_enum);
}

}  // namespace miqd_python
