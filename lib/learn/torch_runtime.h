#pragma once
// libtorch process settings. Call once at start-up, before any tensor work.

namespace tsrl {

// One intra-op and one inter-op thread per worker by default (two intra-op threads on a 2-core
// VM made small steps erratic, docs/running.md §7); records the libtorch version in manifests.
void InitTorchRuntime(int intra_op_threads);

}  // namespace tsrl
