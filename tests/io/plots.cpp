#include <doctest/doctest.h>

#include <miqd/io/colormap.hpp>
#include <miqd/io/curves.hpp>
#include <miqd/io/heatmap.hpp>
#include <miqd/io/png.hpp>
#include <miqd/io/raster.hpp>

#include <cmath>
#include <filesystem>
#include <limits>
#include <vector>

using miqd::io::Image;
using miqd::io::Rgb;

namespace {

constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

int count_color(const Image& img, Rgb c) {
  int n = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) n += img.at(x, y) == c;
  return n;
}

}  // namespace

TEST_CASE("raster: rectangles clip, lines hit their end points, glyphs match their bitmaps") {
  Image img(8, 8);
  miqd::io::fill_rect(img, -5, -5, 10, 10, miqd::io::colors::black);
  CHECK(count_color(img, miqd::io::colors::black) == 25);  // (0..4) x (0..4)
  CHECK(img.at(4, 4) == miqd::io::colors::black);
  CHECK(img.at(5, 4) == miqd::io::colors::white);

  Image l(6, 6);
  miqd::io::draw_line(l, 0, 0, 4, 4, {255, 0, 0});
  CHECK(count_color(l, {255, 0, 0}) == 5);
  for (int k = 0; k < 5; ++k) CHECK(l.at(k, k) == Rgb{255, 0, 0});
  Image h(10, 3);
  miqd::io::draw_line(h, 8, 1, 1, 1, {0, 0, 255});  // right to left, horizontal
  CHECK(count_color(h, {0, 0, 255}) == 8);

  CHECK(miqd::io::text_width("abc") == 17);
  CHECK(miqd::io::text_width("abc", 2) == 34);
  CHECK(miqd::io::text_width("") == 0);
  // 'E' is ##### / #.... / #.... / ####. / #.... / #.... / #####: 18 pixels, 5 x 7 box.
  Image t(12, 12);
  miqd::io::draw_text(t, 1, 2, "E", miqd::io::colors::black);
  CHECK(count_color(t, miqd::io::colors::black) == 18);
  CHECK(t.at(1, 2) == miqd::io::colors::black);
  CHECK(t.at(5, 2) == miqd::io::colors::black);
  CHECK(t.at(5, 5) == miqd::io::colors::white);  // row 3 is ####.
  CHECK(t.at(1, 8) == miqd::io::colors::black);
  CHECK(t.at(1, 9) == miqd::io::colors::white);
  Image t2(30, 30);
  miqd::io::draw_text(t2, 0, 0, "E", miqd::io::colors::black, 3);
  CHECK(count_color(t2, miqd::io::colors::black) == 18 * 9);
  // Rotated: the same 18 pixels in a 7-wide, 5-high box; the top row of 'E' becomes the
  // left column, drawn bottom to top.
  Image v(20, 20);
  miqd::io::draw_text_vertical(v, 10, 10, "E", miqd::io::colors::black);
  CHECK(count_color(v, miqd::io::colors::black) == 18);
  int minx = 99, maxx = -1, miny = 99, maxy = -1;
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x)
      if (v.at(x, y) == miqd::io::colors::black) {
        minx = std::min(minx, x);
        maxx = std::max(maxx, x);
        miny = std::min(miny, y);
        maxy = std::max(maxy, y);
      }
  CHECK(maxx - minx + 1 == 7);
  CHECK(maxy - miny + 1 == 5);
  for (int y = miny; y <= maxy; ++y) CHECK(v.at(minx, y) == miqd::io::colors::black);
}

