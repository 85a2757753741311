// The record frame of miqd/io/record.hpp against bytes built by hand from its documented
// layout, and every way a damaged record is refused.
#include <doctest/doctest.h>

#include <miqd/core/error.hpp>
#include <miqd/io/checksum.hpp>
#include <miqd/io/record.hpp>

#include <cstddef>
#include <cstdint>
#include <span>
#include <sstream>
#include <string>
#include <vector>

namespace {

// The documented layout, byte by byte, written independently of RecordWriter.
std::string hand_built(const std::string& name, std::uint32_t version, const std::string& payload) {
  std::string b = "MIQDREC\n";
  b.push_back(static_cast<char>(name.size() & 0xff));
  b.push_back(static_cast<char>(name.size() >> 8));
  b += name;
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<char>((version >> (8 * i)) & 0xff));
  const std::uint64_t n = payload.size();
  for (int i = 0; i < 8; ++i) b.push_back(static_cast<char>((n >> (8 * i)) & 0xff));
  b += payload;
  const std::uint32_t crc = miqd::io::crc32(b);
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<char>((crc >> (8 * i)) & 0xff));
  return b;
}

std::string written(const miqd::io::RecordWriter& w) {
  std::ostringstream os(std::ios::binary);
  w.write(os);
  return os.str();
}

