#include "core/infer/weights.h"

#include <cmath>
#include <cstring>
#include <string_view>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/sha256.h"

namespace tsrl {

namespace {
constexpr char kMagic[] = "TSRLW2\n";
constexpr char kLegacyMagic[] = "TSRLW1\n";
constexpr size_t kMagicSize = sizeof(kMagic) - 1;
constexpr size_t kDigestSize = 64;  // hex SHA-256
constexpr uint32_t kMaxRank = 8;

void PutU32(std::string* out, uint32_t v) { out->append(reinterpret_cast<const char*>(&v), 4); }
void PutU64(std::string* out, uint64_t v) { out->append(reinterpret_cast<const char*>(&v), 8); }

class Reader {
 public:
  Reader(std::string_view data, const std::string& path) : data_(data), path_(path) {}
  template <class T>
  T Get() {
    T v;
    Bytes(&v, sizeof v);
    return v;
  }
  void Bytes(void* out, size_t n) {
    if (n > left()) throw UsageError(path_ + ": truncated weight file");
    std::memcpy(out, data_.data() + pos_, n);
    pos_ += n;
  }
  size_t left() const { return data_.size() - pos_; }
  bool done() const { return pos_ == data_.size(); }

 private:
  std::string_view data_;
  const std::string& path_;
  size_t pos_ = 0;
};

std::string ShapeText(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

// The tensors of a payload; every length is checked against what is left before it is used.
std::map<std::string, NamedTensor> ParsePayload(std::string_view payload, const std::string& path) {
  Reader r(payload, path);
  std::map<std::string, NamedTensor> tensors;
  const uint32_t count = r.Get<uint32_t>();
  for (uint32_t i = 0; i < count; ++i) {
    const uint32_t name_size = r.Get<uint32_t>();
    if (name_size > r.left()) throw UsageError(path + ": damaged weight file (tensor name)");
    std::string name(name_size, '\0');
    r.Bytes(name.data(), name.size());
    const uint32_t rank = r.Get<uint32_t>();
    if (rank > kMaxRank) throw UsageError(path + ": damaged weight file (rank of " + name + ")");
    std::vector<int64_t> shape(rank);
    uint64_t n = 1;
    for (auto& d : shape) {
      d = r.Get<uint32_t>();
      n *= uint64_t(d);
      if (n > r.left() / sizeof(float))
        throw UsageError(path + ": damaged weight file (size of " + name + ")");
    }
    std::vector<float> values(n);
    r.Bytes(values.data(), values.size() * sizeof(float));
    for (float v : values)
      if (!std::isfinite(v))
        throw UsageError(path + ": tensor '" + name + "' holds non-finite values (NaN or inf): " +
                         "the training diverged or the file is damaged");
    tensors[name] = {std::move(shape), std::move(values)};
  }
  if (!r.done()) throw UsageError(path + ": trailing bytes after the last tensor");
  return tensors;
}

}  // namespace

void WeightFile::Put(const std::string& name, std::vector<int64_t> shape, std::vector<float> data) {
  int64_t n = 1;
  for (auto d : shape) n *= d;
  if (n != static_cast<int64_t>(data.size()))
    throw std::invalid_argument("tensor " + name + " has " + std::to_string(data.size()) +
                                " values, shape " + ShapeText(shape));
  tensors_[name] = {std::move(shape), std::move(data)};
}

const NamedTensor& WeightFile::Get(const std::string& name,
                                   const std::vector<int64_t>& shape) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end())
    throw UsageError(path_ + ": no tensor '" + name + "' (was it written by this tsrl?)");
  if (!shape.empty() && it->second.shape != shape)
    throw UsageError(path_ + ": tensor '" + name + "' has shape " + ShapeText(it->second.shape) +
                     ", expected " + ShapeText(shape));
  return it->second;
}

void WeightFile::Save(const std::string& path) const {
  std::string payload;
  PutU32(&payload, static_cast<uint32_t>(tensors_.size()));
  for (const auto& [name, t] : tensors_) {
    PutU32(&payload, static_cast<uint32_t>(name.size()));
    payload += name;
    PutU32(&payload, static_cast<uint32_t>(t.shape.size()));
    for (auto d : t.shape) PutU32(&payload, static_cast<uint32_t>(d));
    payload.append(reinterpret_cast<const char*>(t.data.data()), t.data.size() * sizeof(float));
  }
  std::string out(kMagic);
  PutU64(&out, payload.size());
  out += payload;
  out += Sha256Hex(payload);
  WriteFileAtomically(path, out);
}

// Far above any network tsrl trains (SMORE's ~1.5 MB): a FIFO or a runaway file is refused
// rather than read.
constexpr size_t kMaxWeightFileBytes = size_t(1) << 30;

WeightFile WeightFile::Load(const std::string& path) {
  const std::string data = ReadSmallFile(path, kMaxWeightFileBytes, "weight file");
  const std::string_view all(data);
  WeightFile file;
  file.path_ = path;
  if (all.substr(0, kMagicSize) == kLegacyMagic) {
    log::Warn(
        "{}: weight file without a checksum (written by tsrl before 0.2); it is read, but "
        "damage cannot be detected: retrain or re-export it",
        path);
    file.tensors_ = ParsePayload(all.substr(kMagicSize), path);
    return file;
  }
  if (all.substr(0, kMagicSize) != kMagic) throw UsageError(path + ": not a tsrl weight file");
  Reader header(all.substr(kMagicSize), path);
  const uint64_t size = header.Get<uint64_t>();
  const size_t body = kMagicSize + sizeof(uint64_t);
  if (size > all.size() - body || all.size() - body - size != kDigestSize)
    throw UsageError(path + ": damaged weight file (its length does not match the header)");
  const std::string_view payload = all.substr(body, size);
  if (Sha256Hex(payload) != all.substr(body + size))
    throw UsageError(path + ": damaged weight file (checksum mismatch)");
  file.tensors_ = ParsePayload(payload, path);
  return file;
}

}  // namespace tsrl
