#include "learn/torch_runtime.h"

#include <torch/torch.h>

#include <mutex>

#include "core/config/run_folder.h"

namespace tsrl {

void InitTorchRuntime(int intra_op_threads) {
  static std::once_flag interop_once;
  // set_num_interop_threads may only be called once per process, before any parallel work.
  std::call_once(interop_once, [] { at::set_num_interop_threads(1); });
  // One thread count for the whole process: libtorch's intra-op pool and the BLAS under it, so a
  // process given N cores uses N, and two side by side do not oversubscribe (docs/running.md §7).
  at::set_num_threads(intra_op_threads);
  SetBlasThreads(intra_op_threads);
  SetManifestFact("libtorch", TORCH_VERSION);
  SetManifestFact("torch_threads", std::to_string(at::get_num_threads()));
}

}  // namespace tsrl