std::string error_reading(const std::string& bytes, const std::string& name, std::uint32_t version) {
  std::istringstream is(bytes, std::ios::binary);
  try {
    (void)miqd::io::read_record(is, name, version);
  } catch (const miqd::FormatError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("record: the bytes are the documented layout, little-endian") {
  miqd::io::RecordWriter w("rl.matd3", 3);
  w.put<std::uint32_t>(0x04030201U);
  w.put(-2.0f);  // 0xc0000000
  const std::string payload("\x01\x02\x03\x04\x00\x00\x00\xc0", 8);
  CHECK(written(w) == hand_built("rl.matd3", 3, payload));
  const auto framed = w.framed();
  CHECK(std::string(framed.begin(), framed.end()) == written(w));
  // The CRC is the standard CRC-32 (check value of "123456789", RFC 1952's variant).
  CHECK(miqd::io::crc32(std::string("123456789")) == 0xCBF43926U);

  // A hand-built record reads back, and leaves the stream just after itself.
  std::istringstream is(hand_built("x", 1, "abc") + "tail", std::ios::binary);
  auto r = miqd::io::read_record(is, "x", 1);
  CHECK(r.name() == "x");
  CHECK(r.version() == 1);
  CHECK(r.remaining() == 3);
  CHECK(r.get<std::uint8_t>() == 'a');
  CHECK_THROWS_WITH_AS(r.expect_end(), doctest::Contains("record 'x': 2 unexpected trailing bytes"),
                       miqd::FormatError);
  std::string tail;
  is >> tail;
  CHECK(tail == "tail");
}

TEST_CASE("record: reads from a byte range advance past the record") {
  const std::string two = hand_built("a", 1, "12") + hand_built("b", 2, "");
  const std::vector<std::uint8_t> bytes(two.begin(), two.end());
  std::span<const std::uint8_t> rest(bytes);
  auto a = miqd::io::read_record(rest, "a", 1);
  CHECK(a.remaining() == 2);
  auto b = miqd::io::read_record(rest, "b", 2);
  CHECK(b.at_end());
  CHECK(rest.empty());
}

TEST_CASE("record: every damage is refused with a message naming the record") {
  miqd::io::RecordWriter w("archive", 1);
  for (int i = 0; i < 40; ++i) w.put<double>(i * 0.25);
  const std::string good = written(w);

  SUBCASE("every truncation") {
    for (std::size_t keep = 0; keep < good.size(); ++keep) {
      CAPTURE(keep);
      const std::string e = error_reading(good.substr(0, keep), "archive", 1);
      CHECK(e.rfind("record 'archive': truncated", 0) == 0);
    }
  }
  SUBCASE("every flipped bit") {
    for (std::size_t i = 0; i < good.size(); ++i) {
      for (int bit = 0; bit < 8; ++bit) {
        std::string bad = good;
        bad[i] = static_cast<char>(bad[i] ^ (1 << bit));
        CAPTURE(i);
        CHECK(error_reading(bad, "archive", 1).rfind("record 'archive': ", 0) == 0);
      }
    }
    std::string bad = good;
    bad[100] = static_cast<char>(bad[100] ^ 4);
    CHECK(error_reading(bad, "archive", 1).find("checksum mismatch (CRC-32 stored 0x") != std::string::npos);
  }
  SUBCASE("another record, another version, not a record") {
    CHECK(error_reading(good, "loop", 1) ==
          "record 'loop': found record 'archive' instead (the state was written by other parts, or in another order)");
    CHECK(error_reading(good, "archive", 2) == "record 'archive': version 1, this build reads version 2");
    CHECK(error_reading("PK\x03\x04 a zip file, not a record", "archive", 1).find("bad magic") != std::string::npos);
  }
  SUBCASE("a text-mode copy (LF to CR LF) is caught by the magic") {
    std::string text = good;
    text.replace(7, 1, "\r\n");
    CHECK(error_reading(text, "archive", 1).find("bad magic") != std::string::npos);
  }
  SUBCASE("a corrupt length in a short stream fails at the stream's end") {
    // 2^40 bytes claimed, a few present: read in bounded chunks, never allocated at once.
    std::string bad = good;
    const std::size_t length_at = 8 + 2 + 7 + 4;
    bad[length_at + 5] = 1;
    CHECK(error_reading(bad, "archive", 1).find("truncated (or a corrupt length): the payload needs") !=
          std::string::npos);
  }
  CHECK_THROWS_AS(miqd::io::RecordWriter("", 1), miqd::ConfigError);
  CHECK_THROWS_AS(miqd::io::RecordWriter(std::string(256, 'n'), 1), miqd::ConfigError);
}

TEST_CASE("record: large arrays round-trip exactly through a stream") {
  std::vector<float> big(1 << 20);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<float>(i) * 1e-3f - 7.0f;
  miqd::io::RecordWriter w("rl.replay_buffer", 1);
  w.put_vector(big);
  std::stringstream ss(std::ios::in | std::ios::out | std::ios::binary);
  w.write(ss);
  auto r = miqd::io::read_record(ss, "rl.replay_buffer", 1);
  CHECK(r.get_vector<float>() == big);
  r.expect_end();
}

TEST_CASE("crc32_combine: the CRC-32 of a concatenation from the two parts' values and the second's length") {
  // RFC 1952's check value, split at every point.
  const std::string check = "123456789";
  for (std::size_t at = 0; at <= check.size(); ++at) {
    CAPTURE(at);
    const std::string a = check.substr(0, at), b = check.substr(at);
    CHECK(miqd::io::crc32_combine(miqd::io::crc32(a), miqd::io::crc32(b), b.size()) == 0xCBF43926U);
  }
  // Pseudo-random bytes, second parts of 1 byte to 3 MiB + 7 (lengths with many bits set).
  std::vector<std::uint8_t> bytes((std::size_t{3} << 20) + 7 + 1000);
  std::uint32_t x = 12345;
  for (auto& v : bytes) {
    x = x * 1664525U + 1013904223U;
    v = static_cast<std::uint8_t>(x >> 24);
  }
  const std::span<const std::uint8_t> all(bytes);
  for (const std::size_t n : {std::size_t{1}, std::size_t{7}, std::size_t{8}, std::size_t{255}, std::size_t{4096},
                              std::size_t{65537}, (std::size_t{3} << 20) + 7}) {
    CAPTURE(n);
    const auto a = all.first(1000), b = all.subspan(1000, n);
    CHECK(miqd::io::crc32_combine(miqd::io::crc32(a), miqd::io::crc32(b), n) == miqd::io::crc32(b, miqd::io::crc32(a)));
  }
  // An empty second part leaves the first value; an empty first part gives the second.
  CHECK(miqd::io::crc32_combine(0x12345678U, 0, 0) == 0x12345678U);
  CHECK(miqd::io::crc32_combine(0, miqd::io::crc32(all.first(100)), 100) == miqd::io::crc32(all.first(100)));
}
