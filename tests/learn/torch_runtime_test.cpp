#include "learn/torch_runtime.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/config/config.h"
#include "core/config/run_folder.h"
#include "support/test_support.h"

namespace tsrl {
namespace {

TEST(TorchRuntime, SetsThreadsAndRecordsTheVersionInManifests) {
  InitTorchRuntime(1);
  EXPECT_EQ(at::get_num_threads(), 1);
  testing::TempDir tmp;
  RunInfo info;
  info.command = "test";
  { RunFolder folder(tmp.path(), LoadConfig({}, {}), info); }
  std::string manifest = testing::ReadText(tmp.File("manifest.yaml"));
  EXPECT_THAT(manifest, ::testing::HasSubstr(std::string("libtorch: \"") + TORCH_VERSION));
  EXPECT_THAT(manifest, ::testing::HasSubstr("OpenBLAS"));  // not the netlib reference BLAS
}

}  // namespace
}  // namespace tsrl
