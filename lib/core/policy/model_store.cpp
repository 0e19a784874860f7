#include "core/policy/model_store.h"

#include "core/policy/learned_methods.h"
#include "core/util/log.h"

namespace tsrl {

std::unique_ptr<DispatchPolicy> ModelStore::Dispatch(const std::string& dir) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto& slot = dispatch_[dir];
  if (!slot) {
    slot = LoadDispatchPolicy(dir);
    log::Debug("loaded the dispatcher in {}", dir);
  }
  return slot->Clone();
}

LowModel ModelStore::Low(const std::string& dir) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto& slot = low_[dir];
  if (!slot) {
    slot = std::make_shared<const LowModel>(LowModel::Load(dir));
    log::Debug("loaded the velocity controller in {}", dir);
  }
  return *slot;
}

}  // namespace tsrl
