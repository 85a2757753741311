/**
 * @file
 * @brief Binary (de)serialisation of miqd::nn networks and Adam optimiser states.
 *
 * Each save() writes one self-delimiting record, so a checkpoint can hold several
 * (e.g. a network, then its optimiser) written one after the other to the same stream and
 * read back in the same order. A record is, little-endian throughout:
 *
 * | bytes | field |
 * |---|---|
 * | 8 | magic `"MIQDNN\r\n"` (the CR LF catches streams opened in text mode) |
 * | 4 | format version, currently 1 |
 * | 4 | record kind: 1 = network, 2 = Adam state |
 * | 4 | scalar width in bytes: 4 = float32, 8 = float64 |
 * | ... | network: u32 number of sizes n, n x u64 sizes, (n - 1) x u8 activations (0 identity, 1 relu, 2 tanh), u64 parameter count, the parameters |
 * | ... | Adam: u64 size, u64 step count, 4 x f64 (lr, beta1, beta2, eps), size x first moment, size x second moment |
 * | 8 | FNV-1a 64 checksum of every byte before it |
 *
 * Loading reads and verifies the whole record before it changes anything, so a truncated
 * or corrupted stream raises FormatError and leaves the destination untouched; a valid
 * record of another shape raises DimensionError.
 */
#pragma once

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/nn/activation.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/detail/binary_io.hpp>
#include <miqd/nn/layout.hpp>
#include <miqd/nn/mlp.hpp>

