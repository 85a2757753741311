// Golden digests: the exact archive and statistics each algorithm reaches after
// initialise() + 3 iterations at a fixed seed. A refactor that must not change behaviour
// keeps them; a change of behaviour updates the digest in the same commit and says why in
// its message. On a mismatch the test prints the statistics and both digests.
#include <doctest/doctest.h>

#include <miqd/io/checksum.hpp>

#include <cstdint>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "algorithm/toy_algorithms.hpp"

namespace {

// The statistics as exact text: doubles in hexadecimal floating point.
std::string describe(const miqd::algorithm::IterationStats& s) {
  char line[512];
  std::snprintf(line, sizeof line,
                "it %zu evals %zu added %zu improved %zu rejected %zu invalid %zu best %a "
                "qd %a coverage %a max %a size %zu\n",
                s.iteration, s.evaluations, s.added, s.improved, s.rejected, s.invalid,
                s.best_offspring, s.metrics.qd_score, s.metrics.coverage,
                s.metrics.max_fitness, s.metrics.size);
  return line;
}

struct Digest {
  std::uint32_t archive = 0;  // CRC-32 of the archive's serialised bytes
  std::uint32_t stats = 0;    // CRC-32 of describe() of iterations 0..3
  std::string text;           // the statistics and both digests, shown on a mismatch
};

template <class Algo>
Digest digest_of(Algo algo) {
  std::string stats = describe(algo.initialise());
  for (int i = 0; i < 3; ++i) stats += describe(algo.step());
  std::ostringstream bytes;
  algo.archive().write(bytes);
  Digest d{miqd::io::crc32(bytes.str()), miqd::io::crc32(stats), stats};
  char hex[64];
  std::snprintf(hex, sizeof hex, "archive 0x%08x, stats 0x%08x", d.archive, d.stats);
  d.text += hex;
  return d;
}

void check_digest(const Digest& d, std::uint32_t archive, std::uint32_t stats) {
  INFO(d.text);
  CHECK(d.archive == archive);
  CHECK(d.stats == stats);
}

constexpr std::uint64_t kSeed = 424242;

}  // namespace

TEST_CASE("golden: MapElitesMA after initialise + 3 iterations") {
  check_digest(digest_of(miqd::test::toy_map_elites(kSeed)), 0x423222b3u, 0xbc3f5051u);
}

TEST_CASE("golden: PgaMapElitesMA after initialise + 3 iterations") {
  check_digest(digest_of(miqd::test::toy_pga_me(kSeed)), 0x24b14103u, 0x87de81a8u);
}

TEST_CASE("golden: QdPgMA after initialise + 3 iterations") {
  check_digest(digest_of(miqd::test::toy_qd_pg_ma(kSeed)), 0x33341d44u, 0xa3ad2872u);
}

TEST_CASE("golden: DcgMapElitesMA after initialise + 3 iterations") {
  check_digest(digest_of(miqd::test::toy_dcg_me(kSeed)), 0xfc5b0159u, 0xb93ba2b7u);
}

TEST_CASE("golden: Miqd after initialise + 3 iterations") {
  check_digest(digest_of(miqd::test::toy_miqd_loop(kSeed)), 0x3eaea69au, 0x7f22a098u);
}
