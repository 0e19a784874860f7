#include "core/eval/tables.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>

#include "core/eval/paired.h"
#include "core/util/csv.h"
#include "core/util/strings.h"

namespace tsrl {

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  double pos = p / 100.0 * (v.size() - 1);
  size_t lo = static_cast<size_t>(std::floor(pos));
  size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - lo);
}

namespace {

using Episode = std::pair<std::string, uint64_t>;  // (date, seed)
// One group's training runs in train_seed order (so the tables do not depend on the order of
// the --model flags): each run's profit per episode.
struct GroupRuns {
  std::vector<std::optional<uint64_t>> seeds;
  std::vector<std::map<Episode, double>> profits;

  void Add(const ResultRow& r) {
    const auto at = std::lower_bound(seeds.begin(), seeds.end(), r.train_seed);
    const size_t k = at - seeds.begin();
    if (at == seeds.end() || *at != r.train_seed) {
      seeds.insert(at, r.train_seed);
      profits.emplace(profits.begin() + long(k));
    }
    profits[k][{r.date, r.seed}] = r.profit;
  }
};

// "DECO" for "DECO+max": the trained method a label flies.
std::string_view BaseLabel(std::string_view label) { return label.substr(0, label.find('+')); }

// The episodes every run of both groups played, in (date, seed) order.
std::vector<Episode> SharedEpisodes(const GroupRuns& a, const GroupRuns& b) {
  std::vector<Episode> shared;
  for (const auto& [episode, profit] : a.profits[0]) {
    auto played = [&](const GroupRuns& g) {
      return std::all_of(g.profits.begin(), g.profits.end(),
                         [&](const auto& run) { return run.count(episode) > 0; });
    };
    if (played(a) && played(b)) shared.push_back(episode);
  }
  return shared;
}

RunProfits OnEpisodes(const GroupRuns& g, const std::vector<Episode>& episodes) {
  RunProfits out;
  for (const auto& run : g.profits) {
    out.emplace_back();
    for (const auto& e : episodes) out.back().push_back(run.at(e));
  }
  return out;
}

RunProfits AllEpisodes(const GroupRuns& g) {
  RunProfits out;
  for (const auto& run : g.profits) {
    out.emplace_back();
    for (const auto& [episode, profit] : run) out.back().push_back(profit);
  }
  return out;
}

struct Groups {
  std::vector<SummaryRow> rows;
  std::vector<GroupRuns> runs;
};

// Groups by (city, method, uavs), and by the training run too when `by_run`, with each group's
// statistics (Δ is left to Compare).
Groups Group(const std::vector<ResultRow>& rows, bool by_run) {
  Groups out;
  using Key = std::tuple<std::string, std::string, int, std::optional<uint64_t>>;
  std::map<Key, size_t> index;
  std::vector<std::vector<const ResultRow*>> members;
  for (const auto& r : rows) {
    const std::optional<uint64_t> run = by_run ? r.train_seed : std::nullopt;
    auto key = std::make_tuple(r.city, r.method, r.uavs, run);
    auto it = index.find(key);
    if (it == index.end()) {
      it = index.emplace(key, out.rows.size()).first;
      SummaryRow s;
      s.city = r.city;
      s.synthetic = r.synthetic;
      s.method = r.method;
      s.baseline = r.baseline;
      s.speed = r.speed;
      s.uavs = r.uavs;
      s.train_seed = run;
      out.rows.push_back(s);
      members.emplace_back();
    }
    members[it->second].push_back(&r);
  }
  out.runs.resize(out.rows.size());
  for (size_t g = 0; g < out.rows.size(); ++g) {
    SummaryRow& s = out.rows[g];
    double ratio = 0;
    std::vector<double> decisions, profits;
    std::set<std::string> days;
    std::set<uint64_t> seeds;
    for (const ResultRow* r : members[g]) {
      out.runs[g].Add(*r);
      s.trained |= r->train_seed.has_value();
      profits.push_back(r->profit);
      ratio += r->upper_bound > 0 ? r->profit / r->upper_bound : 0;
      decisions.insert(decisions.end(), r->decision_ms.begin(), r->decision_ms.end());
      days.insert(r->date);
      seeds.insert(r->seed);
    }
    const RunProfits by_run_profits = AllEpisodes(out.runs[g]);
    std::vector<double> run_means;
    for (const auto& run : by_run_profits) run_means.push_back(Mean(run));
    s.profit_mean = Mean(run_means);
    s.runs = static_cast<int>(by_run_profits.size());
    s.train_std = BetweenRunStd(by_run_profits);
    s.profit_iqm = InterquartileMean(profits);
    const double pooled_mean = Mean(profits);
    double var = 0;
    for (double p : profits) var += (p - pooled_mean) * (p - pooled_mean);
    s.profit_std = std::sqrt(var / double(profits.size()));
    s.profit_over_ub = ratio / double(profits.size());
    s.decision_ms = Percentile(decisions, 50);
    s.days = static_cast<int>(days.size());
    s.seeds = static_cast<int>(seeds.size());
  }
  return out;
}

// The best baseline (highest mean J) of each city and fleet size among `pooled`'s rows.
size_t BestBaseline(const Groups& pooled, const SummaryRow& s) {
  size_t best = pooled.rows.size();
  for (size_t o = 0; o < pooled.rows.size(); ++o) {
    const SummaryRow& r = pooled.rows[o];
    if (r.baseline && r.city == s.city && r.uavs == s.uavs &&
        (best == pooled.rows.size() || r.profit_mean > pooled.rows[best].profit_mean))
      best = o;
  }
  return best;
}

// s's Δ against the reference group, paired episode by episode (over the episodes every run
// of both played), its runs as the same models when both are one method's (DECO+max, DECO);
// none when they share no episode or the reference's mean is 0.
std::optional<RunsComparison> CompareGroups(const SummaryRow& ref, const GroupRuns& ref_runs,
                                            const SummaryRow& s, const GroupRuns& runs,
                                            const BootstrapOptions& bootstrap) {
  const std::vector<Episode> shared = SharedEpisodes(ref_runs, runs);
  if (shared.empty()) return std::nullopt;
  const RunPairing pairing =
      BaseLabel(ref.method) == BaseLabel(s.method) && ref_runs.seeds == runs.seeds
          ? RunPairing::kSameRuns
          : RunPairing::kIndependent;
  const RunsComparison c =
      CompareRuns(OnEpisodes(ref_runs, shared), OnEpisodes(runs, shared), bootstrap, pairing);
  if (c.delta.mean_a == 0) return std::nullopt;
  return c;
}

// The fixed reference's group for s: `reference` flown by s's speed controller, same city and
// fleet size; none for the reference's own rows.
size_t FixedReference(const Groups& pooled, const SummaryRow& s, const std::string& reference) {
  if (reference.empty() || BaseLabel(s.method) == reference) return pooled.rows.size();
  for (size_t o = 0; o < pooled.rows.size(); ++o) {
    const SummaryRow& r = pooled.rows[o];
    if (BaseLabel(r.method) == reference && r.speed == s.speed && r.city == s.city &&
        r.uavs == s.uavs)
      return o;
  }
  return pooled.rows.size();
}

void Compare(const SummaryRow& ref, const GroupRuns& ref_runs, const GroupRuns& runs,
             const BootstrapOptions& bootstrap, SummaryRow* s) {
  const std::optional<RunsComparison> compared = CompareGroups(ref, ref_runs, *s, runs, bootstrap);
  if (!compared) return;
  const RunsComparison& c = *compared;
  s->has_delta = true;
  s->delta_vs_best_baseline = c.delta.relative();
  s->delta_ci_low = c.delta.relative_low();
  s->delta_ci_high = c.delta.relative_high();
  s->delta_significant = c.delta.significant();
  s->delta_bootstrapped = c.bootstrapped;
  s->p_improve = c.p_improve;
  s->p_improve_low = c.p_improve_low;
  s->p_improve_high = c.p_improve_high;
  s->train_share = c.train_share;
}

}  // namespace

