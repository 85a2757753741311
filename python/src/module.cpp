// The extension module miqd._miqd: the library's tasks, archives and algorithms, and the
// miqd-run program, for Python. The package's __init__.py re-exports what users call.
#include <miqd/core/error.hpp>
#include <miqd/version.hpp>

#include "bindings.hpp"
#include "run/usage_error.hpp"

PYBIND11_MODULE(_miqd, m) {
  namespace py = pybind11;
  m.doc() = "miqd: quality-diversity multi-agent reinforcement learning (C++ core)";
  m.attr("__version__") = MIQD_VERSION_STRING;
  m.attr("commit") = MIQD_GIT_COMMIT;

  // The library's errors as Python's: what is wrong with an argument, a file, a config or a
  // number (NaN, inf) is a ValueError; the rest (an invalid state, a failed episode) a RuntimeError. The message
  // is the library's own.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const miqd::DimensionError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const miqd::ConfigError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const miqd::FormatError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const miqd::NumericError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const run::UsageError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const miqd::Error& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });

  miqd_python::bind_rng(m);
  miqd_python::bind_tasks(m);
  miqd_python::bind_archives(m);
  miqd_python::bind_algorithms(m);
}
