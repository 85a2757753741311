#include <doctest/doctest.h>

#include <miqd/core/error.hpp>
#include <miqd/io/binary.hpp>
#include <miqd/io/byte_stream.hpp>
#include <miqd/io/checkpoint.hpp>
#include <miqd/io/file.hpp>
#include <miqd/io/record.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <span>
#include <string>
#include <vector>

#if MIQD_IO_POSIX
#include <sys/stat.h>
#endif

namespace fs = std::filesystem;

namespace {

/// A fresh, empty folder per test case.
fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("miqd_test_io_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

miqd::io::Checkpoint sample(std::uint64_t iteration) {
  miqd::io::BinaryWriter w;
  w.put(iteration);
  w.put(-0.1);
  w.put_string("halfcheetah-2x3");
  miqd::io::Checkpoint ck;
  ck.set("loop", w.take());
  ck.set("archive", std::vector<std::uint8_t>(1000, static_cast<std::uint8_t>(iteration)));
  ck.set("empty", {});
  return ck;
}

enum class Mode : std::int16_t { a = -3, b = 9 };

/// A fresh folder holding checkpoint.bin = sample(2) and checkpoint.bin.prev = sample(1).
fs::path two_checkpoints(const std::string& name) {
  const fs::path dir = scratch(name);
  miqd::io::write_checkpoint(dir / "checkpoint.bin", sample(1));
  miqd::io::write_checkpoint(dir / "checkpoint.bin", sample(2));
  return dir;
}

}  // namespace

TEST_CASE("binary: round trip of scalars, vectors, strings, enums; exact little-endian bytes") {
  miqd::io::BinaryWriter w;
  w.put<std::uint32_t>(0x01020304U);
  w.put(true);
  w.put(Mode::a);
  w.put(std::numeric_limits<double>::denorm_min());
  w.put(-0.0f);
  w.put_vector(std::vector<double>{1.0 / 3.0, std::numeric_limits<double>::infinity(), 1e300});
  w.put_string("");
  w.put_string("rng");
  const auto bytes = w.bytes();
  CHECK(bytes[0] == 0x04);  // least significant byte first
  CHECK(bytes[3] == 0x01);
  CHECK(bytes[4] == 1);
  miqd::io::BinaryReader r(bytes);
  CHECK(r.get<std::uint32_t>() == 0x01020304U);
  CHECK(r.get<bool>());
  CHECK(r.get<Mode>() == Mode::a);
  CHECK(r.get<double>() == std::numeric_limits<double>::denorm_min());
  const float z = r.get<float>();
  CHECK(z == 0.0f);
  CHECK(std::signbit(z));
  const auto v = r.get_vector<double>();
  REQUIRE(v.size() == 3);
  CHECK(v[0] == 1.0 / 3.0);
  CHECK(std::isinf(v[1]));
  CHECK(v[2] == 1e300);
  CHECK(r.get_string().empty());
  CHECK(r.get_string() == "rng");
  CHECK(r.at_end());
  CHECK_NOTHROW(r.expect_end());
}

TEST_CASE("binary: reader bounds checks raise FormatError naming the payload and the defect") {
  miqd::io::BinaryWriter w;
  w.put<std::uint16_t>(5);
  const auto two = w.bytes();
  {
    miqd::io::BinaryReader r(two, "section 'rng'");
    CHECK_THROWS_WITH_AS(r.get<std::uint32_t>(), doctest::Contains("section 'rng': truncated"), miqd::FormatError);
    CHECK(r.position() == 0);  // a failed read consumes nothing
    CHECK(r.get<std::uint16_t>() == 5);
    CHECK_THROWS_AS(r.get<std::uint8_t>(), miqd::FormatError);
  }
  {
    // A count far larger than the payload: refused before allocating.
    miqd::io::BinaryWriter h;
    h.put<std::uint64_t>(std::uint64_t{1} << 60);
    h.put<double>(1.0);
    const auto b = h.bytes();
    miqd::io::BinaryReader r(b);
    CHECK_THROWS_WITH_AS(r.get_vector<double>(), doctest::Contains("truncated"), miqd::FormatError);
    miqd::io::BinaryReader s(b);
    CHECK_THROWS_AS(s.get_string(), miqd::FormatError);
  }
  {
    miqd::io::BinaryWriter h;
    h.put_vector(std::vector<float>{1, 2, 3});
    const auto b = h.bytes();
    std::vector<float> out(4);
    miqd::io::BinaryReader r(b);
    CHECK_THROWS_WITH_AS(r.get_vector_into(std::span<float>(out)), doctest::Contains("expected 4 elements"),
                         miqd::FormatError);
    miqd::io::BinaryReader ok(b);
    out.resize(3);
    ok.get_vector_into(std::span<float>(out));
    CHECK(out == std::vector<float>{1, 2, 3});
  }
  {
    const std::vector<std::uint8_t> b = {2, 7};
    miqd::io::BinaryReader r(b);
    CHECK_THROWS_WITH_AS(r.get<bool>(), doctest::Contains("not 0 or 1"), miqd::FormatError);
    miqd::io::BinaryReader t(b);
    (void)t.get<std::uint8_t>();
    CHECK_THROWS_WITH_AS(t.expect_end(), doctest::Contains("1 unexpected trailing bytes"), miqd::FormatError);
  }
}

TEST_CASE("checkpoint: encode/decode round trip and section access") {
  const auto ck = sample(42);
  const auto bytes = miqd::io::encode_checkpoint(ck);
  // Size from the documented layout: a record is 26 bytes of frame plus its name and
  // payload. The table: 4 + per section (8 + name + 8); then one record per section.
  const std::size_t table = 26 + 10 + 4 + (16 + 4) + (16 + 7) + (16 + 5);
  CHECK(bytes.size() == table + (26 + 4 + 8 + 8 + 8 + 15) + (26 + 7 + 1000) + (26 + 5));
  CHECK(std::string(bytes.begin(), bytes.begin() + 20) == std::string("MIQDREC\n\x0a\0checkpoint", 20));
  CHECK(std::string(bytes.begin() + table, bytes.begin() + table + 14) == std::string("MIQDREC\n\x04\0loop", 14));
  const auto back = miqd::io::decode_checkpoint(bytes);
  CHECK(back == ck);
  auto r = back.reader("loop");
  CHECK(r.get<std::uint64_t>() == 42);
  CHECK(r.get<double>() == -0.1);
  CHECK(r.get_string() == "halfcheetah-2x3");
  CHECK(back.get("empty").empty());
  CHECK_THROWS_WITH_AS((void)back.get("critic"), doctest::Contains("no section 'critic' (sections: loop, archive, empty)"),
                       miqd::FormatError);
  CHECK_THROWS_AS(miqd::io::Checkpoint().set("", {}), miqd::ConfigError);
  miqd::io::Checkpoint empty;
  CHECK(miqd::io::decode_checkpoint(miqd::io::encode_checkpoint(empty)) == empty);
}

TEST_CASE("checkpoint: damaged data is rejected with a message naming the defect") {
  const auto good = miqd::io::encode_checkpoint(sample(7));
  SUBCASE("truncated") {
    for (const std::size_t keep : {std::size_t{0}, std::size_t{5}, std::size_t{20}, good.size() / 2, good.size() - 1}) {
      const std::vector<std::uint8_t> cut(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(keep));
      CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(cut, "ck.bin"), doctest::Contains("truncated"),
                           miqd::FormatError);
      CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(cut, "ck.bin"), doctest::Contains("ck.bin: "),
                           miqd::FormatError);
    }
    // A cut in the middle of the file names the section it falls in.
    const std::vector<std::uint8_t> cut(good.begin(), good.begin() + 600);
    CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(cut, "ck.bin"),
                         doctest::Contains("ck.bin: truncated: 600 bytes, and section 'archive' needs bytes"),
                         miqd::FormatError);
  }
  SUBCASE("flipped byte in a payload") {
    auto bad = good;
    bad[600] ^= 0x10;
    CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(bad), doctest::Contains("section 'archive'"), miqd::FormatError);
    CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(bad), doctest::Contains("checksum mismatch"), miqd::FormatError);
  }
  SUBCASE("flipped byte in the checksum itself") {
    auto bad = good;
    bad[bad.size() - 2] ^= 0x01;
    CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(bad), doctest::Contains("section 'empty'"), miqd::FormatError);
    CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(bad), doctest::Contains("checksum mismatch"), miqd::FormatError);
  }
  SUBCASE("every single flipped bit is caught") {
    for (std::size_t i = 0; i < good.size(); ++i) {
      for (int bit = 0; bit < 8; ++bit) {
        auto bad = good;
        bad[i] ^= static_cast<std::uint8_t>(1U << bit);
        CHECK_THROWS_AS(miqd::io::decode_checkpoint(bad), miqd::FormatError);
      }
    }
  }
  SUBCASE("bad magic") {
    auto bad = good;
    bad[0] = 'X';
    CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(bad), doctest::Contains("bad magic"), miqd::FormatError);
    const std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n', 0, 0};
    CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(png), doctest::Contains("bad magic"), miqd::FormatError);
  }
  SUBCASE("another version") {
    auto bad = good;
    bad[20] = 3;  // the table record's version: after the magic (8), name length (2), name (10)
    CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(bad), doctest::Contains("version 3, this build reads version 2"),
                         miqd::FormatError);
  }
  SUBCASE("trailing data") {
    auto bad = good;
    bad.push_back(0);
    CHECK_THROWS_WITH_AS(miqd::io::decode_checkpoint(bad), doctest::Contains("size mismatch"), miqd::FormatError);
  }
}