std::vector<SummaryRow> Summarise(const std::vector<ResultRow>& rows,
                                  const BootstrapOptions& bootstrap, const std::string& reference) {
  Groups pooled = Group(rows, /*by_run=*/false);
  for (size_t g = 0; g < pooled.rows.size(); ++g) {
    SummaryRow& s = pooled.rows[g];
    s.reference = reference;
    const size_t fixed = FixedReference(pooled, s, reference);
    if (fixed != pooled.rows.size())
      if (auto c =
              CompareGroups(pooled.rows[fixed], pooled.runs[fixed], s, pooled.runs[g], bootstrap)) {
        s.has_reference_delta = true;
        s.delta_vs_reference = c->delta.relative();
        s.reference_ci_low = c->delta.relative_low();
        s.reference_ci_high = c->delta.relative_high();
      }
    const size_t best = BestBaseline(pooled, s);
    if (best == pooled.rows.size() || best == g) continue;
    Compare(pooled.rows[best], pooled.runs[best], pooled.runs[g], bootstrap, &s);
  }
  return pooled.rows;
}

std::vector<SummaryRow> SummariseRuns(const std::vector<ResultRow>& rows,
                                      const BootstrapOptions& bootstrap) {
  const Groups pooled = Group(rows, /*by_run=*/false);
  Groups by_run = Group(rows, /*by_run=*/true);
  std::vector<SummaryRow> out;
  for (size_t g = 0; g < by_run.rows.size(); ++g) {
    SummaryRow& s = by_run.rows[g];
    if (!s.trained) continue;
    // The reference is summary.csv's: the best baseline over all its runs.
    const size_t best = BestBaseline(pooled, s);
    if (best != pooled.rows.size() && pooled.rows[best].method != s.method)
      Compare(pooled.rows[best], pooled.runs[best], by_run.runs[g], bootstrap, &s);
    out.push_back(s);
  }
  return out;
}

