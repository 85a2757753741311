#include <doctest/doctest.h>

#include <miqd/algorithm/apportion.hpp>

#include <cstddef>
#include <vector>

using miqd::algorithm::apportion;
using Counts = std::vector<std::size_t>;

TEST_CASE("apportion: largest remainders, worked by hand") {
  // MIQD's shares 1/4, 1/2, 1/4: quotas of 8 are whole; of 10 they are 2.5, 5, 2.5 and the
  // tie for the last one goes to the earlier emitter; of 1 the largest remainder (0.5) wins.
  CHECK(apportion(8, std::vector<double>{0.25, 0.5, 0.25}) == Counts{2, 4, 2});
  CHECK(apportion(10, std::vector<double>{0.25, 0.5, 0.25}) == Counts{3, 5, 2});
  CHECK(apportion(1, std::vector<double>{0.25, 0.5, 0.25}) == Counts{0, 1, 0});
  // Quotas 0.75, 1.5, 0.75 of 3: floors 0, 1, 0, then the two remainders of 0.75.
  CHECK(apportion(3, std::vector<double>{0.25, 0.5, 0.25}) == Counts{1, 1, 1});
  // Halves of 7: 3.5 each, the tie to the first.
  CHECK(apportion(7, std::vector<double>{0.5, 0.5}) == Counts{4, 3});
  // Quotas 0.3 x 10 and 0.7 x 10 are whole in exact arithmetic, not in binary.
  CHECK(apportion(10, std::vector<double>{0.3, 0.7}) == Counts{3, 7});
  // 1/3 each of 100: 33.33 each, the one left over to the first.
  CHECK(apportion(100, std::vector<double>{1, 1, 1}) == Counts{34, 33, 33});
  // Remainders 0.6, 0.2, 0.2 of quotas 2.6, 1.2, 1.2 for shares 13:6:6 of 5.
  CHECK(apportion(5, std::vector<double>{13, 6, 6}) == Counts{3, 1, 1});
  // Scale-free, zero shares get nothing.
  CHECK(apportion(9, std::vector<double>{2, 0, 1}) == Counts{6, 0, 3});
  CHECK(apportion(9, std::vector<double>{1, 0, 0.5}) == Counts{6, 0, 3});
  CHECK(apportion(0, std::vector<double>{1, 1}) == Counts{0, 0});
}

TEST_CASE("apportion: counts add up to the batch and stay within one of the quotas") {
  const std::vector<std::vector<double>> all = {{1}, {0.5, 0.5}, {0.25, 0.5, 0.25},
                                                {0.1, 0.2, 0.3, 0.4}, {0.05, 0.9, 0.05}};
  for (const auto& shares : all) {
    for (std::size_t batch = 0; batch <= 40; ++batch) {
      const auto counts = apportion(batch, shares);
      std::size_t total = 0;
      for (std::size_t i = 0; i < shares.size(); ++i) {
        const double quota = static_cast<double>(batch) * shares[i];
        CHECK(static_cast<double>(counts[i]) > quota - 1);
        CHECK(static_cast<double>(counts[i]) < quota + 1);
        total += counts[i];
      }
      CHECK(total == batch);
    }
  }
}

TEST_CASE("apportion: a negative, non-finite or all-zero share is a ConfigError") {
  CHECK_THROWS_AS(apportion(4, std::vector<double>{0.5, -0.5}), miqd::ConfigError);
  CHECK_THROWS_AS(apportion(4, std::vector<double>{0.5, 1.0 / 0.0}), miqd::ConfigError);
  CHECK_THROWS_AS(apportion(4, std::vector<double>{0, 0}), miqd::ConfigError);
}
