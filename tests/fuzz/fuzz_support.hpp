// Shared by the fuzz targets: a property check that aborts, so libFuzzer records the input,
// and the repair of record frames that lets mutations reach the payload readers.
#pragma once

#include <miqd/io/checksum.hpp>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string_view>

#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <istream>
#include <string>

namespace miqd::fuzz {

inline void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz property violated: %s\n", what);
    std::abort();
  }
}

/// The part of `bytes` a reader consumed from `in`, a stream over them: a reader that
/// accepts a record must write back exactly those bytes.
inline std::string consumed(const std::string& bytes, std::istream& in) {
  const auto at = in.tellg();
  return bytes.substr(0, at < 0 ? bytes.size() : static_cast<std::size_t>(at));
}

/// The same bytes with every record frame (miqd/io/record.hpp) made consistent: the magic
/// written, each name length and payload length cut to what is left, each CRC-32
/// recomputed. A random mutation almost never keeps a length and a CRC right, so a target
/// decodes the repaired bytes too: that reaches the payload readers.
inline std::string repair_records(std::string b) {
  auto load = [&](std::size_t at, int n) {
    std::uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
    return v;
  };
  auto store = [&](std::size_t at, int n, std::uint64_t v) {
    for (int i = 0; i < n; ++i) b[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
  };
  std::size_t at = 0;
  while (at + 27 <= b.size()) {  // room for a frame with a 1-byte name
    std::memcpy(b.data() + at, "MIQDREC\n", 8);
    const std::size_t n = std::clamp<std::size_t>(load(at + 8, 2), 1, std::min<std::size_t>(255, b.size() - at - 26));
    store(at + 8, 2, n);
    const std::size_t length = std::min<std::uint64_t>(load(at + 10 + n + 4, 8), b.size() - at - 26 - n);
    store(at + 10 + n + 4, 8, length);
    const std::size_t body = 8 + 2 + n + 4 + 8 + length;
    store(at + body, 4, miqd::io::crc32(std::string_view(b).substr(at, body)));
    at += body + 4;
  }
  return b;
}

}  // namespace miqd::fuzz