TEST_CASE("raster: number labels and nice ticks") {
  CHECK(miqd::io::format_number(812.0) == "812");
  CHECK(miqd::io::format_number(20000.0) == "20000");
  CHECK(miqd::io::format_number(0.3125) == "0.3125");
  CHECK(miqd::io::format_number(0.31) == "0.31");
  CHECK(miqd::io::format_number(1234567.5) == "1.235e+06");
  CHECK(miqd::io::format_number(-4.5e-5) == "-4.5e-05");
  CHECK(miqd::io::format_number(-0.0) == "0");
  CHECK(miqd::io::format_number(nan_v) == "nan");
  CHECK(miqd::io::format_number(-std::numeric_limits<double>::infinity()) == "-inf");
  const auto t = miqd::io::nice_ticks(0.0, 1.0, 5);
  REQUIRE(t.size() == 6);
  for (int k = 0; k < 6; ++k) CHECK(t[static_cast<std::size_t>(k)] == doctest::Approx(0.2 * k));
  // (97 - 3) / 5 = 18.8 -> step 20: 20, 40, 60, 80 are the multiples inside [3, 97].
  CHECK(miqd::io::nice_ticks(3.0, 97.0, 5) == std::vector<double>{20, 40, 60, 80});
  CHECK(miqd::io::nice_ticks(2.0, 2.0) == std::vector<double>{2.0});
  CHECK(miqd::io::nice_ticks(-1.0, 1.0, 4) == std::vector<double>{-1, -0.5, 0, 0.5, 1});
}

TEST_CASE("colormap: viridis end points, interpolation and clamping") {
  CHECK(miqd::io::viridis(0.0) == Rgb{68, 1, 84});
  CHECK(miqd::io::viridis(1.0) == Rgb{253, 231, 37});
  CHECK(miqd::io::viridis(0.5) == Rgb{33, 144, 140});
  // Halfway between the first two stops (68,1,84) and (71,45,123), rounded half up.
  CHECK(miqd::io::viridis(0.0625) == Rgb{70, 23, 104});
  CHECK(miqd::io::viridis(-3.0) == miqd::io::viridis(0.0));
  CHECK(miqd::io::viridis(7.0) == miqd::io::viridis(1.0));
  CHECK(miqd::io::viridis(nan_v) == miqd::io::viridis(0.0));
  // Perceptual maps get brighter monotonically: the green channel never decreases.
  int prev = -1;
  for (int k = 0; k <= 100; ++k) {
    const int g = miqd::io::viridis(k / 100.0).g;
    CHECK(g >= prev);
    prev = g;
  }
}

TEST_CASE("heatmap: documented size, white empty cells, colour-bar end colours, orientation") {
  const std::vector<int> cells = {10, 8};
  const std::vector<double> lo = {0, -1}, hi = {1, 1};
  std::vector<double> v(80, nan_v);
  v[0 * 8 + 0] = 3.0;    // cell (0, 0): bottom-left, minimum
  v[9 * 8 + 7] = 11.0;   // cell (9, 7): top-right, maximum
  v[4 * 8 + 2] = 7.0;    // cell (4, 2): the middle of the range
  const miqd::io::HeatmapOptions opt{.title = "test", .cell_px = 12};
  const Image img = miqd::io::render_heatmap(v, cells, lo, hi, opt);
  const auto L = miqd::io::heatmap_layout(cells, opt);
  CHECK(L.width == 70 + 10 * 12 + 20 + 20 + 70);
  CHECK(L.height == 12 + 26 + 8 * 12 + 44);
  CHECK(img.width() == L.width);
  CHECK(img.height() == L.height);
  auto centre = [&](int i0, int i1) {
    return img.at(L.plot_x + i0 * 12 + 6, L.plot_y + (L.rows - 1 - i1) * 12 + 6);
  };
  CHECK(centre(5, 5) == miqd::io::colors::white);
  CHECK(centre(9, 0) == miqd::io::colors::white);
  const Rgb bar_top = img.at(L.bar_x + L.bar_w / 2, L.plot_y);
  const Rgb bar_bottom = img.at(L.bar_x + L.bar_w / 2, L.plot_y + L.rows * L.cell_px - 1);
  CHECK(bar_top == miqd::io::viridis(1.0));
  CHECK(bar_bottom == miqd::io::viridis(0.0));
  CHECK(centre(9, 7) == bar_top);
  CHECK(centre(0, 0) == bar_bottom);
  CHECK(centre(4, 2) == miqd::io::viridis(0.5));
  // The title and labels are drawn: black pixels above the grid and right of the bar.
  int title_ink = 0, bar_label_ink = 0;
  for (int y = 0; y < L.plot_y - 2; ++y)
    for (int x = 0; x < img.width(); ++x) title_ink += img.at(x, y) == miqd::io::colors::black;
  for (int y = L.plot_y; y < L.plot_y + 10; ++y)
    for (int x = L.bar_x + L.bar_w + 5; x < img.width(); ++x) bar_label_ink += img.at(x, y) == miqd::io::colors::black;
  CHECK(title_ink > 20);
  CHECK(bar_label_ink > 10);

  // A fixed colour range maps values onto it.
  const Image fixed = miqd::io::render_heatmap(v, cells, lo, hi, {.cell_px = 12, .vmin = 3.0, .vmax = 19.0});
  const auto F = miqd::io::heatmap_layout(cells, {.cell_px = 12});
  CHECK(fixed.at(F.plot_x + 9 * 12 + 6, F.plot_y + 6) == miqd::io::viridis(0.5));

  // Round trip through a PNG file keeps every pixel.
  const auto path = std::filesystem::temp_directory_path() / "miqd_test_io_heatmap.png";
  miqd::io::write_heatmap_png(path, v, cells, lo, hi, opt);
  CHECK(miqd::io::read_png(path) == img);
  std::filesystem::remove(path);
}

