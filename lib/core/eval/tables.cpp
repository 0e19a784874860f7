#include "core/eval/tables.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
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

std::vector<SummaryRow> Summarise(const std::vector<ResultRow>& rows) {
  std::vector<SummaryRow> out;
  std::map<std::tuple<std::string, std::string, int>, size_t> index;
  std::vector<std::vector<const ResultRow*>> groups;
  for (const auto& r : rows) {
    auto key = std::make_tuple(r.city, r.method, r.uavs);
    auto it = index.find(key);
    if (it == index.end()) {
      it = index.emplace(key, out.size()).first;
      SummaryRow s;
      s.city = r.city;
      s.synthetic = r.synthetic;
      s.method = r.method;
      s.baseline = r.baseline;
      s.uavs = r.uavs;
      out.push_back(s);
      groups.emplace_back();
    }
    groups[it->second].push_back(&r);
  }
  for (size_t g = 0; g < out.size(); ++g) {
    SummaryRow& s = out[g];
    double sum = 0, ratio = 0;
    std::vector<double> decisions;
    std::set<std::string> days;
    std::set<uint64_t> seeds;
    for (const ResultRow* r : groups[g]) {
      sum += r->profit;
      ratio += r->upper_bound > 0 ? r->profit / r->upper_bound : 0;
      decisions.insert(decisions.end(), r->decision_ms.begin(), r->decision_ms.end());
      days.insert(r->date);
      seeds.insert(r->seed);
    }
    const double n = double(groups[g].size());
    s.profit_mean = sum / n;
    double var = 0;
    for (const ResultRow* r : groups[g])
      var += (r->profit - s.profit_mean) * (r->profit - s.profit_mean);
    s.profit_std = std::sqrt(var / n);
    s.profit_over_ub = ratio / n;
    s.decision_ms = Percentile(decisions, 50);
    s.days = static_cast<int>(days.size());
    s.seeds = static_cast<int>(seeds.size());
  }
  // Δ against the best baseline of the same city and fleet size, paired episode by episode.
  for (size_t g = 0; g < out.size(); ++g) {
    SummaryRow& s = out[g];
    size_t best = out.size();
    for (size_t o = 0; o < out.size(); ++o)
      if (out[o].baseline && out[o].city == s.city && out[o].uavs == s.uavs &&
          (best == out.size() || out[o].profit_mean > out[best].profit_mean))
        best = o;
    if (best == out.size() || best == g) continue;
    std::map<std::pair<std::string, uint64_t>, double> reference;
    for (const ResultRow* r : groups[best]) reference[{r->date, r->seed}] = r->profit;
    std::vector<double> a, b;
    for (const ResultRow* r : groups[g]) {
      auto it = reference.find({r->date, r->seed});
      if (it == reference.end()) continue;
      a.push_back(it->second);
      b.push_back(r->profit);
    }
    PairedDelta d = ComparePaired(a, b);
    if (d.n == 0 || d.mean_a == 0) continue;
    s.has_delta = true;
    s.delta_vs_best_baseline = d.relative();
    s.delta_ci_low = d.relative_low();
    s.delta_ci_high = d.relative_high();
    s.delta_significant = d.significant();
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
                               "decision_ms_p99"});
  for (const auto& r : rows)
    out += CsvLine()
               .Add(r.city)
               .Add(r.synthetic ? "true" : "false")
               .Add(r.method)
               .Add(r.uavs)
               .Add(r.date)
               .Add(static_cast<int64_t>(r.seed))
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
               .Finish();
  return out;
}

std::string SummaryCsv(const std::vector<SummaryRow>& rows) {
  std::string out = CsvHeader({"city", "synthetic", "method", "uavs", "profit_mean", "profit_std",
                               "delta_vs_best_baseline", "delta_ci_low", "delta_ci_high",
                               "decision_ms", "profit_over_ub", "days", "seeds"});
  for (const auto& s : rows) {
    CsvLine line;
    line.Add(s.city).Add(s.synthetic ? "true" : "false").Add(s.method).Add(s.uavs);
    line.AddFixed(s.profit_mean, 4).AddFixed(s.profit_std, 4);
    if (s.has_delta)
      line.AddFixed(s.delta_vs_best_baseline, 6)
          .AddFixed(s.delta_ci_low, 6)
          .AddFixed(s.delta_ci_high, 6);
    else
      line.Add("").Add("").Add("");
    line.AddFixed(s.decision_ms, 5).AddFixed(s.profit_over_ub, 6).Add(s.days).Add(s.seeds);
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
    out += city + (synthetic ? " (synthetic)" : "") +
           ": profit (x10^4 cents/day, mean +- std), Δ vs best baseline (paired over the same "
           "days and seeds; * = its 95 % interval excludes 0), T = decision ms\n";
    out += fmt::format("  {:<14}", "method");
    for (int n : fleets) out += fmt::format(" | {:<28}", "uavs=" + std::to_string(n));
    out += "\n";
    for (const auto& m : methods) {
      out += fmt::format("  {:<14}", m);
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
  }
  return out;
}

}  // namespace tsrl
