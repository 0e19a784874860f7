#include "core/sim/coverage.h"

#include <algorithm>
#include <cmath>

namespace tsrl {

CoverageGrid::CoverageGrid(const CoverageConfig& c, const Bbox& bbox, double episode_minutes)
    : alpha_(c.alpha),
      bbox_(bbox),
      rows_(c.grid[0]),
      cols_(c.grid[1]),
      slots_(static_cast<int>(std::lround(episode_minutes / c.slot_min))),
      slot_min_(c.slot_min) {
  for (int n = 1; n < kTable; ++n) {
    log2_[n] = std::log2(double(n));
    nlog2n_[n] = n * log2_[n];
  }
  const double log_n1 = std::log2(double(rows_) * cols_ * slots_);
  for (const auto& b : c.levels) {
    Level lv;
    lv.r = b[0];
    lv.c = b[1];
    lv.s = b[2];
    lv.brows = rows_ / lv.r;
    lv.bcols = cols_ / lv.c;
    lv.blocks = lv.brows * lv.bcols * (slots_ / lv.s);
    // A level with a single block carries no entropy; give it weight 0 instead of log2(1) = 0.
    lv.weight = lv.blocks > 1 ? log_n1 / std::log2(double(lv.blocks)) : 0.0;
    levels_.push_back(lv);
  }
  counts_.resize(levels_.size());
  for (size_t k = 0; k < levels_.size(); ++k) counts_[k].assign(levels_[k].blocks, 0);
  s_.assign(levels_.size(), 0.0);
}

int CoverageGrid::Cell(LngLat p, double minutes) const {
  int row = static_cast<int>(
      std::floor((p.lat - bbox_.lat_min) / (bbox_.lat_max - bbox_.lat_min) * rows_));
  int col = static_cast<int>(
      std::floor((p.lng - bbox_.lng_min) / (bbox_.lng_max - bbox_.lng_min) * cols_));
  int slot = static_cast<int>(std::floor(minutes / slot_min_));
  row = std::clamp(row, 0, rows_ - 1);
  col = std::clamp(col, 0, cols_ - 1);
  slot = std::clamp(slot, 0, slots_ - 1);
  return (slot * rows_ + row) * cols_ + col;
}

int CoverageGrid::BlockOf(int level, int cell) const {
  const Level& lv = levels_[level];
  int col = cell % cols_;
  int row = (cell / cols_) % rows_;
  int slot = cell / (cols_ * rows_);
  return ((slot / lv.s) * lv.brows + row / lv.r) * lv.bcols + col / lv.c;
}

void CoverageGrid::Clear() {
  for (auto& c : counts_) std::fill(c.begin(), c.end(), 0);
  std::fill(s_.begin(), s_.end(), 0.0);
  q_ = 0;
}

void CoverageGrid::Add(int cell) {
  for (int k = 0; k < num_levels(); ++k) {
    int& n = counts_[k][BlockOf(k, cell)];
    s_[k] += NLog2N(n + 1) - NLog2N(n);
    ++n;
  }
  ++q_;
}

double CoverageGrid::PhiOf(int q, const double* s) const {
  if (q == 0) return 0.0;
  double e = 0;
  const double log_q = Log2(q);
  for (int k = 0; k < num_levels(); ++k) e += levels_[k].weight * (log_q - s[k] / q);
  e /= num_levels();
  return alpha_ * e + (1 - alpha_) * Log2(q + 1);
}

double CoverageGrid::Gain(int cell) const {
  double s_next[16];
  std::vector<double> heap;
  double* s = s_next;
  if (num_levels() > 16) {
    heap.resize(num_levels());
    s = heap.data();
  }
  for (int k = 0; k < num_levels(); ++k) {
    int n = counts_[k][BlockOf(k, cell)];
    s[k] = s_[k] + NLog2N(n + 1) - NLog2N(n);
  }
  return PhiOf(q_ + 1, s) - Phi();
}

double CoverageGrid::LevelEntropy(int level) const {
  return q_ == 0 ? 0.0 : Log2(q_) - s_[level] / q_;
}

double CoverageGrid::PhiMax(int q) const {
  if (q <= 0) return 0.0;
  double e = 0;
  for (const auto& lv : levels_) e += lv.weight * std::log2(double(std::min(q, lv.blocks)));
  e /= num_levels();
  return alpha_ * e + (1 - alpha_) * std::log2(1.0 + q);
}

double CoverageGrid::PhiOfCells(const std::vector<int>& cells) const {
  const int q = static_cast<int>(cells.size());
  if (q == 0) return 0.0;
  double e = 0;
  for (int k = 0; k < num_levels(); ++k) {
    std::vector<int> n(levels_[k].blocks, 0);
    for (int cell : cells) ++n[BlockOf(k, cell)];
    double ek = 0;
    for (int count : n)
      if (count > 0) ek -= double(count) / q * std::log2(double(count) / q);
    e += levels_[k].weight * ek;
  }
  e /= num_levels();
  return alpha_ * e + (1 - alpha_) * std::log2(1.0 + q);
}

void CoverageGrid::SaveState(ByteWriter* out) const {
  out->Put<int32_t>(q_);
  out->PutVector(s_);
  for (const auto& level : counts_) out->PutVector(level);
}

void CoverageGrid::LoadState(ByteReader* in) {
  q_ = in->Get<int32_t>();
  std::vector<double> s = in->GetVector<double>();
  if (s.size() != s_.size()) in->Fail();
  s_ = std::move(s);
  for (auto& level : counts_) {
    std::vector<int> counts = in->GetVector<int>();
    if (counts.size() != level.size()) in->Fail();
    level = std::move(counts);
  }
}

}  // namespace tsrl
