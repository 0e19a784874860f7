#include "support/test_support.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "core/config/config.h"
#include "core/data/preprocess.h"
#include "core/infer/dyps_model.h"
#include "core/infer/low_model.h"
#include "core/infer/weights.h"
#include "core/policy/model_card.h"
#include "core/sim/observation.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/progress.h"
#include "core/util/rng.h"
#include "core/util/strings.h"
#include "core/weather/fetch.h"

namespace tsrl::testing {

TempDir::TempDir() {
  char tmpl[] = "/tmp/tsrl_test_XXXXXX";
  char* p = mkdtemp(tmpl);
  if (!p) std::abort();
  path_ = p;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string SourceDir() { return TSRL_SOURCE_DIR; }

std::string SharedDataDir() {
  std::string dir = SourceDir() + "/../shared/data";
  return std::filesystem::is_directory(dir) ? dir : "";
}

std::string FixturePath(const std::string& name) { return SourceDir() + "/tests/fixtures/" + name; }

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::vector<std::string>> ReadCsvRows(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  CsvReader csv(path);
  while (csv.Next()) {
    std::vector<std::string> row;
    for (auto f : csv.fields()) row.emplace_back(f);
    rows.push_back(std::move(row));
  }
  return rows;
}

void MakeSyntheticCity(const std::string& dir, int days, const std::string& preset,
                       std::vector<std::string> sets) {
  Progress::SetQuiet(true);
  Config base = LoadConfig({preset}, {});
  sets.push_back("city.end_date=" + FormatIsoDate(base.city.start_date + (days - 1)));
  PreprocessOptions pre;
  pre.synthetic = true;
  pre.out_dir = dir;
  pre.config = LoadConfig({preset}, sets);
  pre.run.command = "preprocess";
  RunPreprocess(pre);
  FetchWeatherOptions weather;
  weather.synthetic = true;
  weather.out_dir = dir;
  weather.config = LoadConfigOver(dir + "/config.yaml", {}, {});
  weather.run.command = "fetch-weather";
  RunFetchWeather(weather);
}

namespace {

void PutRandomLinear(WeightFile* w, Rng* rng, const std::string& name, int out, int in) {
  std::vector<float> weight(size_t(out) * in), bias(out);
  const double scale = 1.0 / std::sqrt(double(in));
  for (auto& x : weight) x = static_cast<float>(rng->Normal() * scale);
  for (auto& x : bias) x = static_cast<float>(rng->Normal() * 0.01);
  w->Put(name + ".weight", {out, in}, weight);
  w->Put(name + ".bias", {out}, bias);
}

void PutIdentityNorm(WeightFile* w, const std::string& name, int dims) {
  w->Put(name + ".mean", {dims}, std::vector<float>(dims, 0.f));
  w->Put(name + ".var", {dims}, std::vector<float>(dims, 1.f));
  w->Put(name + ".count", {1}, {1.f});
}

}  // namespace

void WriteRandomModels(const std::string& low_dir, const std::string& model_dir,
                       const std::string& variant, uint64_t seed) {
  Rng rng(seed);
  constexpr int kF = SpeedObservation::kFeatures;
  EnsureDirectory(low_dir);
  WeightFile low;
  PutRandomLinear(&low, &rng, "actor.0", 64, kF);
  PutRandomLinear(&low, &rng, "actor.1", 64, 64);
  PutRandomLinear(&low, &rng, "actor.2", 1, 64);
  low.Put("log_std", {1}, {-1.f});
  low.Put("obs_mean", {kF}, std::vector<float>(kF, 0.f));
  low.Put("obs_var", {kF}, std::vector<float>(kF, 1.f));
  low.Put("obs_count", {1}, {1.f});
  low.Save(low_dir + "/policy.bin");
  WriteLowModelInfo(low_dir + "/low.yaml", {kF, 64, 0.3, 0.7, true}, "");

  EnsureDirectory(model_dir);
  constexpr int kFu = DispatchObservation::kUavFeatures, kFz = DispatchObservation::kTaskFeatures,
                kFg = DispatchObservation::kGlobalFeatures;
  const int e = 32, h = 64, hh = 32;
  WeightFile w;
  PutRandomLinear(&w, &rng, "uav_enc.0", h, kFu + kFg);
  PutRandomLinear(&w, &rng, "uav_enc.1", e, h);
  PutRandomLinear(&w, &rng, "task_enc.0", h, kFz + kFg);
  PutRandomLinear(&w, &rng, "task_enc.1", e, h);
  for (const char* n : {"attn_q.0", "attn_k.0", "attn_v.0", "attn_o.0"})
    PutRandomLinear(&w, &rng, n, e, e);
  PutRandomLinear(&w, &rng, "fuse.0", e, 2 * e);
  PutRandomLinear(&w, &rng, "uav_head.0", hh, 2 * e + kFg + 2);
  PutRandomLinear(&w, &rng, "uav_head.1", 1, hh);
  PutRandomLinear(&w, &rng, "task_head.0", hh, 3 * e + 1);
  PutRandomLinear(&w, &rng, "task_head.1", 1, hh);
  PutRandomLinear(&w, &rng, "critic.0", hh, 2 * e + kFg);
  PutRandomLinear(&w, &rng, "critic.1", 1, hh);
  std::vector<float> null_key(e);
  for (auto& x : null_key) x = static_cast<float>(rng.Normal() * 0.1);
  w.Put("null_key", {e}, null_key);
  w.Put("attn_cost", {4}, {-1.f, -0.5f, 0.f, 0.5f});
  PutIdentityNorm(&w, "norm_uav", kFu);
  PutIdentityNorm(&w, "norm_task", kFz);
  PutIdentityNorm(&w, "norm_global", kFg);
  w.Save(model_dir + "/policy.bin");
  ModelCard card;
  card.method = variant == "wo-sd" ? "w/o SD" : "TSRL";
  card.dispatcher = variant;
  card.low_dir = low_dir;
  card.variant = variant;
  card.architecture = {{"embed", e}, {"hidden", h}, {"head_hidden", hh}, {"heads", 4}};
  WriteModelCard(model_dir, card);
}

void WriteRandomDecoModel(const std::string& model_dir, uint64_t seed) {
  Rng rng(seed);
  constexpr int kFu = DispatchObservation::kUavFeatures, kFz = DispatchObservation::kTaskFeatures,
                kFg = DispatchObservation::kGlobalFeatures;
  EnsureDirectory(model_dir);
  WeightFile w;
  // Narrower than the trained network's 512 -> ... -> 32 trunk: the loader reads the widths.
  const int widths[] = {32, 16, 16, 8, 8};
  auto trunk = [&](const std::string& prefix, int in, int out) {
    for (int k = 0; k < 6; ++k) {
      const int width = k < 5 ? widths[k] : out;
      const std::string name = prefix + "." + std::to_string(k);
      PutRandomLinear(&w, &rng, name, width, in);
      if (k < 4) {
        w.Put(name + ".norm.weight", {width}, std::vector<float>(width, 1.f));
        w.Put(name + ".norm.bias", {width}, std::vector<float>(width, 0.f));
      }
      in = width;
    }
  };
  trunk("selector", kFu + kFg + 3, 2);
  trunk("scheduler", kFu + kFz + kFg + 1, 1);
  PutIdentityNorm(&w, "norm_uav", kFu);
  PutIdentityNorm(&w, "norm_task", kFz);
  PutIdentityNorm(&w, "norm_global", kFg);
  w.Save(model_dir + "/policy.bin");
  ModelCard card;
  card.method = "DECO";
  card.dispatcher = "deco";
  card.baseline = true;
  card.variant = "deco";
  card.architecture = {{"trunk", widths[0]}};
  WriteModelCard(model_dir, card);
}

void WriteRandomDypsModel(const std::string& model_dir, uint64_t seed) {
  using namespace dyps;
  Rng rng(seed);
  constexpr int kFu = DispatchObservation::kUavFeatures, kFz = DispatchObservation::kTaskFeatures,
                kFg = DispatchObservation::kGlobalFeatures;
  // Narrower than the trained network (the loader reads the widths from the weights).
  constexpr int kEmbed = 32, kLstmHidden = 24;
  EnsureDirectory(model_dir);
  WeightFile w;
  auto mlp = [&](const std::string& prefix, int in) {
    for (int k = 0; k < 3; ++k, in = kEmbed)
      PutRandomLinear(&w, &rng, prefix + "." + std::to_string(k), kEmbed, in);
  };
  for (int r = 0; r < kRoles; ++r) {
    const std::string p = "role" + std::to_string(r);
    mlp(p + ".state", kFu + kFg);
    mlp(p + ".task", kFz + 1);
    std::vector<float> fake(kEmbed);
    for (auto& x : fake) x = static_cast<float>(rng.Normal());
    w.Put(p + ".fake", {kEmbed}, fake);
  }
  std::vector<float> id(size_t(kMaxAgents) * kRoleEmbed);
  for (auto& x : id) x = static_cast<float>(rng.Normal());
  w.Put("roles.id", {kMaxAgents, kRoleEmbed}, id);
  PutRandomLinear(&w, &rng, "roles.behaviour.0", kRoleEmbed, kLstmHidden);
  PutRandomLinear(&w, &rng, "roles.mid.0", kRoleHidden, 2 * kRoleEmbed);
  PutRandomLinear(&w, &rng, "roles.out.0", kRoles, kRoleHidden);
  PutRandomLinear(&w, &rng, "lstm.ih.0", 4 * kLstmHidden, kStepFeatures);
  PutRandomLinear(&w, &rng, "lstm.hh.0", 4 * kLstmHidden, kLstmHidden);
  PutIdentityNorm(&w, "norm_uav", kFu);
  PutIdentityNorm(&w, "norm_task", kFz);
  PutIdentityNorm(&w, "norm_global", kFg);
  w.Save(model_dir + "/policy.bin");
  ModelCard card;
  card.method = "DyPS";
  card.dispatcher = "dyps";
  card.baseline = true;
  card.variant = "dyps";
  card.architecture = {{"embed", kEmbed}, {"lstm_hidden", kLstmHidden}, {"roles", kRoles}};
  WriteModelCard(model_dir, card);
}

CommandResult RunTsrl(const std::vector<std::string>& args) { return RunTsrlWithEnv({}, args); }

CommandResult RunTsrlWithEnv(const std::vector<std::string>& env,
                             const std::vector<std::string>& args) {
  BackgroundTsrl process(args, env);
  return process.Wait();
}

BackgroundTsrl::BackgroundTsrl(const std::vector<std::string>& args,
                               const std::vector<std::string>& env) {
  const std::string binary = std::string(TSRL_BINARY_DIR) + "/tsrl";
  const std::string out = dir_.File("out"), err = dir_.File("err");
  std::vector<std::string> argv = {binary};
  argv.insert(argv.end(), args.begin(), args.end());
  pid_ = fork();
  if (pid_ == 0) {
    int out_fd = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    int err_fd = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(out_fd, STDOUT_FILENO);
    dup2(err_fd, STDERR_FILENO);
    setenv("TSRL_QUIET", "1", 1);
    for (const auto& e : env) putenv(strdup(e.c_str()));
    std::vector<char*> raw;
    for (auto& a : argv) raw.push_back(a.data());
    raw.push_back(nullptr);
    execv(binary.c_str(), raw.data());
    _exit(127);
  }
}

BackgroundTsrl::~BackgroundTsrl() {
  if (pid_ > 0 && !reaped_) {
    kill(pid_, SIGKILL);
    waitpid(pid_, &status_, 0);
  }
}

void BackgroundTsrl::Signal(int signal) { kill(pid_, signal); }

CommandResult BackgroundTsrl::Wait() {
  if (!reaped_) {
    waitpid(pid_, &status_, 0);
    reaped_ = true;
  }
  CommandResult r;
  r.exit_code = WIFEXITED(status_) ? WEXITSTATUS(status_) : 128 + WTERMSIG(status_);
  r.out = ReadText(dir_.File("out"));
  r.err = ReadText(dir_.File("err"));
  return r;
}

bool WaitFor(double seconds, const std::function<bool()>& predicate) {
  auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (predicate()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return predicate();
}

}  // namespace tsrl::testing
