#pragma once
// A fixed set of threads and a bounded queue: try_submit refuses work when the queue is full.

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace polymorph::server {

class WorkerPool {
 public:
  WorkerPool(int threads, size_t capacity);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  /// Queues a task; false when `capacity` tasks are already waiting (or the pool stopped).
  /// Tasks must not throw.
  bool try_submit(std::function<void()> task);
  size_t depth() const;
  size_t capacity() const { return capacity_; }
  size_t threads() const { return threads_.size(); }
  /// Finishes running tasks, drops waiting ones, joins the threads.
  void stop();

 private:
  void loop();
  size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace polymorph::server
