#include <doctest/doctest.h>

#include <miqd/io/checksum.hpp>
#include <miqd/io/png.hpp>
#include <miqd/io/zlib.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "support/seed.hpp"
#include <miqd/core/rng.hpp>

namespace {

std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

std::uint32_t be32(const std::vector<std::uint8_t>& b, std::size_t at) {
  return (std::uint32_t{b[at]} << 24) | (std::uint32_t{b[at + 1]} << 16) | (std::uint32_t{b[at + 2]} << 8) | b[at + 3];
}

miqd::io::Image test_picture(int w, int h, miqd::Rng& rng) {
  miqd::io::Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      // Half smooth gradient (compressible), half noise (not): exercises matches and literals.
      if (x < w / 2) img.set(x, y, {static_cast<std::uint8_t>(x * 7), static_cast<std::uint8_t>(y * 3), 40});
      else img.set(x, y, {static_cast<std::uint8_t>(rng() & 0xFF), static_cast<std::uint8_t>(rng() & 0xFF),
                          static_cast<std::uint8_t>(rng() & 0xFF)});
    }
  return img;
}

}  // namespace

TEST_CASE("checksum: CRC-32 and Adler-32 known values") {
  CHECK(miqd::io::crc32(std::string_view("123456789")) == 0xCBF43926U);  // the standard check value
  CHECK(miqd::io::crc32(std::string_view("")) == 0U);
  CHECK(miqd::io::crc32(std::string_view("The quick brown fox jumps over the lazy dog")) == 0x414FA339U);
  CHECK(miqd::io::adler32(std::string_view("Wikipedia")) == 0x11E60398U);
  CHECK(miqd::io::adler32(std::string_view("")) == 1U);
  // Chaining pieces gives the checksum of the whole.
  CHECK(miqd::io::crc32(std::string_view("56789"), miqd::io::crc32(std::string_view("1234"))) == 0xCBF43926U);
  CHECK(miqd::io::adler32(std::string_view("pedia"), miqd::io::adler32(std::string_view("Wiki"))) == 0x11E60398U);
  // Adler-32 over more than the 5552-byte block: 100000 bytes of 0xFF, worked by hand from
  // a = 1 + 255 n and b = n + 255 n (n + 1) / 2, both mod 65521.
  const std::vector<std::uint8_t> ff(100000, 0xFF);
  const std::uint64_t n = 100000, a = (1 + 255 * n) % 65521, b = (n + 255 * n * (n + 1) / 2) % 65521;
  CHECK(miqd::io::adler32(ff) == static_cast<std::uint32_t>((b << 16) | a));
}

TEST_CASE("checksum: table-driven CRC-32 equals the bit-by-bit definition at every length and offset") {
  miqd::Rng rng(miqd::test::seed());
  std::vector<std::uint8_t> buf(300);
  for (auto& b : buf) b = static_cast<std::uint8_t>(rng() & 0xFF);
  auto bitwise = [](std::span<const std::uint8_t> d) {
    std::uint32_t c = 0xFFFFFFFFU;
    for (const std::uint8_t b : d) {
      c ^= b;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320U & (0U - (c & 1U)));
    }
    return c ^ 0xFFFFFFFFU;
  };
  for (std::size_t off = 0; off < 9; ++off)
    for (std::size_t len = 0; off + len <= buf.size(); len += 1 + len / 8) {
      const std::span<const std::uint8_t> d(buf.data() + off, len);
      CHECK(miqd::io::crc32(d) == bitwise(d));
    }
}