TEST_CASE("checkpoint: atomic replace keeps the previous file, failures overwrite nothing") {
  const fs::path dir = scratch("checkpoint");
  const fs::path path = dir / "checkpoint.bin";
  const fs::path prev = dir / "checkpoint.bin.prev";
  miqd::io::write_checkpoint(path, sample(1));
  CHECK(fs::exists(path));
  CHECK_FALSE(fs::exists(prev));
  miqd::io::write_checkpoint(path, sample(2));
  CHECK(miqd::io::read_checkpoint(path) == sample(2));
  CHECK(miqd::io::read_checkpoint(prev) == sample(1));
  miqd::io::write_checkpoint(path, sample(3));
  CHECK(miqd::io::read_checkpoint(path) == sample(3));
  CHECK(miqd::io::read_checkpoint(prev) == sample(2));
  CHECK_FALSE(fs::exists(dir / "checkpoint.bin.tmp"));  // no leftovers

  // The error names the file.
  const auto damaged = dir / "damaged.bin";
  auto bytes = miqd::io::read_file(path);
  bytes.resize(bytes.size() - 3);
  miqd::io::write_file_atomic(damaged, bytes);
  CHECK_THROWS_WITH_AS(miqd::io::read_checkpoint(damaged), doctest::Contains("damaged.bin: truncated"),
                       miqd::FormatError);

  // A damaged newest file falls back to .prev; reading never rewrites either file.
  miqd::io::write_file_atomic(path, bytes);
  const auto latest = miqd::io::read_latest_checkpoint(path);
  CHECK(latest.source == prev);
  CHECK(latest.checkpoint == sample(2));
  CHECK(latest.fallback_reason.find("truncated") != std::string::npos);
  CHECK(miqd::io::read_file(path) == bytes);

  // A write that fails (here: the temporary's name is taken by a folder) leaves both the
  // checkpoint and its .prev exactly as they were.
  miqd::io::write_checkpoint(path, sample(5));
  const auto before = miqd::io::read_file(path), before_prev = miqd::io::read_file(prev);
  fs::create_directory(dir / "checkpoint.bin.tmp");
  CHECK_THROWS_WITH_AS(miqd::io::write_checkpoint(path, sample(6)), doctest::Contains("checkpoint.bin.tmp"),
                       miqd::io::IoError);
  CHECK(miqd::io::read_file(path) == before);
  CHECK(miqd::io::read_file(prev) == before_prev);
  fs::remove(dir / "checkpoint.bin.tmp");

  // Writing into a folder that does not exist fails and creates nothing.
  CHECK_THROWS_AS(miqd::io::write_checkpoint(dir / "missing" / "ck.bin", sample(4)), miqd::io::IoError);
  CHECK_FALSE(fs::exists(dir / "missing"));
  CHECK_THROWS_AS(miqd::io::read_checkpoint(dir / "nothing.bin"), miqd::io::IoError);
  fs::remove_all(dir);
}