std::string ResultsCsv(const std::vector<ResultRow>& rows) {
  std::string out = CsvHeader({"city",
                               "synthetic",
                               "method",
                               "uavs",
                               "date",
                               "seed",
                               "train_seed",
                               "profit",
                               "sensing_profit",
                               "delivery_profit",
                               "energy_cost",
                               "orders_total",
                               "orders_done",
                               "orders_late",
                               "orders_unserved",
                               "sensing_total",
                               "sensing_done",
                               "sensing_expired",
                               "energy_kj",
                               "upper_bound",
                               "decision_ms_p50",
                               "decision_ms_p99",
                               "speed"});
  for (const auto& r : rows)
    out += CsvLine()
               .Add(r.city)
               .Add(r.synthetic ? "true" : "false")
               .Add(r.method)
               .Add(r.uavs)
               .Add(r.date)
               .Add(static_cast<int64_t>(r.seed))
               .Add(r.train_seed ? std::to_string(*r.train_seed) : std::string())
               .AddFixed(r.profit, 4)
               .AddFixed(r.sensing_profit, 4)
               .AddFixed(r.delivery_profit, 4)
               .AddFixed(r.energy_cost, 4)
               .Add(r.orders_total)
               .Add(r.orders_done)
               .Add(r.orders_late)
               .Add(r.orders_unserved)
               .Add(r.sensing_total)
               .Add(r.sensing_done)
               .Add(r.sensing_expired)
               .AddFixed(r.energy_kj, 3)
               .AddFixed(r.upper_bound, 4)
               .AddFixed(r.decision_ms_p50, 5)
               .AddFixed(r.decision_ms_p99, 5)
               .Add(r.speed)
               .Finish();
  return out;
}

