#include "learn/checkpoint.h"

#include <cstring>
#include <sstream>

#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace tsrl {

void CheckpointWriter::Module(const std::string& key, torch::nn::Module& module) {
  torch::serialize::OutputArchive sub;
  module.save(sub);
  archive_.write(key, sub);
}

void CheckpointWriter::Optimizer(const std::string& key, FlatAdam& optimizer) {
  archive_.write(key + ".m", optimizer.first_moment());
  archive_.write(key + ".v", optimizer.second_moment());
  Int(key + ".t", optimizer.steps());
}

void CheckpointWriter::Int(const std::string& key, int64_t value) {
  archive_.write(key, torch::tensor({value}, torch::kInt64));
}

void CheckpointWriter::Double(const std::string& key, double value) {
  archive_.write(key, torch::tensor({value}, torch::kFloat64));
}

void CheckpointWriter::Normalizer(const std::string& key, const RunningMeanStd& s) {
  archive_.write(key + ".mean", torch::tensor(s.mean(), torch::kFloat64));
  archive_.write(key + ".var", torch::tensor(s.var(), torch::kFloat64));
  Double(key + ".count", s.count());
}

void CheckpointWriter::RngState(const std::string& key, const Rng& rng) {
  Rng::State st = rng.state();
  int64_t words[4];
  std::memcpy(words, st.s, sizeof words);
  archive_.write(key + ".s", torch::tensor(std::vector<int64_t>(words, words + 4), torch::kInt64));
  Int(key + ".has_spare", st.has_spare);
  Double(key + ".spare", st.spare);
}

void CheckpointWriter::Bytes(const std::string& key, const std::string& bytes) {
  auto t = torch::empty({static_cast<int64_t>(bytes.size())}, torch::kUInt8);
  std::memcpy(t.data_ptr<uint8_t>(), bytes.data(), bytes.size());
  archive_.write(key, t);
}

void CheckpointWriter::Tensor(const std::string& key, const torch::Tensor& tensor) {
  archive_.write(key, tensor.detach().clone());
}

void CheckpointWriter::Save(const std::string& path) {
  // libtorch's own file writer aborts the process when a write fails inside its destructor;
  // in memory nothing can fail, and our writer reports a full disk as an error.
  std::ostringstream buffer;
  archive_.save_to(buffer);
  WriteFileAtomically(path, buffer.str());
}

CheckpointReader::CheckpointReader(const std::string& path) : path_(path) {
  std::string bytes = ReadFile(path);
  std::istringstream in(bytes);
  try {
    archive_.load_from(in);
  } catch (const c10::Error& e) {
    throw UsageError("cannot read checkpoint '" + path + "': " + e.what_without_backtrace());
  }
}

std::string CheckpointReader::Bytes(const std::string& key) {
  torch::Tensor t;
  Read(key, &t);
  t = t.contiguous();
  return std::string(reinterpret_cast<const char*>(t.data_ptr<uint8_t>()), t.numel());
}

torch::Tensor CheckpointReader::Tensor(const std::string& key) {
  torch::Tensor t;
  Read(key, &t);
  return t;
}

bool CheckpointReader::Has(const std::string& key) {
  torch::Tensor t;
  return archive_.try_read(key, t);
}

namespace {

// libtorch's message without its C++ backtrace: the first line.
std::string FirstLine(const c10::Error& e) {
  std::string text = e.what_without_backtrace();
  return text.substr(0, text.find('\n'));
}

}  // namespace

void CheckpointReader::Module(const std::string& key, torch::nn::Module& module) {
  try {
    torch::serialize::InputArchive sub;
    archive_.read(key, sub);
    module.load(sub);
  } catch (const c10::Error& e) {
    throw UsageError(path_ + ": its '" + key + "' network does not fit this run's (" +
                     FirstLine(e) + "); was it trained with another method or widths?");
  }
}

void CheckpointReader::Read(const std::string& key, torch::Tensor* out) {
  try {
    archive_.read(key, *out);
  } catch (const c10::Error& e) {
    throw UsageError(path_ + ": no '" + key + "' (" + FirstLine(e) +
                     "); written by another tsrl version, or damaged");
  }
}

void CheckpointReader::Optimizer(const std::string& key, FlatAdam* optimizer) {
  torch::Tensor m, v;
  Read(key + ".m", &m);
  Read(key + ".v", &v);
  if (m.numel() != optimizer->first_moment().numel())
    throw UsageError(path_ + ": optimiser state has " + std::to_string(m.numel()) +
                     " values, the network " + std::to_string(optimizer->first_moment().numel()) +
                     " (was the config changed?)");
  torch::NoGradGuard no_grad;
  optimizer->first_moment().copy_(m);
  optimizer->second_moment().copy_(v);
  optimizer->set_steps(Int(key + ".t"));
}

int64_t CheckpointReader::Int(const std::string& key) {
  torch::Tensor t;
  Read(key, &t);
  return t.item<int64_t>();
}

double CheckpointReader::Double(const std::string& key) {
  torch::Tensor t;
  Read(key, &t);
  return t.item<double>();
}

void CheckpointReader::Normalizer(const std::string& key, RunningMeanStd* s) {
  torch::Tensor mean, var;
  Read(key + ".mean", &mean);
  Read(key + ".var", &var);
  mean = mean.contiguous();
  var = var.contiguous();
  s->Set(std::vector<double>(mean.data_ptr<double>(), mean.data_ptr<double>() + mean.numel()),
         std::vector<double>(var.data_ptr<double>(), var.data_ptr<double>() + var.numel()),
         Double(key + ".count"));
}

void CheckpointReader::RngState(const std::string& key, Rng* rng) {
  torch::Tensor words;
  Read(key + ".s", &words);
  words = words.contiguous();
  Rng::State st;
  std::memcpy(st.s, words.data_ptr<int64_t>(), sizeof st.s);
  st.has_spare = Int(key + ".has_spare") != 0;
  st.spare = Double(key + ".spare");
  rng->set_state(st);
}

}  // namespace tsrl