TEST_CASE("checkpoint: the file written piece by piece holds encode_checkpoint's bytes; the check reads it in chunks") {
  const fs::path dir = scratch("checkpoint_pieces");
  const fs::path path = dir / "checkpoint.bin";
  // A section of 3 MiB + 5 bytes spans four of the validation's 1 MiB chunks.
  miqd::io::Checkpoint ck = sample(9);
  std::vector<std::uint8_t> large((std::size_t{3} << 20) + 5);
  for (std::size_t i = 0; i < large.size(); ++i) large[i] = static_cast<std::uint8_t>(i * 2654435761u >> 13);
  ck.set("replay", large);
  miqd::io::write_checkpoint(path, ck);
  const std::vector<std::uint8_t> bytes = miqd::io::read_file(path);
  CHECK(bytes == miqd::io::encode_checkpoint(ck));
  CHECK(miqd::io::read_checkpoint(path) == ck);
  CHECK(miqd::io::is_valid_checkpoint_file(path));

  // Each damage that decode_checkpoint() refuses, the chunked check refuses too.
  const fs::path damaged = dir / "damaged.bin";
  auto refused = [&](std::vector<std::uint8_t> b) {
    miqd::io::write_file_atomic(damaged, b);
    CHECK_THROWS_AS(miqd::io::read_checkpoint(damaged), miqd::FormatError);
    return !miqd::io::is_valid_checkpoint_file(damaged);
  };
  const std::size_t replay_start = bytes.size() - 4 - large.size();  // the large section is last
  for (const std::size_t at : {replay_start, replay_start + (std::size_t{1} << 20), replay_start + (std::size_t{2} << 20) + 7,
                               bytes.size() - 5, bytes.size() - 1}) {
    CAPTURE(at);
    auto b = bytes;
    b[at] ^= 0x10;  // a flipped bit in the last chunk, at a chunk's start, or in the CRC
    CHECK(refused(b));
  }
  auto cut = bytes;
  cut.resize(bytes.size() - (std::size_t{1} << 20));
  CHECK(refused(cut));
  auto longer = bytes;
  longer.push_back(0);
  CHECK(refused(longer));
  auto bad_table = bytes;
  bad_table[20] ^= 0x01;
  CHECK(refused(bad_table));
  CHECK_FALSE(miqd::io::is_valid_checkpoint_file(dir / "missing.bin"));
  CHECK_FALSE(miqd::io::is_valid_checkpoint_file(dir));
  fs::remove_all(dir);
}

