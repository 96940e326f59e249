// Lawson-Hanson active-set NNLS (Solving Least Squares Problems, 1974, ch. 23). Eigen 3.4 has
// none (docs/method.md §4.1). Columns are scaled to unit norm first: the model's columns span ~12
// decades.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>

#include "mocapnoise/error.h"
#include "mocapnoise/fit.h"

namespace mocapnoise {

namespace {
// Most columns Nnls takes (docs/method.md §4.1): the fit has at most 12 (five power laws,
// drift, four Gauss-Markov terms, two sinusoids), and the fixed-size buffers below leave
// room for twice that without a heap allocation.
constexpr int kMaxColumns = 24;
// Small dense matrices without heap allocation.
using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxColumns, kMaxColumns>;
using SmallVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxColumns, 1>;
// A column enters the passive set only when its gradient h - G x exceeds this times the
// largest |h| (at least 1): a smaller gradient is taken for round-off of the unit-norm Gram
// products (about 1e-16 relative each), with a wide margin.
constexpr double kGradientTolerance = 1e-12;
// Outer (columns added) and inner (step-back) iterations, each at most 3 p + 10: Lawson and
// Hanson's iteration limit of 3 p, plus a few for the smallest problems.
constexpr int kIterationsPerColumn = 3;
constexpr int kExtraIterations = 10;
// A passive coefficient at most this times the largest |x| (at least 1) after a step back is
// zero to round-off (a few ulps of the largest): it leaves the passive set.
constexpr double kDropTolerance = 1e-15;
}  // namespace

// The active-set iterations of Lawson-Hanson run on the Gram matrix A^T A of the unit-norm
// columns (Bro & De Jong's "fast NNLS" arrangement of the same algorithm): each passive-set
// solve is a k x k LDLT instead of an n x k QR.
std::vector<double> Nnls(const std::vector<double>& a_colmajor, int n, int p,
                         const std::vector<double>& b_in, const std::vector<double>* warm) {
  if (n <= 0 || p <= 0 || p > kMaxColumns || a_colmajor.size() != size_t(n) * size_t(p) ||
      b_in.size() != size_t(n)) {
    throw SpecError("Nnls: dimensions do not match (at most " + std::to_string(kMaxColumns) +
                    " columns)");
  }
  Eigen::Map<const Eigen::MatrixXd> A0(a_colmajor.data(), n, p);
  Eigen::Map<const Eigen::VectorXd> b(b_in.data(), n);
  SmallVec scale(p);
  for (int j = 0; j < p; ++j) {
    double s = A0.col(j).norm();
    scale(j) = s > 0 && std::isfinite(s) ? 1.0 / s : 0.0;
  }
  Small G(p, p);
  SmallVec h(p);
  for (int j = 0; j < p; ++j) {
    h(j) = scale(j) * A0.col(j).dot(b);
    for (int k = 0; k <= j; ++k) G(j, k) = G(k, j) = scale(j) * scale(k) * A0.col(j).dot(A0.col(k));
  }
  const double tol = kGradientTolerance * std::max(1.0, h.cwiseAbs().maxCoeff());
  SmallVec x = SmallVec::Zero(p);
  bool passive[kMaxColumns] = {};
  auto solve_passive = [&](SmallVec& z) {
    int idx[kMaxColumns], k = 0;
    for (int j = 0; j < p; ++j) {
      if (passive[j]) idx[k++] = j;
    }
    Small Gp(k, k);
    SmallVec hp(k);
    for (int r = 0; r < k; ++r) {
      hp(r) = h(idx[r]);
      for (int c = 0; c < k; ++c) Gp(r, c) = G(idx[r], idx[c]);
    }
    SmallVec zp = Gp.ldlt().solve(hp);
    z = SmallVec::Zero(p);
    for (int r = 0; r < k; ++r) z(idx[r]) = zp(r);
  };
  if (warm && warm->size() == size_t(p)) {
    // Warm start from a previous solution's active set (IRLS passes barely change it); kept
    // only if it is feasible, otherwise the cold start below runs as usual.
    for (int j = 0; j < p; ++j) passive[j] = (*warm)[size_t(j)] > 0 && scale(j) > 0;
    SmallVec z;
    solve_passive(z);
    bool feasible = true;
    for (int j = 0; j < p; ++j) {
      if (passive[j] && !(z(j) > 0)) feasible = false;
    }
    if (feasible) {
      x = z;
    } else {
      for (int j = 0; j < p; ++j) passive[j] = false;
    }
  }
  for (int outer = 0; outer < kIterationsPerColumn * p + kExtraIterations; ++outer) {
    SmallVec w = h - G * x;
    int best = -1;
    double best_w = tol;
    for (int j = 0; j < p; ++j) {
      if (!passive[j] && scale(j) > 0 && w(j) > best_w) {
        best_w = w(j);
        best = j;
      }
    }
    if (best < 0) break;
    passive[best] = true;
    for (int inner = 0; inner < kIterationsPerColumn * p + kExtraIterations; ++inner) {
      SmallVec z;
      solve_passive(z);
      bool all_positive = true;
      for (int j = 0; j < p; ++j) {
        if (passive[j] && !(z(j) > 0)) all_positive = false;
      }
      if (all_positive) {
        x = z;
        break;
      }
      double alpha = 1.0;
      for (int j = 0; j < p; ++j) {
        if (passive[j] && !(z(j) > 0)) alpha = std::min(alpha, x(j) / (x(j) - z(j)));
      }
      if (!std::isfinite(alpha)) alpha = 0;
      x += alpha * (z - x);
      const double big = std::max(1.0, x.cwiseAbs().maxCoeff());
      for (int j = 0; j < p; ++j) {
        if (passive[j] && x(j) <= kDropTolerance * big) {
          passive[j] = false;
          x(j) = 0;
        }
      }
    }
  }
  std::vector<double> out(static_cast<size_t>(p));
  for (int j = 0; j < p; ++j) out[size_t(j)] = std::max(0.0, x(j)) * scale(j);
  return out;
}

}  // namespace mocapnoise
