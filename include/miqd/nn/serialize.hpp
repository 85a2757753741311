/**
 * @file
 * @brief Binary (de)serialisation of miqd::nn networks and Adam optimiser states.
 *
 * Each save() writes one miqd::io record (see miqd/io/record.hpp for the frame: name,
 * version, length, CRC-32), so a checkpoint can hold several (e.g. a network, then its
 * optimiser) written one after the other to the same stream and read back in the same
 * order. The payloads, little-endian throughout:
 *
 * | record (version 1) | payload |
 * |---|---|
 * | `nn.network` | u8 scalar width (4 float32, 8 float64), u32 number of sizes n, n x u64 sizes, (n - 1) x u8 activations (0 identity, 1 relu, 2 tanh), u64 parameter count, the parameters |
 * | `nn.adam` | u8 scalar width, u64 size, u64 step count, 4 x f64 (lr, beta1, beta2, eps), size x first moment, size x second moment |
 *
 * Loading reads and verifies the whole record before it changes anything, so a truncated
 * or corrupted stream raises FormatError and leaves the destination untouched; a valid
 * record of another shape raises DimensionError.
 */
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <ostream>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include <miqd/core/eigen.hpp>
#include <miqd/core/error.hpp>
#include <miqd/io/record.hpp>
#include <miqd/nn/activation.hpp>
#include <miqd/nn/adam.hpp>
#include <miqd/nn/layout.hpp>
#include <miqd/nn/mlp.hpp>

namespace miqd::nn {

namespace detail {

inline constexpr std::uint32_t network_version = 1;
inline constexpr std::uint32_t adam_version = 1;
// Bounds on header fields, checked before anything is allocated from them.
inline constexpr std::uint32_t max_layers = 1024;
inline constexpr std::uint64_t max_width = std::uint64_t{1} << 24;

template <class T>
constexpr std::uint8_t scalar_code() {
  static_assert(std::is_same_v<T, float> || std::is_same_v<T, double>,
                "miqd::nn serialisation stores float or double");
  return sizeof(T);
}

inline const char* scalar_name(std::uint32_t code) {
  return code == 4 ? "float32" : code == 8 ? "float64" : "an unknown scalar type";
}

template <class T>
void check_scalar(io::RecordReader& r) {
  const auto scalar = r.get<std::uint8_t>();
  if (scalar != scalar_code<T>())
    throw r.error(std::string("stored as ") + scalar_name(scalar) + ", reading into " + scalar_name(scalar_code<T>()));
}

// A network record, fully read and verified.
template <class T>
struct NetworkRecord {
  MlpLayout layout;
  std::vector<T> values;
};

template <class T>
NetworkRecord<T> read_network(std::istream& is) {
  io::RecordReader r = io::read_record(is, "nn.network", network_version);
  check_scalar<T>(r);
  const auto n = r.get<std::uint32_t>();
  if (n < 2 || n > max_layers) throw r.error("implausible number of layer sizes " + std::to_string(n));
  std::vector<std::size_t> sizes(n);
  for (auto& s : sizes) {
    const auto v = r.get<std::uint64_t>();
    if (v == 0 || v > max_width) throw r.error("implausible layer size " + std::to_string(v));
    s = static_cast<std::size_t>(v);
  }
  std::vector<Activation> acts(n - 1);
  for (auto& a : acts) {
    const auto v = r.get<std::uint8_t>();
    if (v > 2) throw r.error("unknown activation code " + std::to_string(v));
    a = static_cast<Activation>(v);
  }
  MlpLayout layout(std::move(sizes), std::move(acts));
  std::vector<T> values = r.get_vector<T>();
  if (values.size() != layout.num_parameters()) {
    throw r.error("parameter count " + std::to_string(values.size()) + " does not match the stored layout " +
                  layout.to_string() + " (" + std::to_string(layout.num_parameters()) + ")");
  }
  r.expect_end();
  return {std::move(layout), std::move(values)};
}

}  // namespace detail

/**
 * @brief Writes a network (layout and parameters) as one `nn.network` record.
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
  io::RecordWriter w("nn.network", detail::network_version);
  w.put(detail::scalar_code<T>());
  const auto& sizes = net.layout().sizes();
  w.put<std::uint32_t>(static_cast<std::uint32_t>(sizes.size()));
  for (auto s : sizes) w.put<std::uint64_t>(s);
  for (auto a : net.layout().activations()) w.put(static_cast<std::uint8_t>(a));
  w.put_vector(net.parameter_span());
  w.write(os);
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
    throw DimensionError("record 'nn.network': stored layout " + record.layout.to_string() +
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
 * @brief Writes an Adam optimiser (hyper-parameters, step count and both moments) as one
 * `nn.adam` record.
 * @tparam T float or double.
 * @param os binary output stream.
 * @param adam the optimiser.
 * @throws FormatError when the stream fails.
 */
template <class T>
void save(std::ostream& os, const Adam<T>& adam) {
  io::RecordWriter w("nn.adam", detail::adam_version);
  w.put(detail::scalar_code<T>());
  w.put<std::uint64_t>(adam.size());
  w.put<std::uint64_t>(adam.steps());
  w.put(adam.params().lr);
  w.put(adam.params().beta1);
  w.put(adam.params().beta2);
  w.put(adam.params().eps);
  w.put_array(std::span<const T>(adam.first_moment().data(), adam.size()));
  w.put_array(std::span<const T>(adam.second_moment().data(), adam.size()));
  w.write(os);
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
  io::RecordReader r = io::read_record(is, "nn.adam", detail::adam_version);
  detail::check_scalar<T>(r);
  const auto size = r.get<std::uint64_t>();
  const auto steps = r.get<std::uint64_t>();
  AdamParams params;
  params.lr = r.get<double>();
  params.beta1 = r.get<double>();
  params.beta2 = r.get<double>();
  params.eps = r.get<double>();
  if (size != r.remaining() / (2 * sizeof(T)) || r.remaining() % (2 * sizeof(T)) != 0)
    throw r.error("a state of size " + std::to_string(size) + " needs " + std::to_string(2 * sizeof(T)) +
                  " bytes per element, " + std::to_string(r.remaining()) + " bytes are left");
  const auto n = static_cast<std::size_t>(size);
  std::vector<T> m(n), v(n);
  r.get_array(std::span<T>(m));
  r.get_array(std::span<T>(v));
  r.expect_end();
  miqd::detail::check_size("record 'nn.adam': stored state", n, adam.size());
  Adam<T> restored = [&] {
    try {
      return Adam<T>(n, params);
    } catch (const ConfigError& e) {
      throw r.error(std::string("invalid stored hyper-parameters: ") + e.what());
    }
  }();
  const auto len = static_cast<Eigen::Index>(n);
  restored.set_state(steps, ConstVectorMap<T>(m.data(), len), ConstVectorMap<T>(v.data(), len));
  adam = std::move(restored);
}

}  // namespace miqd::nn
