#pragma once
// The engine's one way to run work on several threads (docs/ARCHITECTURE.md, "Threads").
// Every stage that runs in parallel takes a thread budget (PipelineOptions::threads, set by the
// CLI's --threads and polymorphd's --engine-threads) and calls one of these; none starts its own
// std::thread. The calling thread is always one of the workers, so a budget of 1 runs everything
// inline, in order, on the caller. The first exception a task throws stops the remaining tasks
// from starting and is rethrown on the calling thread once every worker has finished.

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace polymorph::parallel {

/// Runs body(i, worker_state) for every i in [0, n) on up to `threads` threads; each worker
/// makes one State (scratch buffers reused across its tasks). Indices are taken in order, so
/// put the biggest tasks first for balance.
template <class State, class Body>
void for_each_index_with(size_t n, int threads, Body&& body) {
  const size_t workers = std::min<size_t>(static_cast<size_t>(std::max(threads, 1)), n);
  if (workers <= 1) {
    State state{};
    for (size_t i = 0; i < n; ++i) body(i, state);
    return;
  }
  std::atomic<size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mu;
  auto worker = [&] {
    State state{};
    try {
      for (size_t i; (i = next.fetch_add(1)) < n;) body(i, state);
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mu);
      if (!error) error = std::current_exception();
      next.store(n);
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  for (size_t t = 1; t < workers; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

/// Runs body(i) for every i in [0, n) on up to `threads` threads.
template <class Body>
void for_each_index(size_t n, int threads, Body&& body) {
  struct None {};
  for_each_index_with<None>(n, threads, [&](size_t i, None&) { body(i); });
}

/// Runs a() and b() at once when threads > 1 (b on a second thread), else a() then b().
/// When both throw, a's exception wins (as if they had run one after the other).
template <class A, class B>
void both(int threads, A&& a, B&& b) {
  if (threads <= 1) {
    a();
    b();
    return;
  }
  std::exception_ptr b_error;
  std::thread tb([&] {
    try {
      b();
    } catch (...) {
      b_error = std::current_exception();
    }
  });
  try {
    a();
  } catch (...) {
    tb.join();
    throw;
  }
  tb.join();
  if (b_error) std::rethrow_exception(b_error);
}

/// Runs job(i) for i in [0, n) on up to `threads` workers and done(i) on the calling thread in
/// index order as results become ready (the pipeline joins patches this way). before_each() runs
/// before every job and done (a cancellation check). The first exception (from a job, done or
/// before_each) stops the run and is rethrown once the workers have finished.
template <class Job, class Done>
void ordered(int n, int threads, const std::function<void()>& before_each, Job&& job, Done&& done) {
  auto check = [&] {
    if (before_each) before_each();
  };
  if (threads <= 1 || n <= 1) {
    for (int i = 0; i < n; ++i) {
      check();
      job(i);
      done(i);
    }
    return;
  }
  std::mutex mu;
  std::condition_variable cv;
  std::vector<char> ready(static_cast<size_t>(n), 0);
  std::vector<std::exception_ptr> errors(static_cast<size_t>(n));
  std::atomic<int> next{0};
  std::atomic<bool> stop{false};
  auto worker = [&] {
    for (;;) {
      if (stop.load()) return;
      const int i = next.fetch_add(1);
      if (i >= n) return;
      try {
        check();
        job(i);
      } catch (...) {
        errors[static_cast<size_t>(i)] = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lock(mu);
        ready[static_cast<size_t>(i)] = 1;
      }
      cv.notify_all();
    }
  };
  // The calling thread joins results in order, so all `threads` workers are extra threads: the
  // joiner mostly waits.
  std::vector<std::thread> pool;
  const int n_threads = std::min(threads, n);
  pool.reserve(static_cast<size_t>(n_threads));
  for (int t = 0; t < n_threads; ++t) pool.emplace_back(worker);
  std::exception_ptr first;
  for (int i = 0; i < n && !first; ++i) {
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait(lock, [&] { return ready[static_cast<size_t>(i)] != 0; });
    }
    if (errors[static_cast<size_t>(i)]) {
      first = errors[static_cast<size_t>(i)];
      break;
    }
    try {
      check();
      done(i);
    } catch (...) {
      first = std::current_exception();
    }
  }
  stop.store(true);
  for (auto& th : pool) th.join();
  if (first) std::rethrow_exception(first);
}

}  // namespace polymorph::parallel