TEST_CASE("checkpoint: a write after a fallback to .prev keeps the good .prev, not the damaged file") {
  const fs::path dir = two_checkpoints("checkpoint_rotation");
  const fs::path path = dir / "checkpoint.bin";
  const fs::path prev = dir / "checkpoint.bin.prev";
  auto bytes = miqd::io::read_file(path);
  bytes[bytes.size() / 2] ^= 0x40;  // the newest copy is damaged after it was written
  miqd::io::write_file_atomic(path, bytes);
  const auto latest = miqd::io::read_latest_checkpoint(path);
  REQUIRE(latest.source == prev);
  CHECK(latest.checkpoint == sample(1));

  // The resumed run's first checkpoint replaces the damaged file; the only good copy stays.
  miqd::io::write_checkpoint(path, sample(3));
  CHECK(miqd::io::read_checkpoint(path) == sample(3));
  CHECK(miqd::io::read_checkpoint(prev) == sample(1));
  // From then on, rotation resumes as usual.
  miqd::io::write_checkpoint(path, sample(4));
  CHECK(miqd::io::read_checkpoint(prev) == sample(3));
  fs::remove_all(dir);
}

#if MIQD_IO_POSIX
TEST_CASE("checkpoint: a directory or FIFO in place of the file is refused without opening it; .prev is used") {
  const fs::path dir = two_checkpoints("checkpoint_special");
  const fs::path path = dir / "checkpoint.bin";
  const fs::path prev = dir / "checkpoint.bin.prev";
  SUBCASE("directory") {
    fs::remove(path);
    fs::create_directory(path);
    CHECK_THROWS_WITH_AS(miqd::io::read_file(path), doctest::Contains("not a regular file (a directory)"),
                         miqd::io::IoError);
    const auto latest = miqd::io::read_latest_checkpoint(path);
    CHECK(latest.source == prev);
    CHECK(latest.checkpoint == sample(1));
    CHECK(latest.fallback_reason.find("not a regular file") != std::string::npos);
  }
  SUBCASE("FIFO") {
    // Opening a FIFO for reading blocks until a writer appears: with no writer this test
    // would hang if the reader opened it.
    fs::remove(path);
    REQUIRE(::mkfifo(path.c_str(), 0644) == 0);
    CHECK_THROWS_WITH_AS(miqd::io::read_file(path), doctest::Contains("not a regular file (a FIFO)"),
                         miqd::io::IoError);
    const auto latest = miqd::io::read_latest_checkpoint(path);
    CHECK(latest.source == prev);
    CHECK(latest.checkpoint == sample(1));
    // The next checkpoint replaces the FIFO and does not rotate it into .prev.
    miqd::io::write_checkpoint(path, sample(3));
    CHECK(fs::is_regular_file(path));
    CHECK(miqd::io::read_checkpoint(path) == sample(3));
    CHECK(miqd::io::read_checkpoint(prev) == sample(1));
  }
  fs::remove_all(dir);
}
#endif