TEST_CASE("heatmap: nested layout for 4-D descriptors and max projection") {
  const std::vector<int> cells = {5, 5, 4, 3};
  // Cell (1, 2, 3, 0): column i2 * n0 + i0 = 16, row from the bottom i3 * n1 + i1 = 2.
  CHECK(miqd::io::heatmap_cell_position(std::vector<int>{1, 2, 3, 0}, cells) == std::array<int, 2>{16, 2});
  CHECK(miqd::io::heatmap_cell_position(std::vector<int>{4, 4, 3, 2}, cells) == std::array<int, 2>{19, 14});
  CHECK_THROWS_AS(miqd::io::heatmap_cell_position(std::vector<int>{5, 0, 0, 0}, cells), miqd::DimensionError);
  // Odd dimension counts get a last dimension of one cell: 3-D (2, 3, 4) -> 8 x 3.
  CHECK(miqd::io::heatmap_cell_position(std::vector<int>{1, 2, 3}, std::vector<int>{2, 3, 4}) ==
        std::array<int, 2>{7, 2});

  std::vector<double> v(5 * 5 * 4 * 3, nan_v);
  const std::size_t flat = ((1 * 5 + 2) * 4 + 3) * 3 + 0;  // row-major index of (1, 2, 3, 0)
  v[flat] = 1.0;
  const std::vector<double> lo(4, 0.0), hi(4, 1.0);
  const miqd::io::HeatmapOptions opt{.cell_px = 6, .grid_lines = false};
  const Image img = miqd::io::render_heatmap(v, cells, lo, hi, opt);
  const auto L = miqd::io::heatmap_layout(cells, opt);
  CHECK(L.cols == 20);
  CHECK(L.rows == 15);
  const Rgb top = miqd::io::viridis(1.0);
  CHECK(img.at(L.plot_x + 16 * 6 + 3, L.plot_y + (15 - 1 - 2) * 6 + 3) == top);
  int coloured = 0;
  for (int y = L.plot_y; y < L.plot_y + 15 * 6; ++y)
    for (int x = L.plot_x; x < L.plot_x + 20 * 6; ++x) coloured += img.at(x, y) == top;
  CHECK(coloured == 36);  // exactly one 6 x 6 cell

  // Max projection of a 2 x 2 x 3 grid onto dimensions (2, 0), worked by hand.
  std::vector<double> g(12);
  for (std::size_t i = 0; i < 12; ++i) g[i] = static_cast<double>(i);  // value = flat index
  g[11] = nan_v;
  const auto p = miqd::io::max_projection(g, std::vector<int>{2, 2, 3}, 2, 0);
  CHECK(p.cols == 3);
  CHECK(p.rows == 2);
  // (i2, i0) takes the max over i1 of flat = i0 * 6 + i1 * 3 + i2.
  CHECK(p.values == std::vector<double>{3, 9, 4, 10, 5, 8});
  CHECK(std::isnan(miqd::io::max_projection(std::vector<double>(4, nan_v), std::vector<int>{2, 2}, 0, 1).values[3]));
  CHECK_THROWS_AS(miqd::io::max_projection(g, std::vector<int>{2, 2, 3}, 1, 1), miqd::DimensionError);
}