namespace miqd::nn {

namespace detail {

inline constexpr char record_magic[8] = {'M', 'I', 'Q', 'D', 'N', 'N', '\r', '\n'};
inline constexpr std::uint32_t format_version = 1;
inline constexpr std::uint32_t kind_network = 1;
inline constexpr std::uint32_t kind_adam = 2;
// Bounds on header fields, checked before anything is allocated from them, so that a
// damaged header cannot request gigabytes.
inline constexpr std::uint32_t max_layers = 1024;
inline constexpr std::uint64_t max_width = std::uint64_t{1} << 24;
inline constexpr std::uint64_t max_values = std::uint64_t{1} << 32;

template <class T>
constexpr std::uint32_t scalar_code() {
  static_assert(std::is_same_v<T, float> || std::is_same_v<T, double>,
                "miqd::nn serialisation stores float or double");
  return sizeof(T);
}

inline const char* scalar_name(std::uint32_t code) {
  return code == 4 ? "float32" : code == 8 ? "float64" : "an unknown scalar type";
}

inline void write_header(ByteWriter& w, std::uint32_t kind, std::uint32_t scalar) {
  w.raw(record_magic, sizeof record_magic);
  w.u32(format_version);
  w.u32(kind);
  w.u32(scalar);
}

template <class T>
void read_header(ByteReader& r, std::uint32_t kind, const char* kind_name) {
  char magic[sizeof record_magic];
  r.raw(magic, sizeof magic, "magic");
  for (std::size_t i = 0; i < sizeof magic; ++i) {
    if (magic[i] != record_magic[i]) {
      throw FormatError(r.what() + ": bad magic: not a miqd::nn record (or opened in text mode)");
    }
  }
  const std::uint32_t version = r.u32("version");
  if (version != format_version) {
    throw FormatError(r.what() + ": unsupported format version " + std::to_string(version) +
                      " (this build reads version " + std::to_string(format_version) + ")");
  }
  const std::uint32_t got_kind = r.u32("record kind");
  if (got_kind != kind) {
    throw FormatError(r.what() + ": expected a record of kind " + kind_name + " (" +
                      std::to_string(kind) + "), found kind " + std::to_string(got_kind));
  }
  const std::uint32_t scalar = r.u32("scalar type");
  if (scalar != scalar_code<T>()) {
    throw FormatError(r.what() + ": stored as " + scalar_name(scalar) + ", reading into " +
                      scalar_name(scalar_code<T>()));
  }
}

template <class T>
void write_values(ByteWriter& w, const T* p, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) w.scalar(p[i]);
}

// Reads n values in chunks, so that a damaged count in a truncated stream fails at the
// end of the data instead of allocating the whole claimed size up front.
template <class T>
std::vector<T> read_values(ByteReader& r, std::size_t n, const char* field) {
  constexpr std::size_t chunk = std::size_t{1} << 16;
  std::vector<T> out;
  out.reserve(std::min(n, chunk));
  while (out.size() < n) {
    const std::size_t k = std::min(chunk, n - out.size());
    const std::size_t at = out.size();
    out.resize(at + k);
    if constexpr (std::endian::native == std::endian::little) {
      // The stored bytes are the host's: read them in place (hashed as they are read).
      r.raw(reinterpret_cast<char*>(out.data() + at), k * sizeof(T), field);
    } else {
      for (std::size_t i = 0; i < k; ++i) out[at + i] = r.template scalar<T>(field);
    }
  }
  return out;
}

// A network record, fully read and verified.
template <class T>
struct NetworkRecord {
  MlpLayout layout;
  std::vector<T> values;
};

template <class T>
NetworkRecord<T> read_network(std::istream& is) {
  ByteReader r(is, "miqd::nn::load (network)");
  read_header<T>(r, kind_network, "network");
  const std::uint32_t n = r.u32("number of layer sizes");
  if (n < 2 || n > max_layers) {
    throw FormatError(r.what() + ": implausible number of layer sizes " + std::to_string(n));
  }
  std::vector<std::size_t> sizes(n);
  for (auto& s : sizes) {
    const std::uint64_t v = r.u64("layer size");
    if (v == 0 || v > max_width) {
      throw FormatError(r.what() + ": implausible layer size " + std::to_string(v));
    }
    s = static_cast<std::size_t>(v);
  }
  std::vector<Activation> acts(n - 1);
  for (auto& a : acts) {
    const std::uint8_t v = r.u8("activation");
    if (v > 2) throw FormatError(r.what() + ": unknown activation code " + std::to_string(v));
    a = static_cast<Activation>(v);
  }
  MlpLayout layout(std::move(sizes), std::move(acts));
  const std::uint64_t count = r.u64("parameter count");
  if (count != layout.num_parameters()) {
    throw FormatError(r.what() + ": parameter count " + std::to_string(count) +
                      " does not match the stored layout " + layout.to_string() + " (" +
                      std::to_string(layout.num_parameters()) + ")");
  }
  std::vector<T> values = read_values<T>(r, static_cast<std::size_t>(count), "parameters");
  r.verify_checksum();
  return {std::move(layout), std::move(values)};
}

}  // namespace detail

/**
 * @brief Writes a network (layout and parameters) as one record.
 *
 * @code{.cpp}
 * std::ofstream out("actor.bin", std::ios::binary);
 * miqd::nn::save(out, actor);
 * miqd::nn::save(out, actor_optimiser);
 * @endcode
 *
 * @tparam T float or double.
 * @param os binary output stream.
 * @param net an Mlp, MlpView or ConstMlpView.
 * @throws FormatError when the stream fails.
 */
template <class T>
void save(std::ostream& os, const BasicMlp<T>& net) {
  detail::ByteWriter w;
  detail::write_header(w, detail::kind_network, detail::scalar_code<T>());
  const auto& sizes = net.layout().sizes();
  w.u32(static_cast<std::uint32_t>(sizes.size()));
  for (auto s : sizes) w.u64(s);
  for (auto a : net.layout().activations()) w.u8(static_cast<std::uint8_t>(a));
  w.u64(net.num_parameters());
  detail::write_values(w, net.parameter_span().data(), net.num_parameters());
  w.finish(os, "miqd::nn::save (network)");
}