TEST_CASE("zlib: round trip in both modes, and a stream written by zlib itself") {
  miqd::Rng rng(miqd::test::seed());
  std::vector<std::vector<std::uint8_t>> inputs = {{}, bytes_of("a"), bytes_of("abcabcabcabcabcabcabcabc"),
                                                   std::vector<std::uint8_t>(70000, 7)};
  std::vector<std::uint8_t> mixed;
  for (int i = 0; i < 100000; ++i) mixed.push_back(i % 3 == 0 ? static_cast<std::uint8_t>(rng() & 0x3) : 'x');
  inputs.push_back(mixed);
  for (const auto& in : inputs) {
    for (const auto mode : {miqd::io::Deflate::stored, miqd::io::Deflate::fixed}) {
      const auto z = miqd::io::zlib_compress(in, mode);
      CHECK((z[0] * 256 + z[1]) % 31 == 0);
      CHECK(miqd::io::zlib_decompress(z) == in);
    }
  }
  // Runs compress a lot with LZ77 (70000 equal bytes -> a few hundred).
  CHECK(miqd::io::zlib_compress(inputs[3]).size() < 700);
  // Streams written by zlib 1.2 (CPython's zlib.compress, level 9): a fixed-Huffman block
  // and a dynamic-Huffman block, decoded against their known inputs.
  const std::vector<std::uint8_t> fixed_block = {120, 156, 203, 72, 205, 201, 201, 87,
                                                 200, 64,  39,  1,  104, 3,   8,   177};
  CHECK(miqd::io::zlib_decompress(fixed_block) == bytes_of("hello hello hello hello"));
  std::vector<std::uint8_t> lcg_text;  // 300 letters a..f from the ANSI C rand() recurrence
  std::uint64_t x = 1;
  for (int i = 0; i < 300; ++i) {
    x = (x * 1103515245U + 12345U) % (1ULL << 31);
    lcg_text.push_back(static_cast<std::uint8_t>('a' + (x >> 16) % 6));
  }
  const std::vector<std::uint8_t> dynamic_block = {
      0x78, 0xda, 0x25, 0x90, 0xd9, 0x01, 0x80, 0x30, 0x0c, 0x42, 0x67, 0x4d, 0x02, 0xec, 0x3f, 0x82, 0x8f, 0xea,
      0x87, 0x49, 0x91, 0xab, 0x9e, 0xb5, 0x9b, 0xd1, 0x0c, 0xef, 0x49, 0x24, 0xcd, 0x99, 0x31, 0x8a, 0xef, 0xc2,
      0x1e, 0x2f, 0xd8, 0x49, 0x7b, 0xca, 0x8d, 0x80, 0xc6, 0xd0, 0x97, 0x67, 0x2c, 0x44, 0xb6, 0x0f, 0xc8, 0x9c,
      0x33, 0xdb, 0xc9, 0x72, 0xd1, 0x2c, 0x92, 0x5b, 0xdc, 0xd5, 0xf3, 0x19, 0xd8, 0x82, 0x6d, 0x1d, 0x86, 0x69,
      0x26, 0x14, 0xc4, 0x7c, 0x83, 0xb8, 0x51, 0x29, 0x8c, 0x68, 0x1b, 0xdb, 0x15, 0x7e, 0x29, 0x9e, 0x17, 0xd9,
      0x3e, 0x47, 0x89, 0x64, 0x8f, 0xda, 0x4b, 0x16, 0x3e, 0xb8, 0xd2, 0xa4, 0x41, 0x21, 0x3e, 0xa5, 0xd3, 0xb6,
      0x51, 0xd7, 0x8b, 0x54, 0xe5, 0x69, 0x11, 0x74, 0x83, 0x11, 0xec, 0x16, 0x22, 0xc3, 0xd4, 0xda, 0x5e, 0xb5,
      0x71, 0xe0, 0x7f, 0xcf, 0x96, 0xcf, 0xba, 0xff, 0x63, 0xae, 0xb9, 0x35, 0xdf, 0x0f, 0x91, 0x04, 0x74, 0xa7};
  REQUIRE(((dynamic_block[2] >> 1) & 3) == 2);  // BTYPE = 10, dynamic Huffman
  CHECK(miqd::io::zlib_decompress(dynamic_block) == lcg_text);
}

TEST_CASE("zlib: corrupt streams raise FormatError naming the defect") {
  const auto z = miqd::io::zlib_compress(bytes_of("some text some text some text"));
  auto bad = z;
  bad[bad.size() - 1] ^= 0x01;
  CHECK_THROWS_WITH_AS(miqd::io::zlib_decompress(bad), doctest::Contains("Adler-32 mismatch"), miqd::FormatError);
  const std::vector<std::uint8_t> cut(z.begin(), z.begin() + 8);
  CHECK_THROWS_WITH_AS(miqd::io::zlib_decompress(cut), doctest::Contains("truncated"), miqd::FormatError);
  bad = z;
  bad[0] = 0x77;
  CHECK_THROWS_WITH_AS(miqd::io::zlib_decompress(bad), doctest::Contains("bad header"), miqd::FormatError);
  CHECK_THROWS_WITH_AS(miqd::io::zlib_decompress(z, 5), doctest::Contains("larger than"), miqd::FormatError);
}

