/**
 * @file
 * @brief Compiling MJCF models into shared, immutable MuJoCo models.
 *
 * A compiled mjModel is read-only during simulation, so every copy of an environment (one
 * per worker thread) shares one through ModelPtr; each copy owns its own mjData.
 */
#pragma once

#include <mujoco/mujoco.h>

#include <climits>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>

#include <miqd/core/error.hpp>

namespace miqd::env::mujoco {

/// @brief A compiled MuJoCo model shared by every environment copy built on it.
using ModelPtr = std::shared_ptr<const mjModel>;

namespace detail {

/// Frees an mjData with MuJoCo's own deallocator.
struct DataDeleter {
  /// @param d the data to free (may be null).
  void operator()(mjData* d) const noexcept {
    if (d != nullptr) mj_deleteData(d);
  }
};

/// Owning pointer to one simulation state.
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

/// Allocates a fresh mjData for `m`; MuJoCo aborts the process itself on out-of-memory.
inline DataPtr make_data(const mjModel* m) { return DataPtr(mj_makeData(m)); }

/// Wraps a freshly compiled model (or throws with MuJoCo's message when it is null).
inline ModelPtr adopt_model(mjModel* m, const std::string& source, const char* error) {
  if (m == nullptr) {
    throw FormatError("MuJoCo could not load the model " + source + ": " +
                      (error[0] != '\0' ? std::string(error) : std::string("unknown error")));
  }
  return ModelPtr(m, [](const mjModel* p) { mj_deleteModel(const_cast<mjModel*>(p)); });
}

}  // namespace detail

/**
 * @brief Compiles an MJCF document held in memory.
 *
 * The text goes through MuJoCo's virtual file system, so nothing touches the disk. The
 * mjVFS structure is about 2 MB (it has fixed slots for 2000 files), hence it lives on the
 * heap for the duration of the call.
 *
 * @code{.cpp}
 * auto model = miqd::env::mujoco::load_model_from_string(models::ant_xml, "ant.xml");
 * @endcode
 *
 * @param xml the MJCF document.
 * @param name the virtual file name, used in MuJoCo's error messages.
 * @return the compiled model.
 * @throws miqd::FormatError with MuJoCo's parser or compiler message when the text is not
 *         a valid model.
 */
inline ModelPtr load_model_from_string(std::string_view xml,
                                       const std::string& name = "model.xml") {
  if (xml.size() > static_cast<std::size_t>(INT_MAX)) {
    throw FormatError("MJCF text '" + name + "' is too large for MuJoCo's virtual file system");
  }
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(xml.size())) != 0) {
    mj_deleteVFS(vfs.get());
    throw FormatError("MuJoCo could not create the virtual file '" + name + "'");
  }
  const int idx = mj_findFileVFS(vfs.get(), name.c_str());
  if (idx < 0) {
    mj_deleteVFS(vfs.get());
    throw FormatError("MuJoCo lost the virtual file '" + name + "'");
  }
  if (!xml.empty()) std::memcpy(vfs->filedata[idx], xml.data(), xml.size());
  char error[1024] = {};
  mjModel* m = mj_loadXML(name.c_str(), vfs.get(), error, static_cast<int>(sizeof error));
  mj_deleteVFS(vfs.get());
  return detail::adopt_model(m, "'" + name + "' (from memory)", error);
}

/**
 * @brief Compiles an MJCF file from disk.
 *
 * @param path path of the .xml file; meshes or includes are resolved relative to it.
 * @return the compiled model.
 * @throws miqd::FormatError with MuJoCo's message when the file is missing or malformed.
 */
inline ModelPtr load_model_from_file(const std::string& path) {
  char error[1024] = {};
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, static_cast<int>(sizeof error));
  return detail::adopt_model(m, "file '" + path + "'", error);
}

}  // namespace miqd::env::mujoco
