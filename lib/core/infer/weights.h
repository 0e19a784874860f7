#pragma once
// A small binary file of named float32 tensors: how trained networks travel from libtorch
// (training) to the torch-free inference code (evaluation, rollouts). docs/formats.md §9.
//
// Layout, little-endian: "TSRLW2\n", u64 payload length, the payload (u32 count, then per
// tensor: u32 name length, name, u32 rank, u32 dims[rank], float32 data, row-major), and the
// payload's SHA-256 as 64 hex characters. Loading checks the checksum, bounds every length
// field by the bytes that are left before allocating, and rejects non-finite values, all as
// UsageError naming the file. Files of the first layout ("TSRLW1\n" and the payload, no
// checksum) are still read, with a warning.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace tsrl {

struct NamedTensor {
  std::vector<int64_t> shape;
  std::vector<float> data;
  int64_t rows() const { return shape.empty() ? 1 : shape[0]; }
  int64_t cols() const { return shape.size() < 2 ? 1 : shape[1]; }
};

class WeightFile {
 public:
  void Put(const std::string& name, std::vector<int64_t> shape, std::vector<float> data);
  bool Has(const std::string& name) const { return tensors_.count(name) > 0; }
  // Throws UsageError naming the file and tensor when it is missing or has another shape.
  const NamedTensor& Get(const std::string& name, const std::vector<int64_t>& shape = {}) const;
  const std::map<std::string, NamedTensor>& tensors() const { return tensors_; }

  void Save(const std::string& path) const;  // atomically
  static WeightFile Load(const std::string& path);

 private:
  std::string path_;
  std::map<std::string, NamedTensor> tensors_;
};

}  // namespace tsrl
