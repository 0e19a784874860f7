#pragma once
// Trained models read from disk once per run and shared read-only by every worker: a copy of a
// model shares its weights and gets its own scratch buffers, so `eval` loads each --model and
// --low folder once however many episodes it plays. Thread-safe.

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "core/infer/dispatch_policy.h"
#include "core/infer/low_model.h"

namespace tsrl {

class ModelStore {
 public:
  // Copies that share the weights loaded from `dir` on first use.
  std::unique_ptr<DispatchPolicy> Dispatch(const std::string& dir);
  LowModel Low(const std::string& dir);

 private:
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const DispatchPolicy>> dispatch_;
  std::map<std::string, std::shared_ptr<const LowModel>> low_;
};

}  // namespace tsrl