/**
 * @brief Reads a network record into an existing network of the same layout.
 * @tparam T float or double.
 * @param is binary input stream, positioned at the record.
 * @param net an Mlp or MlpView; unchanged if anything goes wrong.
 * @throws FormatError on a truncated, corrupted or foreign stream, or a different scalar type.
 * @throws DimensionError when the stored layout differs from `net`'s (both are named).
 */
template <class T>
void load(std::istream& is, MlpView<T>& net) {
  auto record = detail::read_network<T>(is);
  if (!(record.layout == net.layout())) {
    throw DimensionError("miqd::nn::load (network): stored layout " + record.layout.to_string() +
                         " differs from the destination's " + net.layout().to_string());
  }
  net.set_parameters(std::span<const T>(record.values));
}

/**
 * @brief Reads a network record into a new network of the stored layout.
 * @tparam T float or double (must match the stored scalar type).
 * @param is binary input stream, positioned at the record.
 * @return the network.
 * @throws FormatError on a truncated, corrupted or foreign stream, or a different scalar type.
 */
template <class T = float>
Mlp<T> load_mlp(std::istream& is) {
  auto record = detail::read_network<T>(is);
  Mlp<T> net(std::move(record.layout));
  net.set_parameters(std::span<const T>(record.values));
  return net;
}

/**
 * @brief Writes an Adam optimiser (hyper-parameters, step count and both moments).
 * @tparam T float or double.
 * @param os binary output stream.
 * @param adam the optimiser.
 * @throws FormatError when the stream fails.
 */
template <class T>
void save(std::ostream& os, const Adam<T>& adam) {
  detail::ByteWriter w;
  detail::write_header(w, detail::kind_adam, detail::scalar_code<T>());
  w.u64(adam.size());
  w.u64(adam.steps());
  w.f64(adam.params().lr);
  w.f64(adam.params().beta1);
  w.f64(adam.params().beta2);
  w.f64(adam.params().eps);
  detail::write_values(w, adam.first_moment().data(), adam.size());
  detail::write_values(w, adam.second_moment().data(), adam.size());
  w.finish(os, "miqd::nn::save (Adam)");
}

/**
 * @brief Reads an Adam record into `adam`, replacing its hyper-parameters and state.
 * @tparam T float or double.
 * @param is binary input stream, positioned at the record.
 * @param adam the optimiser; its size must match the record's. Unchanged on error.
 * @throws FormatError on a truncated, corrupted or foreign stream, or invalid stored values.
 * @throws DimensionError when the stored size differs from `adam.size()`.
 */
template <class T>
void load(std::istream& is, Adam<T>& adam) {
  detail::ByteReader r(is, "miqd::nn::load (Adam)");
  detail::read_header<T>(r, detail::kind_adam, "Adam");
  const std::uint64_t size = r.u64("size");
  if (size > detail::max_values) {
    throw FormatError(r.what() + ": implausible size " + std::to_string(size));
  }
  const std::uint64_t steps = r.u64("step count");
  AdamParams params;
  params.lr = r.f64("lr");
  params.beta1 = r.f64("beta1");
  params.beta2 = r.f64("beta2");
  params.eps = r.f64("eps");
  // A size mismatch is only meaningful once the record is known to be intact, so the
  // moments are read (bounded by max_values) before the comparison.
  const auto n = static_cast<std::size_t>(size);
  const std::vector<T> m = detail::read_values<T>(r, n, "first moment");
  const std::vector<T> v = detail::read_values<T>(r, n, "second moment");
  r.verify_checksum();
  miqd::detail::check_size("miqd::nn::load (Adam): stored state", n, adam.size());
  Adam<T> restored = [&] {
    try {
      return Adam<T>(n, params);
    } catch (const ConfigError& e) {
      throw FormatError(r.what() + ": invalid stored hyper-parameters: " + e.what());
    }
  }();
  const auto len = static_cast<Eigen::Index>(n);
  restored.set_state(steps, ConstVectorMap<T>(m.data(), len), ConstVectorMap<T>(v.data(), len));
  adam = std::move(restored);
}

}  // namespace miqd::nn
