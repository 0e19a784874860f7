#include "core/infer/weights.h"

#include <cstring>

#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace tsrl {

namespace {
constexpr char kMagic[] = "TSRLW1\n";

void PutU32(std::string* out, uint32_t v) { out->append(reinterpret_cast<const char*>(&v), 4); }

class Reader {
 public:
  Reader(const std::string& data, const std::string& path) : data_(data), path_(path) {}
  uint32_t U32() {
    uint32_t v;
    Bytes(&v, 4);
    return v;
  }
  void Bytes(void* out, size_t n) {
    if (pos_ + n > data_.size()) throw UsageError(path_ + ": truncated weight file");
    std::memcpy(out, data_.data() + pos_, n);
    pos_ += n;
  }
  bool done() const { return pos_ == data_.size(); }

 private:
  const std::string& data_;
  const std::string& path_;
  size_t pos_ = 0;
};

std::string ShapeText(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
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
  std::string out(kMagic);
  PutU32(&out, static_cast<uint32_t>(tensors_.size()));
  for (const auto& [name, t] : tensors_) {
    PutU32(&out, static_cast<uint32_t>(name.size()));
    out += name;
    PutU32(&out, static_cast<uint32_t>(t.shape.size()));
    for (auto d : t.shape) PutU32(&out, static_cast<uint32_t>(d));
    out.append(reinterpret_cast<const char*>(t.data.data()), t.data.size() * sizeof(float));
  }
  WriteFileAtomically(path, out);
}

WeightFile WeightFile::Load(const std::string& path) {
  std::string data = ReadFile(path);
  if (data.compare(0, sizeof(kMagic) - 1, kMagic) != 0)
    throw UsageError(path + ": not a tsrl weight file");
  WeightFile file;
  file.path_ = path;
  Reader r(data, path);
  char magic[sizeof(kMagic) - 1];
  r.Bytes(magic, sizeof magic);
  uint32_t count = r.U32();
  for (uint32_t i = 0; i < count; ++i) {
    std::string name(r.U32(), '\0');
    r.Bytes(name.data(), name.size());
    std::vector<int64_t> shape(r.U32());
    int64_t n = 1;
    for (auto& d : shape) n *= (d = r.U32());
    std::vector<float> values(n);
    r.Bytes(values.data(), values.size() * sizeof(float));
    file.tensors_[name] = {std::move(shape), std::move(values)};
  }
  if (!r.done()) throw UsageError(path + ": trailing bytes after the last tensor");
  return file;
}

}  // namespace tsrl
