#include <doctest/doctest.h>

#include "../../examples/run/format.hpp"
#include "../../examples/run/progress.hpp"

#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace {

/// A hand-driven clock: the test sets `now`.
struct FakeClock {
  double now = 1000.0;
};

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("progress: duration and line formatting, ETA from the mean rate") {
  CHECK(miqd::io::format_duration(0) == "0:00");
  CHECK(miqd::io::format_duration(7.4) == "0:07");
  CHECK(miqd::io::format_duration(754) == "12:34");
  CHECK(miqd::io::format_duration(3723) == "1:02:03");
  CHECK(miqd::io::format_duration(-1) == "--:--");
  CHECK(miqd::io::format_duration(std::numeric_limits<double>::infinity()) == "--:--");
  // 450 of 1000 done in 83 s: 550 left at 83/450 s each = 101.44 s -> "1:41".
  CHECK(miqd::io::format_progress("miqd", 450, 1000, 83.0, "qd=123.4 cov=0.31", 20) ==
        "miqd [#########-----------]  45.0% 450/1000 elapsed 1:23 eta 1:41 qd=123.4 cov=0.31");
  CHECK(miqd::io::format_progress("", 0, 10, 5.0, "", 4) == "[----]   0.0% 0/10 elapsed 0:05 eta --:--");
  CHECK(miqd::io::format_progress("", 10, 10, 65.0, "", 4) == "[####] 100.0% 10/10 elapsed 1:05 eta 0:00");
  CHECK(miqd::io::format_progress("x", 7, 0, 1.0, "", 4) == "x 7 elapsed 0:01");
  CHECK(miqd::io::format_progress("", 1, 3, 2.0, "", 0) == " 33.3% 1/3 elapsed 0:02 eta 0:04");
  CHECK(miqd::io::progress_fields({{"qd", 123456.0}, {"cov", 0.3125}, {"max", 812.25}}) ==
        "qd=123456 cov=0.3125 max=812.2");
}

TEST_CASE("progress: terminal mode redraws with \\r at most every 100 ms and only on change") {
  FakeClock c;
  std::ostringstream out;
  miqd::io::ProgressBar bar(100, out, {.bar_width = 10, .style = miqd::io::ProgressStyle::terminal},
                            [&c] { return c.now; });
  CHECK(bar.is_terminal());
  bar.update(1);
  CHECK(count(out.str(), "\r") == 1);
  c.now += 0.05;
  bar.update(2);  // 50 ms later: throttled
  CHECK(count(out.str(), "\r") == 1);
  c.now += 0.06;
  bar.update(2);  // 110 ms after the last draw and the text changed (2 %): drawn
  CHECK(count(out.str(), "\r") == 2);
  c.now += 10.0;
  bar.update(50, "qd=5");
  CHECK(count(out.str(), "\r") == 3);
  CHECK(out.str().find("[#####-----]  50.0% 50/100 elapsed 0:10 eta 0:10 qd=5") != std::string::npos);
  bar.update(60);  // shorter line (fields dropped) after 0 s: throttled
  c.now += 1.0;
  bar.update(60);
  // The shorter line is padded with blanks over the end of the longer one.
  const std::string s = out.str();
  const std::string last = s.substr(s.rfind('\r'));
  CHECK(last.size() == std::string("\r[#####-----]  50.0% 50/100 elapsed 0:10 eta 0:10 qd=5").size());
  bar.finish();
  CHECK(out.str().back() == '\n');
  CHECK(out.str().find("100/100") == std::string::npos);  // finish draws the state as it is
  bar.finish();  // idempotent
  CHECK(count(out.str(), "\n") == 1);

  // Unknown total (no ETA): the text only changes with the count or the elapsed second.
  std::ostringstream o2;
  miqd::io::ProgressBar open(0, o2, {.style = miqd::io::ProgressStyle::terminal}, [&c] { return c.now; });
  open.update(3);
  c.now += 0.3;
  open.update(3);  // "3 elapsed 0:00" again: not redrawn
  CHECK(count(o2.str(), "\r") == 1);
  c.now += 0.3;
  open.update(4);
  CHECK(count(o2.str(), "\r") == 2);
  CHECK(o2.str() == "\r3 elapsed 0:00\r4 elapsed 0:01");
}

TEST_CASE("progress: plain mode prints one line per 10 % step, then the final line") {
  FakeClock c;
  std::ostringstream out;
  miqd::io::ProgressBar bar(200, out, {.label = "run", .bar_width = 0}, [&c] { return c.now; });
  CHECK_FALSE(bar.is_terminal());  // a string stream is not a terminal
  for (std::size_t i = 1; i <= 200; ++i) {
    c.now += 0.5;
    bar.update(i);
  }
  bar.finish("done=1");
  const std::string s = out.str();
  CHECK(s.find('\r') == std::string::npos);
  CHECK(count(s, "\n") == 12);  // the first update, 10 %, 20 %, ..., 100 %, and finish
  // 0.5 s for 1 of 200: 199 * 0.5 = 99.5 s left, rounded to 1:40.
  CHECK(s.find("run   0.5% 1/200 elapsed 0:01 eta 1:40\n") == 0);
  CHECK(s.find("run  10.0% 20/200 elapsed 0:10 eta 1:30\n") != std::string::npos);
  CHECK(s.find("run 100.0% 200/200 elapsed 1:40 eta 0:00 done=1\n") != std::string::npos);
  // The same works through a C stream.
  std::FILE* f = std::tmpfile();
  REQUIRE(f != nullptr);
  {
    miqd::io::ProgressBar fb(4, f, {.bar_width = 2, .plain_step_percent = 50.0}, [&c] { return c.now; });
    CHECK_FALSE(fb.is_terminal());
    for (std::size_t i = 1; i <= 4; ++i) fb.update(i);
    fb.finish();
  }
  std::rewind(f);
  std::string back;
  for (int ch = std::fgetc(f); ch != EOF; ch = std::fgetc(f)) back += static_cast<char>(ch);
  std::fclose(f);
  CHECK(count(back, "\n") == 3);  // first update (25 %), 50 %, 100 %; finish adds nothing new
  CHECK(back.find("[#-]  50.0% 2/4") != std::string::npos);
}

TEST_CASE("format: number labels") {
  CHECK(miqd::io::format_number(812.0) == "812");
  CHECK(miqd::io::format_number(20000.0) == "20000");
  CHECK(miqd::io::format_number(0.3125) == "0.3125");
  CHECK(miqd::io::format_number(0.31) == "0.31");
  CHECK(miqd::io::format_number(1234567.5) == "1.235e+06");
  CHECK(miqd::io::format_number(-4.5e-5) == "-4.5e-05");
  CHECK(miqd::io::format_number(-0.0) == "0");
  CHECK(miqd::io::format_number(std::numeric_limits<double>::quiet_NaN()) == "nan");
  CHECK(miqd::io::format_number(-std::numeric_limits<double>::infinity()) == "-inf");
}
