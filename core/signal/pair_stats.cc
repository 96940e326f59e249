// The paper's Table 1 statistics for a marker pair (docs/method.md §1.5 items 3, 4).

#include <algorithm>
#include <cmath>
#include <vector>

#include "mocapnoise/signal.h"

namespace mocapnoise {

PairStats ComputePairStats(const MarkerTrack& a, const MarkerTrack& b) {
  PairStats s;
  s.marker_a = a.label;
  s.marker_b = b.label;
  const size_t n = a.x.size();
  // Axis of largest mean separation: the paper's Table 1 is one-dimensional along the bar.
  const std::vector<double>* ax[3] = {&a.x, &a.y, &a.z};
  const std::vector<double>* bx[3] = {&b.x, &b.y, &b.z};
  long double sep[3] = {0, 0, 0};
  int64_t both = 0;
  for (size_t f = 0; f < n; ++f) {
    if (!a.valid(f) || !b.valid(f)) continue;
    ++both;
    for (int k = 0; k < 3; ++k) sep[k] += (*ax[k])[f] - (*bx[k])[f];
  }
  s.samples = both;
  if (both < 2) return s;
  int axis = 0;
  for (int k = 1; k < 3; ++k) {
    if (std::abs(double(sep[k])) > std::abs(double(sep[axis]))) axis = k;
  }
  s.axis = char('x' + axis);
  // Two-pass moments over frames where both are valid.
  long double m1 = 0, m2 = 0, mL = 0;
  std::vector<double> len;
  len.reserve(size_t(both));
  for (size_t f = 0; f < n; ++f) {
    if (!a.valid(f) || !b.valid(f)) continue;
    m1 += (*ax[axis])[f];
    m2 += (*bx[axis])[f];
    double dx = a.x[f] - b.x[f], dy = a.y[f] - b.y[f], dz = a.z[f] - b.z[f];
    len.push_back(std::sqrt(dx * dx + dy * dy + dz * dz));
    mL += len.back();
  }
  m1 /= both;
  m2 /= both;
  mL /= both;
  long double v1 = 0, v2 = 0, c12 = 0, vL = 0;
  size_t i = 0;
  for (size_t f = 0; f < n; ++f) {
    if (!a.valid(f) || !b.valid(f)) continue;
    long double d1 = (*ax[axis])[f] - m1, d2 = (*bx[axis])[f] - m2, dl = len[i++] - mL;
    v1 += d1 * d1;
    v2 += d2 * d2;
    c12 += d1 * d2;
    vL += dl * dl;
  }
  const double dof = double(both - 1);
  s.mu1 = double(m1);
  s.mu2 = double(m2);
  s.sigma1 = std::sqrt(double(v1) / dof);
  s.sigma2 = std::sqrt(double(v2) / dof);
  s.cov12 = double(c12) / dof;
  s.rho12 = s.sigma1 > 0 && s.sigma2 > 0 ? s.cov12 / (s.sigma1 * s.sigma2) : 0.0;
  s.mu_L = double(mL);
  s.sigma_L = std::sqrt(double(vL) / dof);
  s.mu_e = std::abs(s.mu1 - s.mu2);
  s.sigma_A1 = s.sigma1 * std::sqrt(2.0);
  s.sigma_A2 = s.sigma2 * std::sqrt(2.0);
  s.sigma_B = std::sqrt(s.sigma1 * s.sigma1 + s.sigma2 * s.sigma2);  // corrected (§1.5 item 4)
  s.sigma_C = std::sqrt(std::max(0.0, s.sigma1 * s.sigma1 + s.sigma2 * s.sigma2 - 2 * s.cov12));
  return s;
}

}  // namespace mocapnoise
