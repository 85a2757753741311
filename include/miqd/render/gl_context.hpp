/**
 * @file
 * @brief render::HeadlessGl, an OpenGL context without a display: EGL where the machine has
 * it, OSMesa (Mesa's software rasteriser) otherwise, chosen at run time.
 *
 * Nothing here is linked: the GL library is opened with dlopen when the first context is
 * made, so a program that includes this header but never renders needs no GL at run time,
 * and the core headers never see GL at all. Building needs the headers of Debian's
 * libegl-dev and libosmesa6-dev (the miqd::render CMake target).
 */
#pragma once

#include <dlfcn.h>

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/osmesa.h>

#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <miqd/core/error.hpp>

namespace miqd::render {

/// @brief Which OpenGL implementation a HeadlessGl uses.
enum class GlBackend {
  automatic,  ///< EGL when a context can be made with it, else OSMesa
  egl,        ///< EGL without a surface: a GPU's driver, or Mesa's software one
  osmesa,     ///< OSMesa: Mesa's software rasteriser into memory, needs no device at all
};

/// @brief The backend the environment variable MIQD_GL names ("egl", "osmesa"; unset or
/// empty: automatic). @throws miqd::ConfigError on another value.
inline GlBackend gl_backend_from_environment() {
  const char* v = std::getenv("MIQD_GL");
  const std::string s = v != nullptr ? v : "";
  if (s.empty() || s == "auto") return GlBackend::automatic;
  if (s == "egl") return GlBackend::egl;
  if (s == "osmesa") return GlBackend::osmesa;
  throw ConfigError("MIQD_GL is '" + s + "'; expected egl, osmesa or auto");
}

namespace detail {

// MuJoCo resolves the OpenGL functions once per process, with the first mjr_makeContext,
// through whichever GL library is then loaded globally. So one process renders with one
// backend: the first context chooses it and loads its library globally; every later
// context uses the same one. This is the one piece of process state the renderer keeps, and
// it mirrors the state MuJoCo itself keeps.
struct LoadedGl {
  std::mutex mutex;
  GlBackend backend = GlBackend::automatic;  // automatic: none loaded yet
  void* library = nullptr;
  std::string failures;  // why EGL was passed over, for the message when OSMesa fails too
};

inline LoadedGl& loaded_gl() {
  static LoadedGl gl;
  return gl;
}

template <class F>
F symbol(void* library, const char* name) {
  return reinterpret_cast<F>(dlsym(library, name));
}

}  // namespace detail

/**
 * @brief An OpenGL context current on the thread that made it, without a window: what
 * MuJoCo's renderer (mjr_makeContext, then offscreen rendering) needs.
 *
 * @code{.cpp}
 * miqd::render::HeadlessGl gl;          // EGL, else OSMesa; MIQD_GL=osmesa forces OSMesa
 * std::printf("%s\n", gl.description().c_str());
 * @endcode
 *
 * EGL is tried on the first EGL device (a GPU's driver, NVIDIA's included), then on Mesa's
 * surfaceless platform (software rendering through llvmpipe), then on the default display;
 * OSMesa renders into memory with no device at all. A context renders on the thread that
 * made it (make_current() moves it to another). Not copyable.
 */
class HeadlessGl {
 public:
  /**
   * @brief Makes a context and makes it current on this thread.
   * @param wanted the backend; automatic takes the process's backend when one was chosen.
   * @throws miqd::Error naming what failed (the library, the display, the context), and
   *         when `wanted` differs from the backend this process already renders with.
   */
  explicit HeadlessGl(GlBackend wanted = gl_backend_from_environment()) {
    auto& gl = detail::loaded_gl();
    std::lock_guard<std::mutex> guard(gl.mutex);
    if (gl.backend != GlBackend::automatic && wanted != GlBackend::automatic && wanted != gl.backend) {
      throw Error(std::string("render: this process already renders with ") + name_of(gl.backend) +
                  "; MuJoCo loads OpenGL's functions once per process, so it cannot switch to " + name_of(wanted));
    }
    if (gl.backend != GlBackend::automatic) wanted = gl.backend;
    if (wanted != GlBackend::osmesa) {
      std::string why;
      if (open_egl(gl, why)) return;
      gl.failures = why;
      if (wanted == GlBackend::egl) throw Error("render: no EGL context: " + why);
    }
    open_osmesa(gl);
  }

  HeadlessGl(const HeadlessGl&) = delete;
  HeadlessGl& operator=(const HeadlessGl&) = delete;