namespace {

// Δ and its interval, or three empty fields where there is none.
void AddDelta(const SummaryRow& s, CsvLine* line) {
  if (s.has_delta)
    line->AddFixed(s.delta_vs_best_baseline, 6)
        .AddFixed(s.delta_ci_low, 6)
        .AddFixed(s.delta_ci_high, 6);
  else
    line->Add("").Add("").Add("");
}

}  // namespace

std::string SummaryCsv(const std::vector<SummaryRow>& rows) {
  std::string out = CsvHeader({"city",
                               "synthetic",
                               "method",
                               "uavs",
                               "profit_mean",
                               "profit_std",
                               "delta_vs_best_baseline",
                               "delta_ci_low",
                               "delta_ci_high",
                               "decision_ms",
                               "profit_over_ub",
                               "days",
                               "seeds",
                               "runs",
                               "train_std",
                               "profit_iqm",
                               "p_improve",
                               "p_improve_low",
                               "p_improve_high",
                               "delta_interval",
                               "train_share",
                               "speed",
                               "reference",
                               "delta_vs_reference",
                               "reference_ci_low",
                               "reference_ci_high"});
  for (const auto& s : rows) {
    CsvLine line;
    line.Add(s.city).Add(s.synthetic ? "true" : "false").Add(s.method).Add(s.uavs);
    line.AddFixed(s.profit_mean, 4).AddFixed(s.profit_std, 4);
    AddDelta(s, &line);
    line.AddFixed(s.decision_ms, 5).AddFixed(s.profit_over_ub, 6).Add(s.days).Add(s.seeds);
    line.Add(s.runs);
    line.AddFixedOrEmpty(s.train_std, 4);
    line.AddFixed(s.profit_iqm, 4);
    if (s.has_delta) {
      line.AddFixed(s.p_improve, 6).AddFixed(s.p_improve_low, 6).AddFixed(s.p_improve_high, 6);
      line.Add(s.delta_bootstrapped ? "two-level-bootstrap" : "paired-t");
      line.AddFixedOrEmpty(s.train_share, 6);
    } else {
      line.Add("").Add("").Add("").Add("").Add("");
    }
    line.Add(s.speed).Add(s.reference);
    if (s.has_reference_delta)
      line.AddFixed(s.delta_vs_reference, 6)
          .AddFixed(s.reference_ci_low, 6)
          .AddFixed(s.reference_ci_high, 6);
    else
      line.Add("").Add("").Add("");
    out += line.Finish();
  }
  return out;
}

namespace {

// What the city's intervals cover: with one training run per learned method, the episodes only.
std::string IntervalNote(const std::vector<SummaryRow>& rows, const std::string& city) {
  // Per method with several runs, the training seed's share of Δ's variance at each fleet size
  // (in the table's order): what more runs, rather than more episodes, would narrow.
  std::vector<std::string> several, single;
  std::map<std::string, std::vector<std::pair<int, std::string>>> shares;
  std::map<std::string, int> runs;
  auto listed = [&](const SummaryRow& r) {  // DECO+max is DECO's runs: named once, as DECO
    const std::string_view base = BaseLabel(r.method);
    if (base == r.method) return true;
    return std::none_of(rows.begin(), rows.end(),
                        [&](const SummaryRow& o) { return o.city == r.city && o.method == base; });
  };
  for (const auto& r : rows) {
    if (r.city != city || !r.trained || !listed(r)) continue;
    if (r.runs < 2) {
      if (std::find(single.begin(), single.end(), r.method) == single.end())
        single.push_back(r.method);
      continue;
    }
    if (!shares.count(r.method)) several.push_back(r.method);
    runs[r.method] = std::max(runs[r.method], r.runs);
    shares[r.method].emplace_back(r.uavs, r.has_delta ? TrainShareText(r.train_share) : "-");
  }
  std::string note;
  if (!several.empty()) {
    std::vector<std::string> entries;
    for (const auto& method : several) {
      auto by_fleet = shares[method];
      std::sort(by_fleet.begin(), by_fleet.end());
      std::vector<std::string> texts;
      for (const auto& [uavs, text] : by_fleet) texts.push_back(text);
      entries.push_back(method + " " + std::to_string(runs[method]) + " runs (" +
                        Join(texts, " / ") + ")");
    }
    note +=
        "  training runs (and the training seed's share of each Δ's variance, by fleet "
        "size): " +
        Join(entries, ", ") +
        "; their Δ intervals are a two-level paired bootstrap over the runs and the "
        "episodes\n";
  }
  if (!single.empty())
    note += "  one training run of " + Join(single, ", ") +
            ": their Δ intervals cover the episodes, not the training seed\n";
  return note;
}

}  // namespace