TEST_CASE("heatmap: bad input") {
  const std::vector<double> lo = {0, 0}, hi = {1, 1};
  CHECK_THROWS_AS(miqd::io::render_heatmap(std::vector<double>(5), std::vector<int>{2, 2}, lo, hi),
                  miqd::DimensionError);
  CHECK_THROWS_AS(miqd::io::render_heatmap(std::vector<double>(4), std::vector<int>{2, 0}, lo, hi),
                  miqd::DimensionError);
  CHECK_THROWS_AS(miqd::io::render_heatmap(std::vector<double>(4), std::vector<int>{2, 2}, std::vector<double>{0}, hi),
                  miqd::DimensionError);
  std::vector<double> v(4, 1.0);
  v[2] = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH_AS(miqd::io::render_heatmap(v, std::vector<int>{2, 2}, lo, hi), doctest::Contains("cell 2"),
                       miqd::NumericError);
  // An empty archive still draws (all white cells).
  const Image e = miqd::io::render_heatmap(std::vector<double>(4, nan_v), std::vector<int>{2, 2}, lo, hi, {.cell_px = 10});
  const auto L = miqd::io::heatmap_layout(std::vector<int>{2, 2}, {.cell_px = 10});
  CHECK(e.at(L.plot_x + 5, L.plot_y + 5) == miqd::io::colors::white);
}

TEST_CASE("curves: documented size, valid PNG, a constant series drawn mid-panel") {
  const std::vector<double> x = {0, 10, 20, 30, 40};
  const std::vector<double> qd = {0, 5, 9, 12, 14}, cov = {0, 0.1, 0.15, 0.18, 0.2}, mx = {3, 3, 3, 3, 3};
  const miqd::io::CurvesOptions opt{.title = "run", .width = 400, .panel_height = 120};
  const Image img = miqd::io::render_qd_curves(x, qd, cov, mx, opt);
  CHECK(img.width() == 400);
  CHECK(img.height() == 8 + 26 + 3 * 120 + 20);
  const auto path = std::filesystem::temp_directory_path() / "miqd_test_io_curves.png";
  miqd::io::write_qd_curves_png(path, x, qd, cov, mx, opt);
  CHECK(miqd::io::read_png(path) == img);
  std::filesystem::remove(path);

  // Panel 2 (max fitness) is constant: its line runs along the middle row of the box.
  const auto b = miqd::io::curve_panel_box(2, opt);
  const int mid_row = b.y + b.h - 1 - static_cast<int>(std::lround(0.5 * (b.h - 1)));
  const Rgb orange{200, 110, 0};
  CHECK(img.at(b.x + b.w / 2, mid_row) == orange);
  CHECK(img.at(b.x + b.w / 2, b.y + 2) != orange);
  // QD-score rises: its line is at the bottom of the box on the left, the top on the right.
  const auto b0 = miqd::io::curve_panel_box(0, opt);
  const Rgb purple{68, 1, 84};
  bool low_left = false, high_right = false;
  for (int y = b0.y + b0.h - 8; y < b0.y + b0.h; ++y) low_left |= img.at(b0.x + 1, y) == purple;
  for (int y = b0.y; y < b0.y + 8; ++y) high_right |= img.at(b0.x + b0.w - 2, y) == purple;
  CHECK(low_left);
  CHECK(high_right);

  CHECK_THROWS_AS(miqd::io::render_qd_curves(x, qd, cov, std::vector<double>{1, 2}), miqd::DimensionError);
  CHECK_THROWS_AS(miqd::io::render_curves(x, std::vector<miqd::io::CurveSeries>{}), miqd::DimensionError);
  // Gaps and empty data draw without error.
  const std::vector<double> gaps = {nan_v, 1, nan_v, 2, 3};
  CHECK_NOTHROW(miqd::io::render_qd_curves(x, gaps, std::vector<double>(5, nan_v), gaps));
  CHECK_NOTHROW(miqd::io::render_qd_curves({}, {}, {}, {}));
}