namespace {

/// Bytes that differ from position to position (so a misplaced piece changes the file).
std::vector<std::uint8_t> pattern(std::size_t n, std::uint32_t seed) {
  std::vector<std::uint8_t> b(n);
  for (std::size_t i = 0; i < n; ++i) b[i] = static_cast<std::uint8_t>((i + seed) * 2654435761u >> 13);
  return b;
}

}  // namespace

TEST_CASE("CheckpointWriter: streamed sections give the bytes of encode_checkpoint for the same sections") {
  const fs::path dir = scratch("checkpoint_streamed");
  const fs::path path = dir / "checkpoint.bin";
  // A large field (3 MiB + 5, past both the section's and the file's buffers) written as a
  // record from its storage, between small writes and single characters.
  const std::vector<std::uint8_t> large = pattern((std::size_t{3} << 20) + 5, 1);
  const std::vector<std::uint8_t> small = pattern(70000, 2);
  int calls = 0;
  auto state = [&](std::ostream& os) {
    ++calls;
    os.put('x');
    os.write(reinterpret_cast<const char*>(small.data()), static_cast<std::streamsize>(small.size()));
    const std::span<const std::uint8_t> pieces[2] = {std::span<const std::uint8_t>(small).first(9), large};
    miqd::io::write_record(os, "rl.replay_buffer", 3, pieces);
    for (char c : std::string("end")) os.put(c);
  };
  miqd::io::ByteOutput direct;
  state(direct);
  const std::vector<std::uint8_t> state_bytes = direct.take();

  const miqd::io::StreamedSection streamed[2] = {{"state", state},
                                                 {"tail", [&](std::ostream& os) { os.write("abc", 3); }}};
  miqd::io::CheckpointWriter writer(path);
  CHECK(writer.path() == path);
  calls = 0;
  writer.write(sample(1), streamed);
  CHECK(calls == 2);  // sized once, written once

  miqd::io::Checkpoint expected = sample(1);
  expected.set("state", state_bytes);
  expected.set("tail", {'a', 'b', 'c'});
  CHECK(miqd::io::read_file(path) == miqd::io::encode_checkpoint(expected));
  CHECK(miqd::io::read_checkpoint(path) == expected);
  // The size pass counted the record's CRC-32 without computing it: same count.
  miqd::io::ByteCounter counter;
  state(counter);
  CHECK(counter.size() == state_bytes.size());

  // Only streamed sections, and none at all, are checkpoints too.
  writer.write(miqd::io::Checkpoint{}, {streamed + 1, 1});
  miqd::io::Checkpoint only_tail;
  only_tail.set("tail", {'a', 'b', 'c'});
  CHECK(miqd::io::read_checkpoint(path) == only_tail);
  CHECK(miqd::io::read_checkpoint(dir / "checkpoint.bin.prev") == expected);
  writer.write(miqd::io::Checkpoint{});
  CHECK(miqd::io::read_checkpoint(path) == miqd::io::Checkpoint{});
  fs::remove_all(dir);
}

