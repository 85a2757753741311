#include <doctest/doctest.h>

#include <miqd/parallel/thread_pool.hpp>

#include <atomic>
#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

using miqd::parallel::ThreadPool;

TEST_CASE("ThreadPool: zero threads, or a negative spin, is a ConfigError") {
  CHECK_THROWS_AS(ThreadPool(0), miqd::ConfigError);
  CHECK_THROWS_AS(ThreadPool(2, std::chrono::microseconds(-1)), miqd::ConfigError);
  const std::size_t hardware = std::thread::hardware_concurrency();
  if (hardware >= 2) CHECK(ThreadPool(2).spin() == ThreadPool::default_spin);
  CHECK(ThreadPool(2, std::chrono::microseconds(0)).spin().count() == 0);
  // More threads than the machine has: no spinning.
  if (hardware > 0) CHECK(ThreadPool(hardware + 1).spin().count() == 0);
}

TEST_CASE("ThreadPool: loops in quick succession and after long pauses, spinning or not") {
  // Each loop's two indices must meet (so both threads run it): whether the background
  // thread is still watching for the loop when it starts (short pauses, long spin) or has
  // gone to sleep (no spin, or a pause longer than the spin), it must join every loop.
  using std::chrono::microseconds;
  for (const auto spin : {microseconds(0), microseconds(50), microseconds(20000)}) {
    CAPTURE(spin.count());
    ThreadPool pool(2, spin);
    int met = 0;
    for (int loop = 0; loop < 60; ++loop) {
      if (loop % 20 == 19) std::this_thread::sleep_for(std::chrono::milliseconds(2));  // longer than 50 us
      std::atomic<int> arrived{0};
      std::atomic<int> together{0};
      pool.parallel_for(2, [&](std::size_t, std::size_t) {
        arrived.fetch_add(1);
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
        while (arrived.load() < 2 && std::chrono::steady_clock::now() < deadline) std::this_thread::yield();
        if (arrived.load() == 2) together.fetch_add(1);
      });
      met += together.load() == 2;
    }
    CHECK(met == 60);
  }
}

TEST_CASE("ThreadPool: a pool whose threads are watching for a loop is destroyed at once") {
  // With a spin of a minute, the destructor must stop the watching threads, not wait for
  // their spin to run out.
  const auto start = std::chrono::steady_clock::now();
  {
    ThreadPool pool(3, std::chrono::minutes(1));
    std::atomic<int> c{0};
    pool.parallel_for(6, [&](std::size_t, std::size_t) { c += 1; });
    CHECK(c.load() == 6);
  }
  CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(20));
}

TEST_CASE("ThreadPool: every index runs exactly once, on a valid worker") {
  for (std::size_t threads : {1, 2, 3, 8}) {
    CAPTURE(threads);
    ThreadPool pool(threads);
    CHECK(pool.num_threads() == threads);
    for (std::size_t n : {0, 1, 7, 5000}) {
      std::vector<std::atomic<int>> count(n);
      std::atomic<bool> bad_worker{false};
      pool.parallel_for(n, [&](std::size_t i, std::size_t worker) {
        count[i].fetch_add(1);
        if (worker >= threads) bad_worker = true;
      });
      CHECK_FALSE(bad_worker.load());
      std::size_t wrong = 0;
      for (auto& c : count) wrong += (c.load() != 1);
      CHECK(wrong == 0);
    }
  }
}

TEST_CASE("ThreadPool: one thread runs inline on the caller in index order") {
  ThreadPool pool(1);
  std::vector<std::size_t> order;
  const auto caller = std::this_thread::get_id();
  bool same_thread = true;
  pool.parallel_for(5, [&](std::size_t i, std::size_t worker) {
    order.push_back(i);
    same_thread = same_thread && std::this_thread::get_id() == caller && worker == 0;
  });
  CHECK(order == std::vector<std::size_t>{0, 1, 2, 3, 4});
  CHECK(same_thread);
}

TEST_CASE("ThreadPool: the workers really run concurrently") {
  // Four tasks that each wait for all four to have started: they can only all succeed
  // when four threads run them at the same time.
  ThreadPool pool(4);
  std::atomic<int> arrived{0};
  std::atomic<int> met{0};
  pool.parallel_for(4, [&](std::size_t, std::size_t) {
    arrived.fetch_add(1);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (arrived.load() < 4 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::yield();
    }
    if (arrived.load() == 4) met.fetch_add(1);
  });
  CHECK(met.load() == 4);
}

TEST_CASE("ThreadPool: the exception of the smallest failing index reaches the caller "
          "after all indices ran") {
  for (std::size_t threads : {1, 4}) {
    CAPTURE(threads);
    ThreadPool pool(threads);
    std::vector<std::atomic<int>> count(100);
    try {
      pool.parallel_for(100, [&](std::size_t i, std::size_t) {
        count[i].fetch_add(1);
        if (i == 71 || i == 13 || i == 42) throw std::runtime_error("index " + std::to_string(i));
      });
      FAIL("no exception");
    } catch (const std::runtime_error& e) {
      CHECK(std::string(e.what()) == "index 13");
    }
    for (auto& c : count) CHECK(c.load() == 1);
    // The pool is still usable afterwards.
    std::atomic<int> sum{0};
    pool.parallel_for(10, [&](std::size_t i, std::size_t) { sum += static_cast<int>(i); });
    CHECK(sum.load() == 45);
  }
}

TEST_CASE("ThreadPool: many consecutive loops, and loops from two caller threads") {
  ThreadPool pool(3);
  std::atomic<long> total{0};
  for (int loop = 0; loop < 2000; ++loop) {
    pool.parallel_for(3, [&](std::size_t i, std::size_t) { total += static_cast<long>(i) + 1; });
  }
  CHECK(total.load() == 2000L * 6);

  std::atomic<long> a{0}, b{0};
  std::thread other([&] {
    for (int loop = 0; loop < 200; ++loop)
      pool.parallel_for(10, [&](std::size_t, std::size_t) { a += 1; });
  });
  for (int loop = 0; loop < 200; ++loop)
    pool.parallel_for(10, [&](std::size_t, std::size_t) { b += 1; });
  other.join();
  CHECK(a.load() == 2000);
  CHECK(b.load() == 2000);
}

TEST_CASE("ThreadPool: a nested loop on the same pool is a ConfigError, not a deadlock") {
  for (std::size_t threads : {1, 2}) {
    ThreadPool pool(threads);
    CHECK_THROWS_AS(pool.parallel_for(4,
                                      [&](std::size_t, std::size_t) {
                                        pool.parallel_for(2, [](std::size_t, std::size_t) {});
                                      }),
                    miqd::ConfigError);
    // Another pool inside a loop body is fine.
    ThreadPool inner(2);
    std::atomic<int> runs{0};
    pool.parallel_for(3, [&](std::size_t, std::size_t) {
      std::atomic<int> local{0};
      // Only one outer body at a time may use `inner` (its loops are serialised anyway).
      inner.parallel_for(2, [&](std::size_t, std::size_t) { local += 1; });
      runs += local.load();
    });
    CHECK(runs.load() == 6);
  }
}

TEST_CASE("ThreadPool: construction and destruction are clean, idle or not") {
  for (int k = 0; k < 50; ++k) {
    auto pool = std::make_unique<ThreadPool>(static_cast<std::size_t>(1 + k % 5));
    if (k % 2 == 0) {
      std::atomic<int> c{0};
      pool->parallel_for(8, [&](std::size_t, std::size_t) { c += 1; });
      CHECK(c.load() == 8);
    }
    pool.reset();
  }
}
