/**
 * @file
 * @brief parallel::ThreadPool, a fixed set of worker threads running parallel_for loops.
 */
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include <miqd/core/error.hpp>

namespace miqd::parallel {

/**
 * @brief A fixed number of threads that run the iterations of parallel_for() loops.
 *
 * @code{.cpp}
 * miqd::parallel::ThreadPool pool(4);
 * std::vector<double> out(100);
 * pool.parallel_for(out.size(), [&](std::size_t i, std::size_t worker) {
 *   out[i] = work(i, scratch[worker]);   // one scratch buffer per worker, no locking
 * });
 * @endcode
 *
 * `num_threads()` participants run each loop: the calling thread (worker index 0) and
 * `num_threads() - 1` background threads (worker indices 1 ..). With one thread the loop
 * runs inline on the caller, in index order. Iterations are handed out dynamically (an
 * atomic counter), so which worker runs which index varies from run to run; code whose
 * results must not depend on the thread count keys its randomness and its outputs on the
 * index `i`, and uses `worker` only to pick scratch space.
 *
 * The pool has no global state: it owns its threads, which wait on a condition variable
 * between loops and are joined by the destructor. A background thread that wakes after
 * the caller has already run every index of a loop does not join it, so on a machine
 * whose other cores are busy a short loop costs no wait for a thread to be scheduled.
 *
 * Before they sleep, the background threads watch for the next loop for a while (`spin`,
 * 200 microseconds by default), and the caller watches for the last of them to leave a
 * loop: a critic's training runs one short loop after another (three per step, a few
 * hundred microseconds each, with a few tens of serial work between them), and waking a
 * sleeping thread and being woken again cost about 25 microseconds a loop on the
 * project's virtual machine, against 2-3 with the spin (`bench_thread_pool`). A thread
 * that finds no loop within `spin` sleeps as before, so an idle pool costs nothing. A pool
 * of more threads than the machine has does not spin, and neither does a pool of one
 * thread (there is no other thread to wait for); processes that share the cores (several
 * runs on one machine) are best given one thread each, or `spin` 0.
 *
 * parallel::run() runs the same loop body on a pool or, without one, inline in index
 * order: code that can take an optional pool (the critics' training, for example) has one
 * path for both, and with it the same results.
 */
class ThreadPool {
 public:
  /// How long a thread watches for the next loop (or the caller for the end of one)
  /// before it sleeps, by default.
  static constexpr std::chrono::microseconds default_spin{200};

  /**
   * @brief Starts `num_threads - 1` background threads (the caller is the last one).
   * @param num_threads total participants in each loop, >= 1.
   * @param spin how long a background thread watches for the next loop before it sleeps,
   *        and the caller for the end of a loop (0: sleep at once). It changes no result.
   *        A pool of more threads than the machine has hardware threads does not spin:
   *        its watching threads would take the cores of those with work.
   * @throws miqd::ConfigError when num_threads is 0 or `spin` is negative.
   */
  explicit ThreadPool(std::size_t num_threads, std::chrono::microseconds spin = default_spin)
      : num_threads_(num_threads), spin_(spin) {
    if (spin.count() < 0) {
      throw ConfigError("ThreadPool: spin must be >= 0 microseconds, got " + std::to_string(spin.count()));
    }
    const std::size_t hardware = std::thread::hardware_concurrency();
    if (hardware > 0 && num_threads > hardware) spin_ = std::chrono::microseconds(0);
    if (num_threads == 0) {
      throw ConfigError("ThreadPool: num_threads must be >= 1, got 0");
    }
    workers_.reserve(num_threads - 1);
    try {
      for (std::size_t w = 1; w < num_threads; ++w) {
        workers_.emplace_back([this, w] { worker_loop(w); });
      }
    } catch (...) {
      shutdown();
      throw;
    }
  }

  ThreadPool(const ThreadPool&) = delete;             ///< threads are not copyable
  ThreadPool& operator=(const ThreadPool&) = delete;  ///< threads are not copyable

  /// @brief Stops and joins the background threads (after any running loop has ended).
  ~ThreadPool() { shutdown(); }

  /// @brief Number of participants in each loop (worker indices are in [0, num_threads())).
  [[nodiscard]] std::size_t num_threads() const noexcept { return num_threads_; }
  /// @brief How long a thread watches for the next loop, or the end of one, before it sleeps
  /// (0 when the pool has more threads than the machine has hardware threads).
  [[nodiscard]] std::chrono::microseconds spin() const noexcept { return spin_; }