TEST_CASE("CheckpointWriter: a streamed section that fails leaves the checkpoint and .prev as they were") {
  const fs::path dir = two_checkpoints("checkpoint_streamed_fail");
  const fs::path path = dir / "checkpoint.bin";
  const fs::path prev = dir / "checkpoint.bin.prev";
  const auto before = miqd::io::read_file(path), before_prev = miqd::io::read_file(prev);
  miqd::io::CheckpointWriter writer(path);
  auto unchanged = [&] {
    CHECK(miqd::io::read_file(path) == before);
    CHECK(miqd::io::read_file(prev) == before_prev);
    CHECK_FALSE(fs::exists(dir / "checkpoint.bin.tmp"));
  };

  SUBCASE("the state grows between the two passes") {
    int calls = 0;
    const miqd::io::StreamedSection grows{"state", [&](std::ostream& os) {
                                            const std::vector<char> bytes(100 + 10 * calls++, 'a');
                                            os.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
                                          }};
    CHECK_THROWS_WITH_AS(writer.write(miqd::io::Checkpoint{}, {&grows, 1}),
                         doctest::Contains("section 'state': its writer wrote 110 bytes into the file after 100"),
                         miqd::FormatError);
    unchanged();
  }
  SUBCASE("the writer throws while the file is written") {
    int calls = 0;
    const miqd::io::StreamedSection throws{"state", [&](std::ostream& os) {
                                             os.write("abcdef", 6);
                                             if (calls++ == 1) throw miqd::DimensionError("a policy of 3 actions, 4 expected");
                                           }};
    CHECK_THROWS_WITH_AS(writer.write(sample(3), {&throws, 1}), doctest::Contains("4 expected"), miqd::DimensionError);
    unchanged();
  }
  SUBCASE("names that are empty, too long or taken") {
    const auto nothing = [](std::ostream&) {};
    const miqd::io::StreamedSection empty{"", nothing}, taken{"archive", nothing}, twice[2] = {{"x", nothing}, {"x", nothing}},
        too_long{std::string(256, 'n'), nothing};
    CHECK_THROWS_WITH_AS(writer.write(sample(3), {&empty, 1}), doctest::Contains("1..255 bytes, got 0"), miqd::ConfigError);
    CHECK_THROWS_WITH_AS(writer.write(sample(3), {&too_long, 1}), doctest::Contains("got 256"), miqd::ConfigError);
    CHECK_THROWS_WITH_AS(writer.write(sample(3), {&taken, 1}), doctest::Contains("duplicate section 'archive'"),
                         miqd::ConfigError);
    CHECK_THROWS_WITH_AS(writer.write(sample(3), twice), doctest::Contains("duplicate section 'x'"), miqd::ConfigError);
    unchanged();
  }
  // The writer is still usable, and rotation goes on from the file it found.
  writer.write(sample(7));
  CHECK(miqd::io::read_checkpoint(path) == sample(7));
  CHECK(miqd::io::read_file(prev) == before);
  fs::remove_all(dir);
}

