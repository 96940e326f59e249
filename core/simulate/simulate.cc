// Generators of docs/method.md §5 ("Synthetic data with known truth").

#include "mocapnoise/simulate.h"

#include <cmath>
#include <complex>
#include <unsupported/Eigen/FFT>

#include "mocapnoise/error.h"

namespace mocapnoise {
namespace {

constexpr double kPi = 3.14159265358979323846;

uint64_t Mix(uint64_t seed, uint64_t stream) {
  Rng r(seed ^ (0x9E3779B97F4A7C15ull * (stream + 1)));
  return r.Next();
}

// Kasdin-Walter: y = g * w with g_0 = 1, g_k = g_{k-1} (k - 1 - alpha/2) / k and w white of
// variance q_d; linear convolution by FFT (zero-padded to a power of two >= 2n).
void AddPowerLaw(std::vector<double>& y, double alpha, double q_d, uint64_t seed) {
  const int64_t n = int64_t(y.size());
  size_t len = 1;
  while (len < size_t(2 * n)) len <<= 1;
  std::vector<double> g(len, 0.0), w(len, 0.0);
  g[0] = 1;
  for (int64_t k = 1; k < n; ++k)
    g[size_t(k)] = g[size_t(k - 1)] * (double(k) - 1 - alpha / 2) / double(k);
  Rng rng(seed);
  const double sd = std::sqrt(q_d);
  for (int64_t k = 0; k < n; ++k) w[size_t(k)] = sd * rng.Normal();
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> G, W;
  fft.fwd(G, g);
  fft.fwd(W, w);
  for (size_t i = 0; i < G.size(); ++i) W[i] *= G[i];
  std::vector<double> out;
  fft.inv(out, W);
  for (int64_t k = 0; k < n; ++k) y[size_t(k)] += out[size_t(k)];
}

}  // namespace

uint64_t Rng::Next() {
  uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Rng::Uniform() { return double(Next() >> 11) * 0x1.0p-53; }

double Rng::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  // Box-Muller on (0, 1] x [0, 1).
  const double u1 = 1.0 - Uniform(), u2 = Uniform();
  const double r = std::sqrt(-2 * std::log(u1));
  spare_ = r * std::sin(2 * kPi * u2);
  has_spare_ = true;
  return r * std::cos(2 * kPi * u2);
}

std::vector<double> SimulateSeries(const NoiseModel& model, int64_t n, double tau0, uint64_t seed) {
  std::string error;
  if (!model.IsValid(&error)) throw SpecError("simulate: " + error);
  if (n < 1) throw SpecError("simulate: need at least one sample");
  if (!(tau0 > 0) || !std::isfinite(tau0)) throw SpecError("simulate: tau0 must be positive");
  std::vector<double> y(static_cast<size_t>(n), 0.0);
  if (model.h_0 > 0) {  // white: sigma^2 = h0 / (2 tau0)
    Rng r(Mix(seed, 0));
    const double sd = std::sqrt(model.h_0 / (2 * tau0));
    for (double& v : y) v += sd * r.Normal();
  }
  if (model.h_m2 > 0) {  // random walk: steps of variance q = 2 pi^2 h tau0
    Rng r(Mix(seed, 1));
    const double sd = std::sqrt(2 * kPi * kPi * model.h_m2 * tau0);
    double acc = 0;
    for (double& v : y) v += (acc += sd * r.Normal());
  }
  // Q_d = h_alpha / (2 (2 pi)^alpha tau0^(alpha+1)) (docs/method.md §5).
  if (model.h_m1 > 0) AddPowerLaw(y, -1, kPi * model.h_m1, Mix(seed, 2));
  if (model.h_1 > 0) AddPowerLaw(y, +1, model.h_1 / (4 * kPi * tau0 * tau0), Mix(seed, 3));
  if (model.h_2 > 0) {  // white PM: y_k = w_k - w_{k-1}, var w = h2 / (8 pi^2 tau0^3)
    Rng r(Mix(seed, 4));
    const double sd = std::sqrt(model.h_2 / (8 * kPi * kPi * tau0 * tau0 * tau0));
    double prev = sd * r.Normal();
    for (double& v : y) {
      const double w = sd * r.Normal();
      v += w - prev;
      prev = w;
    }
  }
  for (size_t k = 0; k < model.gauss_markov.size(); ++k) {
    const GaussMarkovTerm& gm = model.gauss_markov[k];
    if (gm.qc == 0) continue;
    Rng r(Mix(seed, 10 + k));
    const double phi = std::exp(-tau0 / gm.tc_s);
    const double sigma = std::sqrt(gm.qc * gm.qc * gm.tc_s / 2);
    const double innov =
        sigma * std::sqrt(-std::expm1(-2 * tau0 / gm.tc_s));  // sigma sqrt(1-phi^2)
    double g = sigma * r.Normal();                            // stationary start
    for (double& v : y) {
      v += g;
      g = phi * g + innov * r.Normal();
    }
  }
  for (size_t k = 0; k < model.sinusoids.size(); ++k) {
    const SinusoidTerm& s = model.sinusoids[k];
    Rng r(Mix(seed, 100 + k));
    const double phase = 2 * kPi * r.Uniform();
    for (int64_t i = 0; i < n; ++i) {
      y[size_t(i)] += s.amplitude * std::sin(2 * kPi * s.f0_hz * double(i) * tau0 + phase);
    }
  }
  if (model.drift > 0) {
    for (int64_t i = 0; i < n; ++i) y[size_t(i)] += model.drift * double(i) * tau0;
  }
  return y;
}

bool SimulationOptions::IsValid(std::string* error) const {
  auto bad = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) return bad("rate must be a positive number of Hz");
  if (!(duration_s > 0) || !std::isfinite(duration_s)) return bad("duration must be positive");
  const double samples = duration_s * rate_hz;
  if (samples < 3) return bad("duration x rate gives fewer than 3 samples");
  if (samples > double(int64_t{1} << 31)) return bad("more than 2^31 samples per axis");
  if (markers < 1 || markers > 1000) return bad("markers must be 1..1000");
  return true;
}

Recording SimulateRecording(const NoiseModel& model, const SimulationOptions& opt) {
  std::string error;
  if (!opt.IsValid(&error)) throw SpecError("simulate: " + error);
  const int64_t n = int64_t(std::llround(opt.duration_s * opt.rate_hz));
  const double tau0 = 1.0 / opt.rate_hz;
  Recording rec;
  rec.path = "simulated";
  rec.format = RecordingFormat::kSimulated;
  rec.rate_hz = opt.rate_hz;
  rec.frames = size_t(n);
  rec.unit = "mm";
  for (int p = 0; p < opt.markers; ++p) {
    MarkerTrack m;
    m.label = "M" + std::to_string(p + 1);
    const double base[3] = {166.5863 - opt.spacing_mm * p, 320.0, 14.0};
    std::vector<double>* axes[3] = {&m.x, &m.y, &m.z};
    for (int a = 0; a < 3; ++a) {
      *axes[a] =
          SimulateSeries(model, n, tau0, Mix(opt.seed, 1000 + 3 * uint64_t(p) + uint64_t(a)));
      for (double& v : *axes[a]) v += base[a];
    }
    m.flags.assign(size_t(n), kSampleValid);
    rec.markers.push_back(std::move(m));
  }
  return rec;
}

}  // namespace mocapnoise
