// Fuzz target: miqd::nn::load_mlp() and load(Adam) on arbitrary bytes, in float and double.
// Every input must either load or raise miqd::FormatError (DimensionError for an intact
// Adam record of another size); what loads must save back to the bytes it came from.
#include <miqd/nn/adam.hpp>
#include <miqd/nn/serialize.hpp>

#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_support.hpp"

namespace {

template <class T>
void load_network(const std::string& bytes) {
  std::istringstream in(bytes);
  try {
    const auto net = miqd::nn::load_mlp<T>(in);
    std::ostringstream out;
    miqd::nn::save(out, net);
    miqd::fuzz::require(out.str() == miqd::fuzz::consumed(bytes, in), "a loaded network does not save back to its bytes");
  } catch (const miqd::FormatError&) {
  }
}

template <class T>
void load_adam(const std::string& bytes) {
  // The record's own size field (bytes 30..37: after the 29-byte frame header of `nn.adam`
  // and the scalar width), capped, sizes the destination, so that valid records load
  // instead of all stopping at the size check.
  std::uint64_t stored = 0;
  for (std::size_t i = 0; i < 8 && 30 + i < bytes.size(); ++i)
    stored |= std::uint64_t{static_cast<unsigned char>(bytes[30 + i])} << (8 * i);
  miqd::nn::Adam<T> adam(static_cast<std::size_t>(std::min<std::uint64_t>(stored, 4096)));
  std::istringstream in(bytes);
  try {
    miqd::nn::load(in, adam);
    std::ostringstream out;
    miqd::nn::save(out, adam);
    miqd::fuzz::require(out.str() == miqd::fuzz::consumed(bytes, in), "a loaded Adam state does not save back to its bytes");
  } catch (const miqd::FormatError&) {
  } catch (const miqd::DimensionError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  load_network<float>(bytes);
  load_network<double>(bytes);
  load_adam<float>(bytes);
  load_adam<double>(bytes);
  // Again with the record frame repaired (lengths, CRC-32), so mutations reach the parser.
  const std::string fixed = miqd::fuzz::repair_records(bytes);
  load_network<float>(fixed);
  load_network<double>(fixed);
  load_adam<float>(fixed);
  load_adam<double>(fixed);
  return 0;
}