  /**
   * @brief Calls f(i, worker) once for every i in [0, n) and returns when all are done.
   *
   * @tparam F callable as `f(std::size_t i, std::size_t worker)`; called concurrently from
   *         several threads, so it must be safe to call that way.
   * @param n number of iterations.
   * @param f the loop body.
   *
   * Every index runs, even when some throw: once all have finished, the exception of the
   * smallest index that threw is rethrown on the caller (the smallest, not the first in
   * time, so that what the caller sees does not depend on scheduling).
   *
   * Loops are serialised: concurrent calls from different threads run one after the
   * other. Calling parallel_for on the same pool from inside `f` would wait on itself; it
   * is detected and reported as miqd::ConfigError.
   */
  template <class F>
  void parallel_for(std::size_t n, F&& f) {
    static_assert(std::is_invocable_v<F&, std::size_t, std::size_t>,
                  "ThreadPool::parallel_for: f must be callable as f(std::size_t i, "
                  "std::size_t worker)");
    if (n == 0) return;
    if (is_participant()) {
      throw ConfigError("ThreadPool::parallel_for: called from inside a loop body running "
                        "on the same pool (nested loops on one pool are not supported)");
    }
    std::lock_guard<std::mutex> serial(loop_mutex_);
    using Body = std::remove_reference_t<F>;
    Job job;
    job.n = n;
    job.body = static_cast<const void*>(std::addressof(f));
    job.call = [](const void* body, std::size_t i, std::size_t worker) {
      (*static_cast<Body*>(const_cast<void*>(body)))(i, worker);
    };

    if (workers_.empty()) {
      // One participant: inline, in index order.
      set_caller(std::this_thread::get_id());
      run_indices(job, 0);
      set_caller(std::thread::id());
      finish(job);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      job_ = &job;
      caller_ = std::this_thread::get_id();
      ++generation_;
    }
    wake_.notify_all();
    run_indices(job, 0);
    {
      // Every index has been claimed. A background thread joins the loop only while job_
      // points at it and counts itself in active_ (both under the mutex), so once job_ is
      // cleared and active_ is 0 none of them touches `job` (which lives on this stack
      // frame) any more; one that wakes later sees no job and goes back to sleep.
      std::unique_lock<std::mutex> lock(mutex_);
      job_ = nullptr;
    }
    spin_until([this] { return active_.load(std::memory_order_acquire) == 0; });
    {
      std::unique_lock<std::mutex> lock(mutex_);
      done_.wait(lock, [this] { return active_ == 0; });
      caller_ = std::thread::id();
    }
    finish(job);
  }

 private:
  struct Job {
    std::size_t n = 0;
    const void* body = nullptr;
    void (*call)(const void*, std::size_t, std::size_t) = nullptr;
    std::atomic<std::size_t> next{0};
    std::mutex error_mutex;
    std::exception_ptr error;
    std::size_t error_index = std::numeric_limits<std::size_t>::max();
  };

  static void run_indices(Job& job, std::size_t worker) {
    for (;;) {
      const std::size_t i = job.next.fetch_add(1, std::memory_order_relaxed);
      if (i >= job.n) return;
      try {
        job.call(job.body, i, worker);
      } catch (...) {
        std::lock_guard<std::mutex> lock(job.error_mutex);
        if (i < job.error_index) {
          job.error_index = i;
          job.error = std::current_exception();
        }
      }
    }
  }

  static void finish(Job& job) {
    if (job.error) std::rethrow_exception(job.error);
  }

  void set_caller(std::thread::id id) {
    std::lock_guard<std::mutex> lock(mutex_);
    caller_ = id;
  }

  bool is_participant() const {
    const auto self = std::this_thread::get_id();
    for (const auto& t : workers_) {
      if (t.get_id() == self) return true;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    return caller_ == self;
  }

  // Calls `ready` until it returns true or `spin_` has passed; returns its last answer.
  // Every 64 polls it also yields the core, so that on a machine with more runnable
  // threads than cores a watching thread does not hold up one that has work.
  template <class Ready>
  bool spin_until(Ready&& ready) const {
    if (spin_.count() == 0) return ready();
    const auto deadline = std::chrono::steady_clock::now() + spin_;
    for (unsigned i = 1;; ++i) {
      if (ready()) return true;
#if defined(__x86_64__) || defined(__i386__)
      __builtin_ia32_pause();
#endif
      if (i % 64 == 0 && std::chrono::steady_clock::now() >= deadline) return ready();
    }
  }

  void worker_loop(std::size_t worker) {
    std::uint64_t seen = 0;
    for (;;) {
      spin_until([&] {
        return stop_.load(std::memory_order_acquire) || generation_.load(std::memory_order_acquire) != seen;
      });
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      Job* job = job_;
      if (job == nullptr) continue;  // woke after the caller finished that loop
      ++active_;
      lock.unlock();
      run_indices(*job, worker);
      lock.lock();
      if (--active_ == 0) done_.notify_all();
    }
  }

  void shutdown() noexcept {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : workers_) {
      if (t.joinable()) t.join();
    }
    workers_.clear();
  }

  std::size_t num_threads_;
  std::chrono::microseconds spin_;  // 0 when the pool oversubscribes the machine
  std::vector<std::thread> workers_;
  std::mutex loop_mutex_;          // one loop at a time
  mutable std::mutex mutex_;       // guards everything below
  std::condition_variable wake_;   // a new loop or stop
  std::condition_variable done_;   // the last background thread left the loop
  Job* job_ = nullptr;
  std::thread::id caller_;
  // Written under mutex_; atomic so that a spinning thread may read them without it.
  std::atomic<std::size_t> active_{0};        // background threads inside the current loop
  std::atomic<std::uint64_t> generation_{0};  // loops started
  std::atomic<bool> stop_{false};
};

/**
 * @brief Runs f(i, worker) for every i in [0, n): on `pool` when one is given
 * (ThreadPool::parallel_for), else inline on the caller, in index order, as worker 0.
 *
 * @tparam F callable as `f(std::size_t i, std::size_t worker)`.
 * @param pool the pool, or nullptr for the inline loop.
 * @param n number of iterations.
 * @param f the loop body.
 *
 * Both ways run the same body once per index, so a body whose effects are keyed on `i`
 * gives the same results with or without a pool, whatever its size. An exception is
 * handled as parallel_for handles it: every index runs, then the one of the smallest index
 * that threw is rethrown.
 */
template <class F>
void run(ThreadPool* pool, std::size_t n, F&& f) {
  if (pool != nullptr) {
    pool->parallel_for(n, f);
    return;
  }
  std::exception_ptr error;
  for (std::size_t i = 0; i < n; ++i) {
    try {
      f(i, std::size_t{0});
    } catch (...) {
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace miqd::parallel