  ~HeadlessGl() {
    auto& gl = detail::loaded_gl();
    std::lock_guard<std::mutex> guard(gl.mutex);
    if (backend_ == GlBackend::egl) {
      auto make_current = detail::symbol<decltype(&eglMakeCurrent)>(gl.library, "eglMakeCurrent");
      make_current(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      detail::symbol<decltype(&eglDestroyContext)>(gl.library, "eglDestroyContext")(display_, egl_context_);
    } else if (backend_ == GlBackend::osmesa) {
      detail::symbol<decltype(&OSMesaDestroyContext)>(gl.library, "OSMesaDestroyContext")(osmesa_context_);
    }
  }

  /// @brief Makes the context current on the calling thread.
  /// @throws miqd::Error when the library refuses.
  void make_current() {
    auto& gl = detail::loaded_gl();
    bool ok = false;
    if (backend_ == GlBackend::egl) {
      ok = detail::symbol<decltype(&eglMakeCurrent)>(gl.library, "eglMakeCurrent")(display_, EGL_NO_SURFACE,
                                                                                   EGL_NO_SURFACE, egl_context_);
    } else {
      ok = detail::symbol<decltype(&OSMesaMakeCurrent)>(gl.library, "OSMesaMakeCurrent")(
          osmesa_context_, osmesa_buffer_.data(), GL_UNSIGNED_BYTE, kBufferSide, kBufferSide);
    }
    if (!ok) throw Error(std::string("render: could not make the ") + name_of(backend_) + " context current");
  }

  /// @brief The backend in use (egl or osmesa).
  [[nodiscard]] GlBackend backend() const noexcept { return backend_; }
  /// @brief The backend and the OpenGL implementation, e.g. "EGL: 4.5 (Compatibility
  /// Profile) Mesa 22.3.6, llvmpipe (LLVM 15.0.6, 256 bits)".
  [[nodiscard]] const std::string& description() const noexcept { return description_; }

  /// @brief "EGL", "OSMesa" or "automatic".
  static const char* name_of(GlBackend b) noexcept {
    return b == GlBackend::egl ? "EGL" : b == GlBackend::osmesa ? "OSMesa" : "automatic";
  }

 private:
  // OSMesa draws into this buffer when nothing else is bound; MuJoCo renders into its own
  // offscreen framebuffer, so it can be tiny.
  static constexpr int kBufferSide = 16;

  bool open_egl(detail::LoadedGl& gl, std::string& why) {
    void* lib = gl.library != nullptr ? gl.library : dlopen("libEGL.so.1", RTLD_NOW | RTLD_LOCAL);
    if (lib == nullptr) {
      why = std::string("libEGL.so.1 does not load (") + dlerror() + ")";
      return false;
    }
    auto get_proc = detail::symbol<decltype(&eglGetProcAddress)>(lib, "eglGetProcAddress");
    auto initialize = detail::symbol<decltype(&eglInitialize)>(lib, "eglInitialize");
    auto terminate = detail::symbol<decltype(&eglTerminate)>(lib, "eglTerminate");
    auto choose = detail::symbol<decltype(&eglChooseConfig)>(lib, "eglChooseConfig");
    auto bind_api = detail::symbol<decltype(&eglBindAPI)>(lib, "eglBindAPI");
    auto create = detail::symbol<decltype(&eglCreateContext)>(lib, "eglCreateContext");
    auto make_current = detail::symbol<decltype(&eglMakeCurrent)>(lib, "eglMakeCurrent");
    auto get_display = detail::symbol<decltype(&eglGetDisplay)>(lib, "eglGetDisplay");
    if (!get_proc || !initialize || !choose || !bind_api || !create || !make_current || !get_display) {
      why = "libEGL.so.1 lacks EGL 1.4's functions";
      if (gl.library == nullptr) dlclose(lib);
      return false;
    }
    auto platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(get_proc("eglGetPlatformDisplayEXT"));
    auto query_devices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(get_proc("eglQueryDevicesEXT"));
    std::vector<EGLDisplay> candidates;
    if (platform_display != nullptr && query_devices != nullptr) {
      EGLDeviceEXT device{};
      EGLint count = 0;
      if (query_devices(1, &device, &count) && count > 0) {
        candidates.push_back(platform_display(EGL_PLATFORM_DEVICE_EXT, device, nullptr));
      }
    }
    if (platform_display != nullptr) {
      candidates.push_back(platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr));
    }
    candidates.push_back(get_display(EGL_DEFAULT_DISPLAY));
    // Any desktop-OpenGL config: MuJoCo renders into framebuffers of its own (colour, depth,
    // stencil), so the config's buffers do not matter (Mesa's surfaceless ones have none).
    const EGLint attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
    for (EGLDisplay display : candidates) {
      if (display == EGL_NO_DISPLAY) continue;
      EGLint major = 0, minor = 0;
      if (!initialize(display, &major, &minor)) continue;
      EGLConfig config{};
      EGLint configs = 0;
      // Mesa's surfaceless platform offers no configs for desktop OpenGL but makes contexts
      // without one (EGL_KHR_no_config_context), which is all offscreen rendering needs.
      if (!choose(display, attributes, &config, 1, &configs) || configs == 0) config = EGL_NO_CONFIG_KHR;
      if (bind_api(EGL_OPENGL_API)) {
        EGLContext context = create(display, config, EGL_NO_CONTEXT, nullptr);
        if (context != EGL_NO_CONTEXT && make_current(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
          const std::string version = gl_version(reinterpret_cast<void* (*)(const char*)>(get_proc));
          if (!version.empty()) {
            if (gl.library == nullptr) {
              // Loaded globally from now on, so that MuJoCo finds EGL's functions.
              dlopen("libEGL.so.1", RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
              gl.library = lib;
              gl.backend = GlBackend::egl;
            }
            backend_ = GlBackend::egl;
            display_ = display;
            egl_context_ = context;
            description_ = "EGL: " + version;
            return true;
          }
        }
      }
      terminate(display);
    }
    why = "no EGL display gave an OpenGL context (devices, Mesa's surfaceless platform, the default display)";
    if (gl.library == nullptr) dlclose(lib);
    return false;
  }

  void open_osmesa(detail::LoadedGl& gl) {
    void* lib = gl.library;
    if (lib == nullptr) {
      lib = dlopen("libOSMesa.so.8", RTLD_NOW | RTLD_GLOBAL);
      if (lib == nullptr) lib = dlopen("libOSMesa.so", RTLD_NOW | RTLD_GLOBAL);
      if (lib == nullptr) {
        throw Error("render: no OpenGL without a display: " + (gl.failures.empty() ? "" : gl.failures + "; ") +
                    "and libOSMesa does not load (" + dlerror() + "); install Debian's libosmesa6 (or libegl-mesa0)");
      }
    }
    auto create = detail::symbol<decltype(&OSMesaCreateContextExt)>(lib, "OSMesaCreateContextExt");
    auto get_proc = detail::symbol<decltype(&OSMesaGetProcAddress)>(lib, "OSMesaGetProcAddress");
    if (create == nullptr || get_proc == nullptr) throw Error("render: libOSMesa lacks OSMesaCreateContextExt");
    osmesa_context_ = create(OSMESA_RGBA, 24, 8, 0, nullptr);
    if (osmesa_context_ == nullptr) throw Error("render: OSMesaCreateContextExt failed");
    backend_ = GlBackend::osmesa;
    osmesa_buffer_.assign(static_cast<std::size_t>(kBufferSide * kBufferSide * 4), 0);
    make_current();
    gl.library = lib;
    gl.backend = GlBackend::osmesa;
    description_ = "OSMesa: " + gl_version(reinterpret_cast<void* (*)(const char*)>(get_proc));
  }

  // "version, renderer" of the current context, or empty when glGetString gives nothing.
  static std::string gl_version(void* (*get_proc)(const char*)) {
    using GetString = const unsigned char* (*)(unsigned int);
    auto get_string = reinterpret_cast<GetString>(get_proc("glGetString"));
    if (get_string == nullptr) return {};
    const unsigned char* version = get_string(0x1F02);   // GL_VERSION
    const unsigned char* renderer = get_string(0x1F01);  // GL_RENDERER
    if (version == nullptr) return {};
    return std::string(reinterpret_cast<const char*>(version)) +
           (renderer != nullptr ? ", " + std::string(reinterpret_cast<const char*>(renderer)) : "");
  }

  GlBackend backend_ = GlBackend::automatic;
  std::string description_;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext egl_context_ = EGL_NO_CONTEXT;
  OSMesaContext osmesa_context_ = nullptr;
  std::vector<unsigned char> osmesa_buffer_;
};

}  // namespace miqd::render