TEST_CASE("png: structure of the written file") {
  miqd::io::Image img(5, 3, {10, 20, 30});
  const auto png = miqd::io::encode_png(img, {.deflate = miqd::io::Deflate::stored});
  const std::vector<std::uint8_t> sig = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  CHECK(std::vector<std::uint8_t>(png.begin(), png.begin() + 8) == sig);
  // Walk the chunks: IHDR, IDAT..., IEND, each with a valid CRC over type + data.
  std::vector<std::string> types;
  std::size_t at = 8;
  while (at < png.size()) {
    const std::uint32_t len = be32(png, at);
    types.emplace_back(png.begin() + static_cast<std::ptrdiff_t>(at + 4), png.begin() + static_cast<std::ptrdiff_t>(at + 8));
    const std::span<const std::uint8_t> typed(png.data() + at + 4, len + 4);
    CHECK(miqd::io::crc32(typed) == be32(png, at + 8 + len));
    if (types.back() == "IHDR") {
      REQUIRE(len == 13);
      CHECK(be32(png, at + 8) == 5);
      CHECK(be32(png, at + 12) == 3);
      CHECK(png[at + 16] == 8);  // bit depth
      CHECK(png[at + 17] == 2);  // truecolour
    }
    if (types.back() == "IDAT") {
      // Stored mode: the zlib payload is the raw scanlines (filter byte 0 + 15 bytes) * 3.
      const auto raw = miqd::io::zlib_decompress(std::span<const std::uint8_t>(png.data() + at + 8, len));
      REQUIRE(raw.size() == 3 * 16);
      CHECK(raw[0] == 0);
      CHECK(raw[1] == 10);
      CHECK(raw[2] == 20);
      CHECK(raw[3] == 30);
    }
    at += 12 + len;
  }
  CHECK(at == png.size());
  CHECK(types == std::vector<std::string>{"IHDR", "IDAT", "IEND"});
}

TEST_CASE("png: round trip through bytes and files") {
  miqd::Rng rng(miqd::test::seed());
  const auto img = test_picture(37, 23, rng);
  for (const auto mode : {miqd::io::Deflate::stored, miqd::io::Deflate::fixed})
    CHECK(miqd::io::decode_png(miqd::io::encode_png(img, {.deflate = mode})) == img);
  const auto big = test_picture(400, 300, rng);  // more than one IDAT chunk when stored
  CHECK(miqd::io::decode_png(miqd::io::encode_png(big, {.deflate = miqd::io::Deflate::stored})) == big);
  const auto path = std::filesystem::temp_directory_path() / "miqd_test_io_roundtrip.png";
  miqd::io::write_png(path, img);
  CHECK(miqd::io::read_png(path) == img);
  std::filesystem::remove(path);
}

TEST_CASE("png: a file written by another encoder decodes") {
  // A 2 x 1 RGB PNG (red, blue) written by zlib 1.2 at level 9, scanline filter Sub.
  const std::vector<std::uint8_t> png = {
      0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44, 0x52, 0x00,
      0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x01, 0x08, 0x02, 0x00, 0x00, 0x00, 0x7b, 0x40, 0xe8, 0xdd, 0x00,
      0x00, 0x00, 0x0f, 0x49, 0x44, 0x41, 0x54, 0x78, 0xda, 0x63, 0xfc, 0xcf, 0xc0, 0xc0, 0xc8, 0xf0, 0x1f,
      0x00, 0x07, 0x0a, 0x02, 0x01, 0x6b, 0x2f, 0x24, 0x53, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44,
      0xae, 0x42, 0x60, 0x82};
  const auto img = miqd::io::decode_png(png);
  REQUIRE(img.width() == 2);
  REQUIRE(img.height() == 1);
  CHECK(img.at(0, 0) == miqd::io::Rgb{255, 0, 0});
  CHECK(img.at(1, 0) == miqd::io::Rgb{0, 0, 255});
}

TEST_CASE("png: corrupt files raise FormatError naming the defect") {
  const auto png = miqd::io::encode_png(miqd::io::Image(4, 4, {1, 2, 3}));
  auto bad = png;
  bad[1] = 'Q';
  CHECK_THROWS_WITH_AS(miqd::io::decode_png(bad), doctest::Contains("bad signature"), miqd::FormatError);
  bad = png;
  bad[20] ^= 0x40;  // inside IHDR's data
  CHECK_THROWS_WITH_AS(miqd::io::decode_png(bad), doctest::Contains("CRC mismatch in chunk IHDR"), miqd::FormatError);
  const std::vector<std::uint8_t> cut(png.begin(), png.begin() + 40);
  CHECK_THROWS_WITH_AS(miqd::io::decode_png(cut, "x.png"), doctest::Contains("x.png: truncated"), miqd::FormatError);
  CHECK_THROWS_AS(miqd::io::encode_png(miqd::io::Image()), miqd::DimensionError);
}
