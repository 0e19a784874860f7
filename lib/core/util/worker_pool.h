#pragma once
// A fixed set of threads that runs one parallel loop at a time. Started once, so a loop over a
// few items costs a wake-up rather than a thread start (the batched environment steps every
// few microseconds).

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace tsrl {

class WorkerPool {
 public:
  // `threads` workers in all, the calling thread included (1 = no extra threads).
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  // Calls work(i) for every i in [0, n), spread over the workers, and returns when all are
  // done. The first exception thrown by any call is rethrown here (the other items still run).
  void ParallelFor(size_t n, const std::function<void(size_t)>& work);

 private:
  void WorkerLoop();
  void Stop();
  void Drain();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const std::function<void(size_t)>* work_ = nullptr;
  size_t size_ = 0, next_ = 0, finished_ = 0;
  uint64_t generation_ = 0;
  bool stopping_ = false;
  std::exception_ptr error_;
};

}  // namespace tsrl
