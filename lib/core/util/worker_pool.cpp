#include "core/util/worker_pool.h"

#include <algorithm>

namespace tsrl {

WorkerPool::WorkerPool(int threads) {
  try {
    for (int t = 1; t < std::max(1, threads); ++t) workers_.emplace_back([this] { WorkerLoop(); });
  } catch (...) {  // e.g. the process may start no more threads: stop the ones that started
    Stop();
    throw;
  }
}

WorkerPool::~WorkerPool() { Stop(); }

void WorkerPool::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  for (auto& w : workers_)
    if (w.joinable()) w.join();
  workers_.clear();
}

void WorkerPool::ParallelFor(size_t n, const std::function<void(size_t)>& work) {
  if (workers_.empty() || n <= 1) {  // the same contract as the threaded loop below
    std::exception_ptr error;
    for (size_t i = 0; i < n; ++i) {
      try {
        work(i);
      } catch (...) {
        if (!error) error = std::current_exception();
      }
    }
    if (error) std::rethrow_exception(error);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    work_ = &work;
    size_ = n;
    next_ = 0;
    finished_ = 0;
    error_ = nullptr;
    ++generation_;
  }
  wake_.notify_all();
  Drain();
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [this] { return finished_ == size_; });
  work_ = nullptr;
  if (error_) std::rethrow_exception(error_);
}

// Takes items until none is left; every thread of a loop, the caller included, runs this.
void WorkerPool::Drain() {
  while (true) {
    size_t i;
    const std::function<void(size_t)>* work;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!work_ || next_ >= size_) return;
      i = next_++;
      work = work_;
    }
    std::exception_ptr error;
    try {
      (*work)(i);
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (error && !error_) error_ = error;
    if (++finished_ == size_) done_.notify_all();
  }
}

void WorkerPool::WorkerLoop() {
  uint64_t seen = 0;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || generation_ != seen; });
      if (stopping_) return;
      seen = generation_;
    }
    Drain();
  }
}

}  // namespace tsrl
