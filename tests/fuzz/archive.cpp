// Fuzz target: miqd::archive::Grid::read() and Cvt::read() on arbitrary bytes. Every input
// must either load or raise miqd::FormatError; an archive that loads must write back the
// bytes it was read from.
#include <miqd/archive/cvt.hpp>
#include <miqd/archive/grid.hpp>

#include <algorithm>
#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_support.hpp"

namespace {

template <class Archive>
void read_as(const std::string& bytes) {
  std::istringstream in(bytes);
  try {
    // Cells beyond 256 MiB are refused: a valid record may claim a huge empty archive, and
    // the fuzzer's memory limit is not the library's.
    const Archive a = Archive::read(in, std::uint64_t{256} << 20);
    // The reader stops after the archive's record; what it consumed is one whole archive.
    std::ostringstream out;
    a.write(out);
    miqd::fuzz::require(out.str() == miqd::fuzz::consumed(bytes, in),
                        "an archive read from bytes does not write back the same bytes");
  } catch (const miqd::FormatError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  // The kind tag makes at most one of the two succeed; both must fail cleanly otherwise.
  read_as<miqd::archive::Grid>(bytes);
  read_as<miqd::archive::Cvt>(bytes);
  // Again with the record frame repaired (lengths, CRC-32), so mutations reach the parser.
  const std::string fixed = miqd::fuzz::repair_records(bytes);
  read_as<miqd::archive::Grid>(fixed);
  read_as<miqd::archive::Cvt>(fixed);
  return 0;
}