TEST_CASE("CheckpointWriter: its own last file is kept as .prev; one changed since, only when it is still valid") {
  const fs::path dir = scratch("checkpoint_writer_rotation");
  const fs::path path = dir / "checkpoint.bin";
  const fs::path prev = dir / "checkpoint.bin.prev";
  miqd::io::CheckpointWriter writer(path);
  writer.write(sample(1));
  writer.write(sample(2));
  CHECK(miqd::io::read_checkpoint(prev) == sample(1));

  SUBCASE("replaced by a damaged file") {
    auto bytes = miqd::io::read_file(path);
    bytes[bytes.size() / 2] ^= 0x40;
    miqd::io::write_file_atomic(path, bytes);
    writer.write(sample(3));
    CHECK(miqd::io::read_checkpoint(prev) == sample(1));  // the damaged file is not kept
  }
#if MIQD_IO_POSIX
  SUBCASE("damaged in place (same file, same size)") {
    {
      std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(static_cast<std::streamoff>(fs::file_size(path) / 2));
      f.put('\x7f');
    }
    CHECK_FALSE(miqd::io::is_valid_checkpoint_file(path));
    writer.write(sample(3));
    CHECK(miqd::io::read_checkpoint(prev) == sample(1));
  }
#endif
  SUBCASE("replaced by another valid checkpoint") {
    miqd::io::write_checkpoint(path, sample(8));
    writer.write(sample(3));
    CHECK(miqd::io::read_checkpoint(prev) == sample(8));
  }
  CHECK(miqd::io::read_checkpoint(path) == sample(3));
  // A second writer of the same path, which wrote nothing yet, checks the file and keeps it.
  miqd::io::CheckpointWriter(path).write(sample(4));
  CHECK(miqd::io::read_checkpoint(prev) == sample(3));
  fs::remove_all(dir);
}

TEST_CASE("write_file_atomic_with: the content a function streams, or nothing when it throws") {
  const fs::path dir = scratch("file_atomic_with");
  const fs::path path = dir / "state.bin";
  const std::vector<std::uint8_t> big = pattern((std::size_t{2} << 20) + 3, 5);  // past the 1 MiB buffer
  miqd::io::write_file_atomic_with(path, [&](std::ostream& os) {
    os.put('<');
    os.write(reinterpret_cast<const char*>(big.data()), static_cast<std::streamsize>(big.size()));
    os.write("12345", 5);
  });
  std::vector<std::uint8_t> expected = {'<'};
  expected.insert(expected.end(), big.begin(), big.end());
  expected.insert(expected.end(), {'1', '2', '3', '4', '5'});
  CHECK(miqd::io::read_file(path) == expected);

  CHECK_THROWS_WITH_AS(miqd::io::write_file_atomic_with(
                           path,
                           [](std::ostream& os) {
                             os.write("partial", 7);
                             throw miqd::FormatError("state: a NaN in the critic");
                           },
                           true),
                       doctest::Contains("NaN in the critic"), miqd::FormatError);
  CHECK(miqd::io::read_file(path) == expected);
  CHECK_FALSE(fs::exists(dir / "state.bin.tmp"));
  CHECK_FALSE(fs::exists(dir / "state.bin.prev"));
  fs::remove_all(dir);
}
