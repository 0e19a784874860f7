#include "core/eval/speed_tuning.h"

#include <algorithm>

#include "core/policy/heuristics.h"
#include "core/policy/registry.h"
#include "core/sim/scenario.h"
#include "core/util/atomic_file.h"
#include "core/util/csv.h"
#include "core/util/error.h"
#include "core/util/log.h"
#include "core/util/strings.h"

namespace tsrl {

SpeedComparison CompareConstantSpeeds(const ScenarioSource& source, const Config& config,
                                      const std::string& dispatcher,
                                      const std::vector<double>& fractions,
                                      const std::vector<EpisodeKey>& episodes, int threads) {
  SpeedComparison out;
  for (double f : fractions) {
    SpeedCandidate c;
    c.fraction = f;
    c.profits = Profits(PlayEpisodes(
        source, config, episodes,
        [&] {
          ComponentContext ctx;
          ctx.config = &config;
          return Components{MakeDispatcher(dispatcher, ctx),
                            std::make_unique<ConstantSpeedController>(f)};
        },
        threads));
    out.candidates.push_back(std::move(c));
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / v.size();
  };
  const SpeedCandidate* max = nullptr;
  for (const auto& c : out.candidates)
    if (c.fraction == 1.0) max = &c;
  for (size_t k = 0; k < out.candidates.size(); ++k) {
    SpeedCandidate& c = out.candidates[k];
    if (max) c.vs_max = ComparePaired(max->profits, c.profits);
    if (mean(c.profits) > mean(out.candidates[out.best].profits)) out.best = k;
  }
  return out;
}

TuneSpeedResult RunTuneSpeed(const TuneSpeedOptions& opt) {
  if (opt.data_dir.empty()) throw UsageError("tune-speed needs --data DIR (a city folder)");
  if (opt.out_dir.empty()) throw UsageError("tune-speed needs --out DIR");
  const Config& base = opt.config;
  std::vector<double> fractions =
      opt.fractions.empty() ? base.low.train.init_fractions : opt.fractions;
  for (double f : fractions)
    if (!(f > 0 && f <= 1))
      throw UsageError("--fractions: " + FormatDouble(f) + " is not in (0, 1]");
  ScenarioSource source = ScenarioSource::FromCityFolder(base, opt.data_dir);
  std::vector<Date> days = source.Days(opt.split, opt.days);
  if (days.empty()) throw UsageError(opt.data_dir + " has no " + SplitName(opt.split) + " days");
  const std::vector<EpisodeKey> episodes = EpisodeGrid(days, opt.seeds);
  std::vector<int> fleets = opt.uavs.empty() ? std::vector<int>{base.uav.count} : opt.uavs;
  RunFolder folder(opt.out_dir, base, opt.run, RunFolderOptions::Staged());

  TuneSpeedResult result;
  result.tuned.dispatcher = opt.dispatcher;
  std::string csv = CsvHeader({"uavs", "fraction", "profit_mean", "delta_vs_max", "delta_ci_low",
                               "delta_ci_high", "chosen"});
  result.table = "tune-speed: mean J (cents/day) of " + opt.dispatcher +
                 " at constant airspeed fractions, " + std::to_string(days.size()) + " " +
                 SplitName(opt.split) + " days x " + std::to_string(opt.seeds) +
                 " seeds, paired against v_max\n";
  for (int n : fleets) {
    Config config = base;
    config.uav.count = n;
    SpeedComparison cmp =
        CompareConstantSpeeds(source, config, opt.dispatcher, fractions, episodes, opt.threads);
    const double chosen = cmp.candidates[cmp.best].fraction;
    result.tuned.fraction[n] = chosen;
    result.table += "  " + std::to_string(n) + " UAVs:";
    for (size_t k = 0; k < cmp.candidates.size(); ++k) {
      const SpeedCandidate& c = cmp.candidates[k];
      const PairedDelta& d = c.vs_max;
      double mean = 0;
      for (double p : c.profits) mean += p;
      mean /= std::max<size_t>(1, c.profits.size());
      csv += CsvLine()
                 .Add(n)
                 .Add(c.fraction)
                 .AddFixed(mean, 2)
                 .AddFixed(d.relative(), 6)
                 .AddFixed(d.relative_low(), 6)
                 .AddFixed(d.relative_high(), 6)
                 .Add(k == cmp.best ? 1 : 0)
                 .Finish();
      result.table += "  " + FormatFixed(c.fraction, 2) + ": " + FormatFixed(mean, 0) +
                      (d.n && c.fraction != 1.0 ? " (" + FormatRelative(d) + ")" : "") +
                      (k == cmp.best ? " <-" : "");
    }
    result.table += "\n";
    log::Info("{} UAVs: constant {} v_max has the best J", n, FormatFixed(chosen, 2));
  }
  WriteFileAtomically(folder.Path("tuning.csv"), csv);
  result.tuned.split = SplitName(opt.split);
  result.tuned.days = static_cast<int>(days.size());
  result.tuned.seeds = opt.seeds;
  WriteTunedSpeeds(folder.Path("tuned.yaml"), result.tuned);
  folder.Complete();
  return result;
}

}  // namespace tsrl