std::string RunsCsv(const std::vector<SummaryRow>& runs) {
  std::string out = CsvHeader({"city", "synthetic", "method", "uavs", "train_seed", "profit_mean",
                               "profit_std", "profit_iqm", "delta_vs_best_baseline", "delta_ci_low",
                               "delta_ci_high", "days", "seeds"});
  for (const auto& s : runs) {
    CsvLine line;
    line.Add(s.city).Add(s.synthetic ? "true" : "false").Add(s.method).Add(s.uavs);
    line.Add(s.train_seed ? std::to_string(*s.train_seed) : std::string());
    line.AddFixed(s.profit_mean, 4).AddFixed(s.profit_std, 4).AddFixed(s.profit_iqm, 4);
    AddDelta(s, &line);
    line.Add(s.days).Add(s.seeds);
    out += line.Finish();
  }
  return out;
}

std::string FormatSummaryTable(const std::vector<SummaryRow>& rows) {
  std::string out;
  std::vector<std::string> cities;
  for (const auto& r : rows)
    if (std::find(cities.begin(), cities.end(), r.city) == cities.end()) cities.push_back(r.city);
  for (const auto& city : cities) {
    std::vector<int> fleets;
    std::vector<std::string> methods;
    bool synthetic = false;
    for (const auto& r : rows) {
      if (r.city != city) continue;
      synthetic |= r.synthetic;
      if (std::find(fleets.begin(), fleets.end(), r.uavs) == fleets.end()) fleets.push_back(r.uavs);
      if (std::find(methods.begin(), methods.end(), r.method) == methods.end())
        methods.push_back(r.method);
    }
    std::sort(fleets.begin(), fleets.end());
    size_t width = 14;  // the method column fits the longest label ("Rollout (clairvoyant)")
    for (const auto& m : methods) width = std::max(width, m.size());
    out += city + (synthetic ? " (synthetic)" : "") +
           ": profit (x10^4 cents/day, mean +- std), Δ vs best baseline (paired over the same "
           "days and seeds; * = its 95 % interval excludes 0), T = decision ms\n";
    out += fmt::format("  {:<{}}", "method", width);
    for (int n : fleets) out += fmt::format(" | {:<28}", "uavs=" + std::to_string(n));
    out += "\n";
    for (const auto& m : methods) {
      out += fmt::format("  {:<{}}", m, width);
      for (int n : fleets) {
        const SummaryRow* s = nullptr;
        for (const auto& r : rows)
          if (r.city == city && r.method == m && r.uavs == n) s = &r;
        if (!s) {
          out += fmt::format(" | {:<28}", "");
        } else {
          std::string delta =
              s->has_delta ? FormatFixed(100 * s->delta_vs_best_baseline, 1) + "%" : "-";
          if (s->has_delta && s->delta_vs_best_baseline > 0) delta = "+" + delta;
          if (s->delta_significant) delta += "*";
          out += fmt::format(" | {:>5.2f} +- {:>4.2f} {:>7} {:>6.3f}", s->profit_mean / 1e4,
                             s->profit_std / 1e4, delta, s->decision_ms);
        }
      }
      out += "\n";
    }
    out += IntervalNote(rows, city);
  }
  return out;
}

}  // namespace tsrl
