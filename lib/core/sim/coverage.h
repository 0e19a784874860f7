#pragma once
// Hierarchical-entropy coverage phi (Ji et al. 2016, as implemented in SMORE; docs/model.md §10).
//
// The space-time cube is a rows x cols grid over the bbox (uniform in degrees) times slots over
// the episode. Level k groups cells into blocks of (r_k, c_k, s_k). With Q samples and n_{k,b} in
// block b:  E_k = log2 Q - S_k / Q  where S_k = sum_b n log2 n,  w_k = log2 N_1 / log2 N_k,
// E = mean_k w_k E_k,  phi = alpha E + (1 - alpha) log2(1 + Q).
// Keeping S_k and Q makes the marginal gain of one more sample O(levels).

#include <array>
#include <cmath>
#include <vector>

#include "core/config/config.h"
#include "core/util/byte_stream.h"

namespace tsrl {

class CoverageGrid {
 public:
  CoverageGrid(const CoverageConfig& config, const Bbox& bbox, double episode_minutes);

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  int slots() const { return slots_; }
  // Finest cell of a location and time (minutes after episode start), clamped to the cube.
  int Cell(LngLat p, double minutes_from_start) const;
  int num_levels() const { return static_cast<int>(levels_.size()); }
  int BlocksAt(int level) const { return levels_[level].blocks; }
  double LevelWeight(int level) const { return levels_[level].weight; }

  // Counts of completed samples.
  void Clear();
  void Add(int cell);
  int count() const { return q_; }
  double Phi() const { return PhiOf(q_, s_.data()); }
  // phi(Z + {cell}) - phi(Z), without changing the state.
  double Gain(int cell) const;
  // Entropy E of level `level` alone.
  double LevelEntropy(int level) const;

  // phi_max for q samples: E_k <= log2 min(q, N_k) (the upper bound, docs/model.md §10.4).
  double PhiMax(int q) const;

  // phi of an arbitrary sample set, by recomputation (for tests and trace checks).
  double PhiOfCells(const std::vector<int>& cells) const;

  // The sample counts, for checkpoints of a running episode.
  void SaveState(ByteWriter* out) const;
  void LoadState(ByteReader* in);

 private:
  struct Level {
    int r, c, s;       // block sizes
    int brows, bcols;  // blocks per dimension
    int blocks;        // N_k
    double weight;     // log2 N_1 / log2 N_k
  };
  int BlockOf(int level, int cell) const;
  double PhiOf(int q, const double* s) const;
  // n log2 n and log2 n, tabulated for the small counts of one episode.
  double NLog2N(int n) const { return n < kTable ? nlog2n_[n] : n * std::log2(double(n)); }
  double Log2(int n) const { return n < kTable ? log2_[n] : std::log2(double(n)); }
  static constexpr int kTable = 256;
  std::array<double, kTable> nlog2n_{}, log2_{};

  double alpha_;
  Bbox bbox_;
  int rows_, cols_, slots_;
  double slot_min_;
  std::vector<Level> levels_;
  std::vector<std::vector<int>> counts_;  // per level, per block
  std::vector<double> s_;                 // per level, sum n log2 n
  int q_ = 0;
};

}  // namespace tsrl
