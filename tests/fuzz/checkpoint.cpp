// Fuzz target: miqd::io::decode_checkpoint() on arbitrary bytes. Every input must either
// decode or raise miqd::FormatError; a decoded checkpoint must encode back to the same bytes.
#include <miqd/io/checkpoint.hpp>

#include <cstdint>
#include <cstdlib>
#include <span>
#include <string>
#include <vector>

#include "fuzz_support.hpp"

namespace {

// Reads a payload the way the library's own sections are read (counts, strings, scalars),
// so that BinaryReader's bounds checks see fuzzed lengths too.
void read_payload(const miqd::io::Checkpoint& ck, const miqd::io::CheckpointSection& s) {
  auto r = ck.reader(s.name);
  try {
    for (int i = 0; !r.at_end() && i < 64; ++i) {
      switch (i % 4) {
        case 0: (void)r.get_vector<double>(); break;
        case 1: (void)r.get_string(); break;
        case 2: (void)r.get<bool>(); break;
        default: (void)r.get_bytes(r.remaining() / 2); break;
      }
    }
    r.expect_end();
  } catch (const miqd::FormatError&) {
  }
}

void decode(std::span<const std::uint8_t> bytes) {
  miqd::io::Checkpoint ck;
  try {
    ck = miqd::io::decode_checkpoint(bytes, "fuzz input");
  } catch (const miqd::FormatError&) {
    return;
  }
  const auto again = miqd::io::encode_checkpoint(ck);
  miqd::fuzz::require(std::equal(again.begin(), again.end(), bytes.begin(), bytes.end()),
                      "a decoded checkpoint does not encode back to its bytes");
  for (const auto& s : ck.sections()) read_payload(ck, s);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> in(data, size);
  decode(in);
  // A random mutation almost never keeps the lengths and CRC-32s right, so the same bytes
  // are decoded a second time with the record frames repaired: that reaches the section
  // table and the sections.
  const std::string fixed = miqd::fuzz::repair_records(std::string(reinterpret_cast<const char*>(data), size));
  decode(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(fixed.data()), fixed.size()));
  return 0;
}
