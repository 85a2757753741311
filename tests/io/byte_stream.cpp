#include <doctest/doctest.h>

#include <miqd/io/binary.hpp>
#include <miqd/io/byte_stream.hpp>
#include <miqd/io/record.hpp>

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

namespace {

// A record of `n` payload bytes followed by a second, small record: what an emitter's
// save() writes (a large buffer, then its networks).
void write_two_records(std::ostream& os, std::size_t n) {
  miqd::io::RecordWriter big("big", 3);
  for (std::size_t i = 0; i < n; ++i) big.put<std::uint8_t>(static_cast<std::uint8_t>(i * 7 + 1));
  big.write(os);
  miqd::io::RecordWriter small("small", 1);
  small.put<std::uint32_t>(0xdeadbeefu);
  small.put_string("after");
  small.write(os);
}

}  // namespace

TEST_CASE("ByteOutput: the same bytes as an ostringstream, taken without a copy; ByteCounter counts them") {
  for (const std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{1000}, std::size_t{3} << 20}) {
    CAPTURE(n);
    std::ostringstream reference;
    write_two_records(reference, n);
    miqd::io::ByteOutput out;
    write_two_records(out, n);
    out.put('!');  // single characters go through overflow()
    CHECK(out.good());
    const std::string expected = reference.str() + "!";
    CHECK(out.size() == expected.size());
    miqd::io::ByteCounter counter;
    write_two_records(counter, n);
    counter.put('!');
    CHECK(counter.size() == expected.size());
    miqd::io::ByteOutput sized;
    sized.reserve(counter.size());
    write_two_records(sized, n);
    sized.put('!');
    const std::vector<std::uint8_t> exact = sized.take();
    CHECK(exact.capacity() == expected.size());  // reserved once, never grown
    CHECK(std::string(exact.begin(), exact.end()) == expected);
    const std::vector<std::uint8_t> bytes = out.take();
    CHECK(std::string(bytes.begin(), bytes.end()) == expected);
    CHECK(out.size() == 0);
    out << "again";
    const std::vector<std::uint8_t> again = out.take();
    CHECK(std::string(again.begin(), again.end()) == "again");
  }
}

TEST_CASE("ByteInput: reads the bytes in place, seeks within them, and fails past their end") {
  miqd::io::ByteOutput out;
  write_two_records(out, 5000);
  const std::vector<std::uint8_t> bytes = out.take();
  miqd::io::ByteInput in(bytes);
  const auto start = in.tellg();
  CHECK(start == std::streampos(0));
  // Look ahead at the first record, then seek back and read both: what the emitters'
  // loaders do to tell a replay-buffer record from a marker.
  (void)miqd::io::read_record(in, "big", 3);
  const auto second = in.tellg();
  CHECK(second == std::streampos(10 + 3 + 4 + 8 + 5000 + 4));  // magic and name length, name, version, length, payload, CRC
  in.seekg(start);
  miqd::io::RecordReader big = miqd::io::read_record(in, "big", 3);
  CHECK(big.remaining() == 5000);
  CHECK(big.get<std::uint8_t>() == 1);
  CHECK(in.tellg() == second);
  miqd::io::RecordReader small = miqd::io::read_record(in, "small", 1);
  CHECK(small.get<std::uint32_t>() == 0xdeadbeefu);
  CHECK(small.get_string() == "after");
  CHECK(in.peek() == std::char_traits<char>::eof());
  // Seeking from the end and outside the bytes.
  in.clear();
  in.seekg(-4, std::ios::end);
  CHECK(in.tellg() == std::streampos(static_cast<std::streamoff>(bytes.size() - 4)));
  in.seekg(1, std::ios::end);
  CHECK(in.fail());
  in.clear();
  in.seekg(0);
  CHECK_THROWS_AS((void)miqd::io::read_record(in, "small", 1), miqd::FormatError);  // names the wrong record

  // A cut copy of the bytes: the reader reports the truncation, as from a file.
  const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + 100);
  miqd::io::ByteInput short_in(cut);
  CHECK_THROWS_WITH_AS((void)miqd::io::read_record(short_in, "big", 3), doctest::Contains("truncated"),
                       miqd::FormatError);
}

TEST_CASE("write_record: a payload written from its pieces is the record RecordWriter writes") {
  const std::vector<std::uint8_t> a = {1, 2, 3}, empty, b(70000, 0x5a);
  miqd::io::RecordWriter whole("rl.replay_buffer", 2);
  whole.put_bytes(a);
  whole.put_bytes(b);
  std::ostringstream expected;
  whole.write(expected);
  const std::span<const std::uint8_t> pieces[] = {a, empty, b, empty};
  std::ostringstream written;
  miqd::io::write_record(written, "rl.replay_buffer", 2, pieces);
  CHECK(written.str() == expected.str());
  std::istringstream in(written.str());
  CHECK(miqd::io::read_record(in, "rl.replay_buffer", 2).remaining() == a.size() + b.size());
  CHECK_THROWS_AS(miqd::io::write_record(written, "", 1, pieces), miqd::ConfigError);
}
