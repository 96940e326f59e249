// Noise-model fit: objectives (METHOD §3), variable projection with NNLS (§4.1-§4.3), the
// paper's SA + ACO_R (§4.4), Levenberg-Marquardt OLS, model order by BIC with the sanity rules
// (§4.5), and a parametric bootstrap for 95 % intervals.

#include "mocapnoise/fit.h"

#include <nlopt.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>

#include "mocapnoise/analysis.h"
#include "mocapnoise/simulate.h"

namespace mocapnoise {

std::string_view FitMethodName(FitMethod m) {
  switch (m) {
    case FitMethod::kVarpro:
      return "varpro";
    case FitMethod::kSaAco:
      return "sa-aco";
    case FitMethod::kLm:
      return "lm";
  }
  return "?";
}

std::string_view FitWeightsName(FitWeights w) {
  switch (w) {
    case FitWeights::kEdf:
      return "edf";
    case FitWeights::kPaper:
      return "paper";
    case FitWeights::kOls:
      return "ols";
  }
  return "?";
}

FitData FitDataFromCurve(const std::vector<DeviationPoint>& curve, double tau0_s, int64_t samples) {
  FitData fd;
  fd.tau0_s = tau0_s;
  fd.samples = samples;
  for (const DeviationPoint& p : curve) {
    if (!(p.dev > 0) || !(p.edf > 0) || !std::isfinite(p.edf)) continue;
    const double rw = EdfFor(Estimator::kOadev, -2, p.m, samples);
    fd.tau_s.push_back(p.tau_s);
    fd.avar.push_back(p.dev * p.dev);
    fd.edf.push_back(rw > 0 ? std::min(p.edf, rw) : p.edf);
  }
  return fd;
}

bool FitOptions::IsValid(std::string* error) const {
  auto bad = [&](const std::string& e) {
    if (error) *error = e;
    return false;
  };
  if (gm && (*gm < 0 || *gm > 4)) return bad("--gm must be 0..4 (at most four Gauss-Markov terms)");
  if (sin && (*sin < 0 || *sin > 2)) return bad("--sin must be 0..2");
  if (max_gm < 0 || max_gm > 4) return bad("max_gm must be 0..4");
  if (max_sin < 0 || max_sin > 2) return bad("max_sin must be 0..2");
  if (bootstrap < 0 || bootstrap > 100000) return bad("--bootstrap must be 0..100000");
  if (!(min_share >= 0 && min_share < 1)) return bad("min_share must be in [0, 1)");
  if (!(min_share_psd_line >= 0 && min_share_psd_line < 1))
    return bad("min_share_psd_line must be in [0, 1)");
  if (max_evaluations < 10) return bad("max_evaluations must be >= 10");
  for (double f : f0_seeds_hz) {
    if (!(f > 0) || !std::isfinite(f)) return bad("sinusoid frequency seeds must be positive");
  }
  return true;
}

namespace {

constexpr int kPowerLaws = 5;              // RW, flicker, white, blue, violet
constexpr double kExtraTermLevel = 0.999;  // likelihood-ratio check for each extra GM term
const char* const kPowerNames[kPowerLaws] = {"h_m2", "h_m1", "h_0", "h_1", "h_2"};

struct Structure {
  int gm = 0, sin = 0;
};

// Nonlinear parameters of one structure.
struct Theta {
  std::vector<double> tc_s, f0_hz;
};

struct Evaluation {
  double objective = std::numeric_limits<double>::infinity();
  double deviance = std::numeric_limits<double>::infinity();
  std::vector<double> c;  // amplitudes: power laws, [drift], GM q^2, sin A^2
  std::vector<double> model;
};

class Problem {
 public:
  Problem(const FitData& d, const FitOptions& o) : d_(d), o_(o) {
    grid_.tau0_s = d.tau0_s;
    grid_.form = o.form;
    n_ = int(d.tau_s.size());
    tc_lo_ = std::max(2 * d.tau0_s, d.tau_s.front() / 2);
    tc_hi_ = d.tau_s.back() / 2;
    f_lo_ = d.samples > 0 ? 2.0 / (double(d.samples) * d.tau0_s) : 1e-6;
    f_hi_ = 0.5 / d.tau0_s;
    for (int j = 0; j < kPowerLaws + (o.drift ? 1 : 0); ++j) {
      std::vector<double> col(static_cast<size_t>(n_));
      for (int i = 0; i < n_; ++i) col[size_t(i)] = PowerColumn(j, d.tau_s[size_t(i)]);
      fixed_.push_back(std::move(col));
    }
  }

  int n() const { return n_; }
  int fixed_columns() const { return int(fixed_.size()); }
  double tc_lo() const { return tc_lo_; }
  double tc_hi() const { return tc_hi_; }
  double f_lo() const { return f_lo_; }
  double f_hi() const { return f_hi_; }
  const ModelGrid& grid() const { return grid_; }
  int64_t evaluations() const { return evaluations_; }
  const std::vector<double>& s() const { return s_ ? *s_ : d_.avar; }
  void set_target(const std::vector<double>* s) { s_ = s; }
  // Columns left out (power laws dropped by the share rule).
  std::vector<bool>& excluded() { return excluded_; }

  double PowerColumn(int j, double tau) const {
    switch (j) {
      case 0:
        return RandomWalkAvar(tau, grid_);
      case 1:
        return FlickerAvar(tau, grid_);
      case 2:
        return WhiteAvar(tau, grid_);
      case 3:
        return BlueAvar(tau, grid_);
      case 4:
        return VioletAvar(tau, grid_);
      default:
        return DriftAvar(tau, grid_);
    }
  }

  double Deviance(const std::vector<double>& model) const {
    const std::vector<double>& s = this->s();
    double dev = 0;
    for (int i = 0; i < n_; ++i) {
      const double m = model[size_t(i)];
      if (!(m > 0)) return std::numeric_limits<double>::infinity();
      const double r = s[size_t(i)] / m;
      dev += d_.edf[size_t(i)] * (r - std::log(r) - 1);
    }
    return dev;
  }

  double Objective(const std::vector<double>& model) const {
    const std::vector<double>& s = this->s();
    switch (o_.weights) {
      case FitWeights::kEdf:
        return Deviance(model);
      case FitWeights::kPaper: {
        double sum = 0;
        for (int i = 0; i < n_; ++i) sum += std::pow(1 - model[size_t(i)] / s[size_t(i)], 2);
        return sum;
      }
      case FitWeights::kOls: {
        double sum = 0, norm = 0;
        for (int i = 0; i < n_; ++i) {
          sum += std::pow(s[size_t(i)] - model[size_t(i)], 2);
          norm += s[size_t(i)] * s[size_t(i)];
        }
        return sum / norm;
      }
    }
    return 0;
  }

  // Amplitudes by NNLS for fixed nonlinear parameters; IRLS for the Gamma deviance.
  // `max_passes` IRLS passes at most (the grid ranks with 2); stops early once the model
  // moves by less than 1e-6 relative, i.e. at the maximum-likelihood fixed point.
  Evaluation Evaluate(const Theta& th, int max_passes = 4) {
    ++evaluations_;
    const auto& cols = Columns(th);
    const int p = int(cols.size());
    const std::vector<double>& s = this->s();
    std::vector<double> w(static_cast<size_t>(n_));
    std::vector<double> model(s);  // IRLS starts from the measured values
    Evaluation ev;
    const int passes = o_.weights == FitWeights::kEdf ? max_passes : 1;
    std::vector<double> a(static_cast<size_t>(n_) * static_cast<size_t>(p)),
        b(static_cast<size_t>(n_));
    std::vector<double> c;
    for (int pass = 0; pass < passes; ++pass) {
      for (int i = 0; i < n_; ++i) {
        switch (o_.weights) {
          case FitWeights::kEdf:
            w[size_t(i)] = std::sqrt(d_.edf[size_t(i)] / 2) / std::max(model[size_t(i)], 1e-300);
            break;
          case FitWeights::kPaper:
            w[size_t(i)] = 1 / s[size_t(i)];
            break;
          case FitWeights::kOls:
            w[size_t(i)] = 1;
            break;
        }
        b[size_t(i)] = w[size_t(i)] * s[size_t(i)];
      }
      for (int j = 0; j < p; ++j) {
        const bool off = j < int(excluded_.size()) && excluded_[size_t(j)];
        for (int i = 0; i < n_; ++i) {
          a[size_t(j) * size_t(n_) + size_t(i)] =
              off ? 0.0 : w[size_t(i)] * cols[size_t(j)][size_t(i)];
        }
      }
      c = Nnls(a, n_, p, b, pass > 0 ? &c : nullptr);
      double change = 0;
      for (int i = 0; i < n_; ++i) {
        double m = 0;
        for (int j = 0; j < p; ++j) m += c[size_t(j)] * cols[size_t(j)][size_t(i)];
        if (model[size_t(i)] > 0) change = std::max(change, std::abs(m / model[size_t(i)] - 1));
        model[size_t(i)] = m;
      }
      if (pass > 0 && change < 1e-6) break;
    }
    ev.c = std::move(c);
    ev.model = model;
    ev.deviance = Deviance(model);
    ev.objective = Objective(model);
    if (!std::isfinite(ev.objective)) ev.objective = std::numeric_limits<double>::infinity();
    return ev;
  }

  // The model's columns for these nonlinear parameters, in a reused buffer (the fixed
  // power-law columns are copied once per column count); valid until the next call.
  const std::vector<std::vector<double>>& Columns(const Theta& th) {
    const size_t p = fixed_.size() + th.tc_s.size() + th.f0_hz.size();
    if (cache_.size() != p) {
      cache_ = fixed_;
      cache_.resize(p, std::vector<double>(static_cast<size_t>(n_)));
    }
    size_t j = fixed_.size();
    for (double tc : th.tc_s) {
      for (int i = 0; i < n_; ++i)
        cache_[j][size_t(i)] = GaussMarkovAvar(d_.tau_s[size_t(i)], tc, grid_);
      ++j;
    }
    for (double f : th.f0_hz) {
      for (int i = 0; i < n_; ++i)
        cache_[j][size_t(i)] = SinusoidAvar(d_.tau_s[size_t(i)], f, grid_);
      ++j;
    }
    return cache_;
  }

  // Model values and objective for explicit amplitudes (SA-ACO, LM).
  std::vector<double> ModelFor(const Theta& th, const std::vector<double>& c) {
    const auto& cols = Columns(th);
    std::vector<double> m(static_cast<size_t>(n_), 0.0);
    for (size_t j = 0; j < cols.size(); ++j) {
      for (int i = 0; i < n_; ++i) m[size_t(i)] += c[j] * cols[j][size_t(i)];
    }
    return m;
  }
  void CountEvaluation() { ++evaluations_; }

 private:
  const FitData& d_;
  const FitOptions& o_;
  ModelGrid grid_;
  int n_ = 0;
  double tc_lo_ = 0, tc_hi_ = 0, f_lo_ = 0, f_hi_ = 0;
  std::vector<std::vector<double>> fixed_;
  std::vector<bool> excluded_;
  std::vector<std::vector<double>> cache_;
  const std::vector<double>* s_ = nullptr;
  int64_t evaluations_ = 0;
};

// ---- variable projection: grid over ordered log T_c, then BOBYQA ----

struct Encoded {
  // x = [log Tc1, log(Tc2/Tc1), ..., log f0_1, ...]
  static std::vector<double> Encode(const Theta& t) {
    std::vector<double> x;
    for (size_t k = 0; k < t.tc_s.size(); ++k) {
      x.push_back(k == 0 ? std::log(t.tc_s[0]) : std::log(t.tc_s[k] / t.tc_s[k - 1]));
    }
    for (double f : t.f0_hz) x.push_back(std::log(f));
    return x;
  }
  static Theta Decode(const double* x, const Structure& s) {
    Theta t;
    double u = 0;
    for (int k = 0; k < s.gm; ++k) {
      u = k == 0 ? x[0] : u + x[k];
      t.tc_s.push_back(std::exp(u));
    }
    for (int j = 0; j < s.sin; ++j) t.f0_hz.push_back(std::exp(x[s.gm + j]));
    return t;
  }
};

struct PolishContext {
  Problem* problem;
  Structure structure;
  double log_tc_hi;
  ProgressSink* sink;
  bool cancelled = false;
};

double PolishObjective(unsigned n, const double* x, double*, void* data) {
  auto* ctx = static_cast<PolishContext*>(data);
  if (ctx->sink && ctx->sink->Cancelled()) {
    ctx->cancelled = true;
    return HUGE_VAL;
  }
  (void)n;
  Theta th = Encoded::Decode(x, ctx->structure);
  double excess = 0;
  if (!th.tc_s.empty()) excess = std::max(0.0, std::log(th.tc_s.back()) - ctx->log_tc_hi);
  if (excess > 0) th.tc_s.back() = std::exp(ctx->log_tc_hi);
  double obj = ctx->problem->Evaluate(th).objective;
  if (!std::isfinite(obj)) return 1e300;
  return obj + 1e4 * excess * excess * (1 + obj);
}

struct StructureFit {
  Structure structure;
  Theta theta;
  Evaluation eval;
  std::vector<bool> excluded;  // power-law columns dropped by the share rule
  std::string termination = "failed";
  std::string message;
};

// BOBYQA from `start`; f0 kept within +-10 % of its seed.
StructureFit Polish(Problem& P, const Structure& st, const Theta& start, const Theta& seeds,
                    int max_eval, ProgressSink* sink) {
  StructureFit out;
  out.structure = st;
  const int dim = st.gm + st.sin;
  if (dim == 0) {
    out.theta = start;
    out.eval = P.Evaluate(start);
    out.termination = std::isfinite(out.eval.objective) ? "converged" : "failed";
    return out;
  }
  std::vector<double> x = Encoded::Encode(start), lo(static_cast<size_t>(dim)),
                      hi(static_cast<size_t>(dim));
  const double log3 = std::log(3.0);
  for (int k = 0; k < st.gm; ++k) {
    if (k == 0) {
      lo[0] = std::log(P.tc_lo());
      hi[0] = std::log(P.tc_hi());
    } else {
      lo[size_t(k)] = log3;
      hi[size_t(k)] = std::max(log3 * 1.0001, std::log(P.tc_hi() / P.tc_lo()));
    }
  }
  for (int j = 0; j < st.sin; ++j) {
    const double f = seeds.f0_hz[size_t(j)];
    lo[size_t(st.gm + j)] = std::log(std::max(P.f_lo(), f / 1.1));
    hi[size_t(st.gm + j)] = std::log(std::min(P.f_hi(), f * 1.1));
    if (!(hi[size_t(st.gm + j)] > lo[size_t(st.gm + j)]))
      hi[size_t(st.gm + j)] = lo[size_t(st.gm + j)] + 1e-9;
  }
  for (int i = 0; i < dim; ++i)
    x[size_t(i)] = std::clamp(x[size_t(i)], lo[size_t(i)], hi[size_t(i)]);
  PolishContext ctx{&P, st, std::log(P.tc_hi()), sink};
  nlopt_opt opt = nlopt_create(NLOPT_LN_BOBYQA, unsigned(dim));
  nlopt_set_lower_bounds(opt, lo.data());
  nlopt_set_upper_bounds(opt, hi.data());
  nlopt_set_min_objective(opt, PolishObjective, &ctx);
  nlopt_set_xtol_rel(opt, 1e-7);
  nlopt_set_ftol_abs(opt, 1e-10);
  nlopt_set_maxeval(opt, max_eval);
  double fmin = 0;
  nlopt_result r = nlopt_optimize(opt, x.data(), &fmin);
  nlopt_destroy(opt);
  if (ctx.cancelled) {
    out.termination = "cancelled";
  } else if (r == NLOPT_ROUNDOFF_LIMITED) {
    out.termination = "roundoff_limited";  // x still holds the best point (METHOD §4.3)
  } else if (r == NLOPT_MAXEVAL_REACHED) {
    out.termination = "max_evaluations";
  } else if (r > 0) {
    out.termination = "converged";
  } else {
    out.termination = "failed";
    out.message = "NLopt BOBYQA returned " + std::to_string(int(r));
  }
  out.theta = Encoded::Decode(x.data(), st);
  if (!out.theta.tc_s.empty()) out.theta.tc_s.back() = std::min(out.theta.tc_s.back(), P.tc_hi());
  out.eval = P.Evaluate(out.theta);
  if (!std::isfinite(out.eval.objective) && out.termination != "cancelled") {
    out.termination = "failed";
    out.message = "no finite objective";
  }
  return out;
}

void EnumerateOrdered(int k, int first, int points, int gap, std::vector<int>& cur,
                      std::vector<std::vector<int>>& out) {
  if (int(cur.size()) == k) {
    out.push_back(cur);
    return;
  }
  for (int i = first; i < points; ++i) {
    cur.push_back(i);
    EnumerateOrdered(k, i + gap, points, gap, cur, out);
    cur.pop_back();
  }
}

StructureFit VarproFit(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o,
                       ProgressSink* sink) {
  Theta start;
  start.f0_hz = seeds.f0_hz;
  if (st.gm == 0) return Polish(P, st, start, seeds, std::min(o.max_evaluations, 2000), sink);
  const int points = st.gm <= 2 ? 24 : st.gm == 3 ? 16 : 12;
  const double ratio = std::pow(P.tc_hi() / P.tc_lo(), 1.0 / (points - 1));
  const int gap = std::max(1, int(std::ceil(std::log(3.0) / std::log(ratio) - 1e-9)));
  std::vector<std::vector<int>> combos;
  std::vector<int> cur;
  EnumerateOrdered(st.gm, 0, points, gap, cur, combos);
  std::vector<std::pair<double, Theta>> best;
  for (const auto& combo : combos) {
    if (sink && sink->Cancelled()) break;
    if (P.evaluations() > o.max_evaluations / 2) break;
    Theta th;
    th.f0_hz = seeds.f0_hz;
    for (int idx : combo) th.tc_s.push_back(P.tc_lo() * std::pow(ratio, idx));
    double obj = P.Evaluate(th, 2).objective;  // ranking only
    best.emplace_back(obj, th);
  }
  std::sort(best.begin(), best.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  // Polish several distinct grid optima: on a coarse grid the short-tau points (EDF ~1e6)
  // rank combinations by how well T_c1 happens to sit, so the basin of the right long-tau
  // term can rank low. Candidates closer than two grid steps in every T_c to one already
  // chosen are skipped.
  std::vector<const Theta*> starts;
  const double close = 2.0 * std::log(ratio);
  for (const auto& [obj, th] : best) {
    if (starts.size() >= 6) break;
    bool distinct = true;
    for (const Theta* t : starts) {
      bool near = true;
      for (size_t k = 0; k < th.tc_s.size(); ++k) {
        if (std::abs(std::log(th.tc_s[k] / t->tc_s[k])) > close) near = false;
      }
      if (near) distinct = false;
    }
    if (distinct) starts.push_back(&th);
  }
  StructureFit result;
  result.structure = st;
  for (const Theta* start : starts) {
    StructureFit f = Polish(P, st, *start, seeds, 600, sink);
    if (f.termination == "cancelled") return f;
    if (!std::isfinite(result.eval.objective) || f.eval.objective < result.eval.objective)
      result = f;
  }
  if (best.empty()) {
    result.termination = sink && sink->Cancelled() ? "cancelled" : "failed";
    result.message = "no grid point evaluated";
  }
  return result;
}

// ---- the paper's SA + ACO_R over all parameters in log10 space ----

struct FullParams {
  // log10 of: power laws (5), [drift^2], q_c^2 x K, T_c x K, A^2 x J, f0 x J
  std::vector<double> lo, hi;
};

FullParams FullBounds(const Problem& P, const Structure& st, const Theta& seeds, bool drift) {
  FullParams b;
  auto add = [&](double lo, double hi) {
    b.lo.push_back(std::log10(lo));
    b.hi.push_back(std::log10(hi));
  };
  for (int j = 0; j < kPowerLaws; ++j) add(1e-20, 1e-2);  // METHOD §4.4 paper-mode bounds
  if (drift) add(1e-20, 1e-2);
  for (int k = 0; k < st.gm; ++k) add(1e-16, 1.0);  // q_c^2, q_c in [1e-8, 1]
  for (int k = 0; k < st.gm; ++k) add(P.tc_lo(), P.tc_hi());
  for (int j = 0; j < st.sin; ++j) add(1e-12, 1.0);  // A^2, A in [1e-6, 1] mm
  for (int j = 0; j < st.sin; ++j) {
    add(std::max(P.f_lo(), seeds.f0_hz[size_t(j)] / 1.1),
        std::min(P.f_hi(), seeds.f0_hz[size_t(j)] * 1.1));
  }
  return b;
}

void SplitFull(const std::vector<double>& x, const Structure& st, bool drift, Theta* th,
               std::vector<double>* c) {
  size_t i = 0;
  c->clear();
  for (int j = 0; j < kPowerLaws + (drift ? 1 : 0); ++j) c->push_back(std::pow(10.0, x[i++]));
  std::vector<double> q2;
  for (int k = 0; k < st.gm; ++k) q2.push_back(std::pow(10.0, x[i++]));
  th->tc_s.clear();
  for (int k = 0; k < st.gm; ++k) th->tc_s.push_back(std::pow(10.0, x[i++]));
  std::vector<double> a2;
  for (int j = 0; j < st.sin; ++j) a2.push_back(std::pow(10.0, x[i++]));
  th->f0_hz.clear();
  for (int j = 0; j < st.sin; ++j) th->f0_hz.push_back(std::pow(10.0, x[i++]));
  c->insert(c->end(), q2.begin(), q2.end());
  c->insert(c->end(), a2.begin(), a2.end());
}

StructureFit SaAcoFit(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o,
                      ProgressSink* sink) {
  const FullParams b = FullBounds(P, st, seeds, o.drift);
  const size_t D = b.lo.size();
  Rng rng(o.seed);
  auto eval = [&](const std::vector<double>& x) {
    Theta th;
    std::vector<double> c;
    SplitFull(x, st, o.drift, &th, &c);
    P.CountEvaluation();
    double obj = P.Objective(P.ModelFor(th, c));
    return std::isfinite(obj) ? obj : 1e300;
  };
  // Budget like MATLAB's simulannealbnd (3000 D evaluations a start, 10 starts) plus 10000 D
  // for ACO_R, unless the caller caps it lower.
  const int64_t budget = std::min<int64_t>(o.max_evaluations, 40000 * int64_t(D)) + P.evaluations();
  const int64_t sa_budget = std::min<int64_t>(o.max_evaluations, 40000 * int64_t(D)) * 3 / 4;
  std::vector<double> best_x;
  double best_f = HUGE_VAL;
  bool cancelled = false;
  // Multi-start SA: Gaussian steps of length proportional to T, Metropolis acceptance,
  // geometric cooling T <- 0.95 T every 20 D moves (METHOD §4.4).
  const int starts = 10;
  const int64_t per_start = sa_budget / starts;
  for (int s = 0; s < starts && !cancelled; ++s) {
    std::vector<double> x(D);
    for (size_t i = 0; i < D; ++i) x[i] = b.lo[i] + rng.Uniform() * (b.hi[i] - b.lo[i]);
    double f = eval(x);
    double T0 = std::max(1e-12, std::abs(f)), T = T0;
    int64_t used = 1;
    while (used < per_start && T > 1e-9 * T0) {
      for (size_t mv = 0; mv < 20 * D && used < per_start; ++mv, ++used) {
        std::vector<double> y = x;
        const double step = std::max(1e-4, T / T0);
        for (size_t i = 0; i < D; ++i) {
          y[i] =
              std::clamp(y[i] + 0.3 * step * (b.hi[i] - b.lo[i]) * rng.Normal(), b.lo[i], b.hi[i]);
        }
        const double fy = eval(y);
        if (fy < f || rng.Uniform() < std::exp(-(fy - f) / T)) {
          x = y;
          f = fy;
        }
        if (f < best_f) {
          best_f = f;
          best_x = x;
        }
      }
      T *= 0.95;
      if (sink && sink->Cancelled()) {
        cancelled = true;
        break;
      }
    }
  }
  // ACO_R (Socha & Dorigo 2008) initialised by jittering the SA answer: archive k = 50,
  // m = 2 ants, q = 1e-4, xi = 0.85.
  const int k = 50, ants = 2;
  const double q = 1e-4, xi = 0.85;
  std::vector<std::pair<double, std::vector<double>>> archive;
  archive.emplace_back(best_f, best_x);
  for (int i = 1; i < k; ++i) {
    std::vector<double> x = best_x;
    for (size_t d = 0; d < D; ++d)
      x[d] = std::clamp(x[d] + 0.02 * (b.hi[d] - b.lo[d]) * rng.Normal(), b.lo[d], b.hi[d]);
    archive.emplace_back(eval(x), x);
  }
  std::sort(archive.begin(), archive.end(),
            [](const auto& a, const auto& c) { return a.first < c.first; });
  std::vector<double> weight(static_cast<size_t>(k)), cum(static_cast<size_t>(k));
  for (int l = 0; l < k; ++l) {
    weight[size_t(l)] =
        std::exp(-double(l * l) / (2 * q * q * k * k)) / (q * k * std::sqrt(2 * M_PI));
    cum[size_t(l)] = weight[size_t(l)] + (l ? cum[size_t(l - 1)] : 0.0);
  }
  while (P.evaluations() < budget && !cancelled) {
    for (int a = 0; a < ants; ++a) {
      double r = rng.Uniform() * cum.back();
      int l = int(std::lower_bound(cum.begin(), cum.end(), r) - cum.begin());
      l = std::min(l, k - 1);
      std::vector<double> x(D);
      for (size_t d = 0; d < D; ++d) {
        double spread = 0;
        for (int e = 0; e < k; ++e)
          spread += std::abs(archive[size_t(e)].second[d] - archive[size_t(l)].second[d]);
        const double sigma = xi * spread / (k - 1);
        x[d] = std::clamp(archive[size_t(l)].second[d] + sigma * rng.Normal(), b.lo[d], b.hi[d]);
      }
      archive.emplace_back(eval(x), x);
    }
    std::sort(archive.begin(), archive.end(),
              [](const auto& a, const auto& c) { return a.first < c.first; });
    archive.resize(size_t(k));
    if (sink && sink->Cancelled()) cancelled = true;
  }
  StructureFit out;
  out.structure = st;
  std::vector<double> c;
  SplitFull(archive[0].second, st, o.drift, &out.theta, &c);
  out.eval.c = c;
  out.eval.model = P.ModelFor(out.theta, c);
  out.eval.deviance = P.Deviance(out.eval.model);
  out.eval.objective = P.Objective(out.eval.model);
  out.termination = cancelled ? "cancelled" : "max_evaluations";
  return out;
}

// ---- Levenberg-Marquardt, OLS on all parameters (natural log) ----

struct LmFunctor {
  typedef double Scalar;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  typedef Eigen::VectorXd InputType;
  typedef Eigen::VectorXd ValueType;
  typedef Eigen::MatrixXd JacobianType;
  Problem* P;
  Structure st;
  bool drift;
  const FullParams* bounds;
  double scale;
  int inputs_, values_;
  int inputs() const { return inputs_; }
  int values() const { return values_; }
  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& r) const {
    std::vector<double> v(static_cast<size_t>(x.size()));
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      // log10 parameters clamped into the bounds (LM itself is unconstrained)
      v[size_t(i)] = std::clamp(x(i), bounds->lo[size_t(i)], bounds->hi[size_t(i)]);
    }
    Theta th;
    std::vector<double> c;
    SplitFull(v, st, drift, &th, &c);
    P->CountEvaluation();
    std::vector<double> m = P->ModelFor(th, c);
    const std::vector<double>& s = P->s();
    for (int i = 0; i < values_; ++i) r(i) = (s[size_t(i)] - m[size_t(i)]) / scale;
    return 0;
  }
};

StructureFit LmFit(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o) {
  const FullParams b = FullBounds(P, st, seeds, o.drift);
  const int D = int(b.lo.size());
  // Start: every amplitude at 1e-3 of the largest AVAR, T_c spread over the range, f0 seeds.
  const double smax = *std::max_element(P.s().begin(), P.s().end());
  Eigen::VectorXd x(D);
  int i = 0;
  for (int j = 0; j < kPowerLaws + (o.drift ? 1 : 0); ++j) x(i++) = std::log10(1e-3 * smax);
  for (int k = 0; k < st.gm; ++k) x(i++) = std::log10(1e-3 * smax);
  for (int k = 0; k < st.gm; ++k) {
    x(i++) = std::log10(P.tc_lo()) +
             (k + 1.0) / (st.gm + 1.0) * (std::log10(P.tc_hi()) - std::log10(P.tc_lo()));
  }
  for (int j = 0; j < st.sin; ++j) x(i++) = std::log10(1e-3 * smax);
  for (int j = 0; j < st.sin; ++j) x(i++) = std::log10(seeds.f0_hz[size_t(j)]);
  for (int d = 0; d < D; ++d) x(d) = std::clamp(x(d), b.lo[size_t(d)], b.hi[size_t(d)]);
  LmFunctor f{&P, st, o.drift, &b, smax, D, P.n()};
  Eigen::NumericalDiff<LmFunctor> nd(f);
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<LmFunctor>> lm(nd);
  lm.parameters.maxfev = std::max(100, o.max_evaluations / std::max(1, D + 1));
  Eigen::LevenbergMarquardtSpace::Status status = lm.minimize(x);
  StructureFit out;
  out.structure = st;
  std::vector<double> v(static_cast<size_t>(D));
  for (int d = 0; d < D; ++d) v[size_t(d)] = std::clamp(x(d), b.lo[size_t(d)], b.hi[size_t(d)]);
  std::vector<double> c;
  SplitFull(v, st, o.drift, &out.theta, &c);
  out.eval.c = c;
  out.eval.model = P.ModelFor(out.theta, c);
  out.eval.deviance = P.Deviance(out.eval.model);
  out.eval.objective = P.Objective(out.eval.model);
  using namespace Eigen::LevenbergMarquardtSpace;
  out.termination = status == TooManyFunctionEvaluation ? "max_evaluations"
                    : (status == RelativeReductionTooSmall || status == RelativeErrorTooSmall ||
                       status == RelativeErrorAndReductionTooSmall || status == CosinusTooSmall ||
                       status == FtolTooSmall || status == XtolTooSmall || status == GtolTooSmall)
                        ? "converged"
                        : "failed";
  if (out.termination == "failed")
    out.message = "Eigen LevenbergMarquardt status " + std::to_string(int(status));
  return out;
}

// ---- assembling results ----

NoiseModel ToModel(const StructureFit& f, bool drift) {
  NoiseModel m;
  const auto& c = f.eval.c;
  m.h_m2 = c[0];
  m.h_m1 = c[1];
  m.h_0 = c[2];
  m.h_1 = c[3];
  m.h_2 = c[4];
  size_t i = kPowerLaws;
  if (drift) m.drift = std::sqrt(c[i++]);
  for (int k = 0; k < f.structure.gm; ++k)
    m.gauss_markov.push_back({std::sqrt(c[i++]), f.theta.tc_s[size_t(k)]});
  for (int j = 0; j < f.structure.sin; ++j)
    m.sinusoids.push_back({std::sqrt(c[i++]), f.theta.f0_hz[size_t(j)]});
  return m;
}

// Largest share of the model AVAR that column j carries over the taus.
double MaxShare(Problem& P, const StructureFit& f, size_t j) {
  const auto& cols = P.Columns(f.theta);
  double share = 0;
  for (int i = 0; i < P.n(); ++i) {
    const double m = f.eval.model[size_t(i)];
    if (m > 0) share = std::max(share, f.eval.c[j] * cols[j][size_t(i)] / m);
  }
  return share;
}

int CountParameters(const StructureFit& f) {
  int p = f.structure.gm + f.structure.sin;
  for (double c : f.eval.c) p += c > 0;
  return p;
}

// METHOD §4.5: every GM / sinusoid term carries >= min_share somewhere and its T_c is not
// pinned at a bound.
bool Sane(Problem& P, const StructureFit& f, double min_share, double min_share_line) {
  if (!f.eval.model.size() || !std::isfinite(f.eval.objective)) return false;
  const size_t first = size_t(P.fixed_columns());
  for (int k = 0; k < f.structure.gm + f.structure.sin; ++k) {
    const size_t j = first + size_t(k);
    const double need =
        k < f.structure.gm ? min_share : min_share_line;  // sinusoids come from PSD lines
    if (!(f.eval.c[j] > 0) || MaxShare(P, f, j) < need) return false;
  }
  for (double tc : f.theta.tc_s) {
    if (std::abs(std::log(tc / P.tc_lo())) < 0.01 || std::abs(std::log(tc / P.tc_hi())) < 0.01)
      return false;
  }
  return true;
}

StructureFit FitStructure(Problem& P, const Structure& st, const Theta& seeds, const FitOptions& o,
                          ProgressSink* sink) {
  switch (o.method) {
    case FitMethod::kSaAco:
      return SaAcoFit(P, st, seeds, o, sink);
    case FitMethod::kLm:
      return LmFit(P, st, seeds, o);
    default:
      return VarproFit(P, st, seeds, o, sink);
  }
}

// Drops power-law terms that never reach min_share (SigmaTheta's rule) and re-evaluates, so
// negligible terms come out as exact zeros rather than 1e-157.
void DropNegligiblePowerLaws(Problem& P, StructureFit& f, double min_share) {
  if (!std::isfinite(f.eval.objective)) return;
  P.excluded().assign(size_t(P.fixed_columns()), false);
  bool any = false;
  for (int j = 0; j < P.fixed_columns(); ++j) {
    if (f.eval.c[size_t(j)] > 0 && MaxShare(P, f, size_t(j)) < min_share) {
      P.excluded()[size_t(j)] = true;
      any = true;
    }
  }
  if (any) {
    Evaluation e = P.Evaluate(f.theta);
    if (std::isfinite(e.objective)) f.eval = e;
  }
  f.excluded = P.excluded();
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = p * double(v.size() - 1);
  const size_t i = size_t(pos);
  const double frac = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - frac) + v[i + 1] * frac : v[i];
}

}  // namespace

FitResult FitNoiseModel(const FitData& data, const FitOptions& options, ProgressSink* sink) {
  const auto start_time = std::chrono::steady_clock::now();
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument("fit: " + error);
  const size_t n = data.tau_s.size();
  if (data.avar.size() != n || data.edf.size() != n)
    throw std::invalid_argument("fit: tau, avar and edf lengths differ");
  for (size_t i = 0; i < n; ++i) {
    if (!(data.avar[i] > 0) || !std::isfinite(data.avar[i]))
      throw std::invalid_argument("fit: AVAR values must be positive and finite");
    if (!(data.edf[i] > 0) || !std::isfinite(data.edf[i]))
      throw std::invalid_argument("fit: EDF values must be positive and finite");
    if (!(data.tau_s[i] > 0) || (i && data.tau_s[i] <= data.tau_s[i - 1]))
      throw std::invalid_argument("fit: taus must increase");
  }
  if (!(data.tau0_s > 0)) throw std::invalid_argument("fit: tau0 must be positive");
  const int min_points = kPowerLaws + 2;
  if (int(n) < min_points) {
    throw std::invalid_argument("fit: the curve has " + std::to_string(n) +
                                " taus; the fit needs at least " + std::to_string(min_points) +
                                " (a longer recording)");
  }
  Problem P(data, options);
  FitOptions opts = options;
  if (!(P.tc_hi() > P.tc_lo() * 3)) {
    if (options.gm.value_or(0) > 0) {
      throw std::invalid_argument(
          "fit: the tau range is too short for Gauss-Markov terms; use --gm 0");
    }
    opts.max_gm = 0;
  }
  // Sinusoid seeds inside (2/T, min(f_s/2, 44.5 Hz)): beyond 44.5 Hz the bump sits below tau0.
  Theta seeds;
  for (double f : options.f0_seeds_hz) {
    if (f >= P.f_lo() && f <= std::min(P.f_hi(), 0.371 / data.tau0_s)) seeds.f0_hz.push_back(f);
  }
  std::vector<Structure> structures;
  const int max_sin = std::min<int>(options.max_sin, int(seeds.f0_hz.size()));
  if (options.gm || options.sin) {
    const int J = options.sin.value_or(0);
    if (J > int(seeds.f0_hz.size())) {
      throw std::invalid_argument("fit: --sin " + std::to_string(J) + " needs " +
                                  std::to_string(J) + " sinusoid frequency seed(s) inside (2/T, " +
                                  std::to_string(std::min(P.f_hi(), 0.371 / data.tau0_s)) +
                                  " Hz); " + std::to_string(seeds.f0_hz.size()) +
                                  " available (PSD lines)");
    }
    structures.push_back({options.gm.value_or(0), J});
  } else {
    for (int J = 0; J <= max_sin; ++J) {
      for (int K = 0; K <= opts.max_gm; ++K) structures.push_back({K, J});
    }
  }
  // A structure needs at least as many taus as parameters (amplitudes + T_c + f0).
  auto parameters = [&](const Structure& st) {
    return kPowerLaws + (options.drift ? 1 : 0) + 2 * st.gm + 2 * st.sin;
  };
  if (options.gm || options.sin) {
    if (parameters(structures[0]) > int(n)) {
      throw std::invalid_argument("fit: " + std::to_string(parameters(structures[0])) +
                                  " parameters but only " + std::to_string(n) + " taus");
    }
  } else {
    std::erase_if(structures, [&](const Structure& st) { return parameters(st) > int(n); });
  }
  FitResult result;
  result.method = options.method;
  result.weights = options.weights;
  StructureFit best;
  std::vector<StructureFit> fits;  // the sane candidates
  double best_bic = HUGE_VAL;
  bool cancelled = false;
  // Model order is chosen with varpro (fast); sa-aco and lm then fit the chosen structure.
  FitOptions select = options;
  if (structures.size() > 1) select.method = FitMethod::kVarpro;
  for (size_t s = 0; s < structures.size(); ++s) {
    const Structure& st = structures[s];
    Theta st_seeds;
    st_seeds.f0_hz.assign(seeds.f0_hz.begin(), seeds.f0_hz.begin() + st.sin);
    P.excluded().clear();
    StructureFit f = FitStructure(P, st, st_seeds, select, sink);
    if (f.termination == "cancelled") {
      cancelled = true;
      break;
    }
    DropNegligiblePowerLaws(P, f, options.min_share);
    const int p = CountParameters(f);
    const double bic = f.eval.deviance + p * std::log(double(n));
    const bool sane =
        structures.size() == 1 ||
        (Sane(P, f, options.min_share, options.min_share_psd_line) && f.termination != "failed");
    result.candidates.push_back({st.gm, st.sin, bic, sane});
    if (sane) fits.push_back(f);
    if (sane && bic < best_bic) {
      best_bic = bic;
      best = f;
      best.eval = f.eval;
    }
    if (sink) sink->Progress(double(s + 1) / double(structures.size()), "fit");
  }
  // BIC treats the octave points as independent; at the longest taus they are not, and BIC
  // alone takes their fluctuations for extra terms (measured: 5 of 16 spurious third GM terms
  // on the T40 rows). So each extra term must also pass a 99.9 % likelihood-ratio check
  // (deviance drop >= chi2_dof(0.999), 13.8 for 2 dof) against the sane structure with one GM
  // term less.
  for (bool stepped = true; stepped && !cancelled && structures.size() > 1;) {
    stepped = false;
    for (const StructureFit& smaller : fits) {
      // Sinusoids are exempt: their PSD line already confirms them.
      const bool one_less = smaller.structure.gm == best.structure.gm - 1 &&
                            smaller.structure.sin == best.structure.sin;
      // Degrees of freedom: the difference in counted parameters (power-law amplitudes that
      // NNLS sets to zero do not count), so a smaller structure that spends flicker or blue
      // amplitudes to mimic the bump is not favoured for free.
      const int dof = CountParameters(best) - CountParameters(smaller);
      if (one_less && dof >= 1 &&
          smaller.eval.deviance - best.eval.deviance < ChiSquareQuantile(kExtraTermLevel, dof)) {
        best = smaller;
        stepped = true;
        break;
      }
    }
  }
  if (cancelled) {
    result.summary.termination = "cancelled";
    result.summary.message = "cancelled by the caller";
    result.summary.evaluations = P.evaluations();
    return result;
  }
  if (!std::isfinite(best_bic)) {
    result.summary.termination = "failed";
    result.summary.message = "no structure produced a finite fit";
    result.summary.evaluations = P.evaluations();
    return result;
  }
  // Refit the chosen structure with the requested method when selection used varpro.
  if (structures.size() > 1 && options.method != FitMethod::kVarpro) {
    Theta st_seeds;
    st_seeds.f0_hz.assign(seeds.f0_hz.begin(), seeds.f0_hz.begin() + best.structure.sin);
    P.excluded().clear();
    best = FitStructure(P, best.structure, st_seeds, options, sink);
  }
  const std::vector<bool> excluded = best.excluded;
  result.model = ToModel(best, options.drift);
  result.gm = best.structure.gm;
  result.sin = best.structure.sin;
  result.model_avar = best.eval.model;
  result.summary.termination = best.termination;
  result.summary.message = best.message;
  result.summary.deviance = best.eval.deviance;
  result.summary.objective = best.eval.objective;
  result.summary.parameters = CountParameters(best);
  result.summary.bic = best.eval.deviance + result.summary.parameters * std::log(double(n));

  // Parametric bootstrap on the curve (see FitOptions::bootstrap).
  if (options.bootstrap > 0 && result.summary.usable() && options.method == FitMethod::kVarpro) {
    Rng rng(options.seed ^ 0xB007u);
    std::vector<std::vector<double>> draws;  // per replicate: flattened parameters
    std::vector<double> target(n);
    // Adjacent octave estimates are correlated: log-AVAR correlation 0.5 for white FM and 0.88
    // for random walk, measured over 300 simulated records (bench/octave_correlation). Draw the
    // replicate curve from a log-normal AR(1) across the grid with that correlation, chosen by
    // the fitted model's local slope (alpha = -mu - 1), so intervals are not falsely narrow.
    std::vector<double> rho(n, 0.0), sig(n);
    for (size_t i = 0; i < n; ++i) {
      sig[i] = std::sqrt(std::log(1 + 2 / data.edf[i]));
      if (i == 0) continue;
      const double mu = std::log(best.eval.model[i] / best.eval.model[i - 1]) /
                        std::log(data.tau_s[i] / data.tau_s[i - 1]);
      const double alpha = std::clamp(-mu - 1, -2.0, 0.0);
      rho[i] = 0.5 + (0.88 - 0.5) * (-alpha / 2);
    }
    Theta seeds_best;
    seeds_best.f0_hz = best.theta.f0_hz;
    for (int b = 0; b < options.bootstrap; ++b) {
      if (sink && sink->Cancelled()) break;
      double z = 0;
      for (size_t i = 0; i < n; ++i) {
        const double e = rng.Normal();
        z = i == 0 ? e : rho[i] * z + std::sqrt(1 - rho[i] * rho[i]) * e;
        target[i] = best.eval.model[i] * std::exp(sig[i] * z - sig[i] * sig[i] / 2);
      }
      P.set_target(&target);
      P.excluded() = excluded;
      StructureFit f = Polish(P, best.structure, best.theta, seeds_best, 300, nullptr);
      P.set_target(nullptr);
      if (!std::isfinite(f.eval.objective)) continue;
      NoiseModel m = ToModel(f, options.drift);
      std::vector<double> v = {m.h_m2, m.h_m1, m.h_0, m.h_1, m.h_2, m.drift};
      for (const auto& g : m.gauss_markov) {
        v.push_back(g.qc);
        v.push_back(g.tc_s);
      }
      for (const auto& s : m.sinusoids) {
        v.push_back(s.amplitude);
        v.push_back(s.f0_hz);
      }
      draws.push_back(std::move(v));
    }
    P.excluded() = excluded;
    if (draws.size() >= 10) {
      auto ci = [&](size_t idx) {
        std::vector<double> col;
        for (const auto& d : draws) col.push_back(d[idx]);
        return Interval{Percentile(col, 0.025), Percentile(col, 0.975)};
      };
      result.has_ci = true;
      result.ci_h_m2 = ci(0);
      result.ci_h_m1 = ci(1);
      result.ci_h_0 = ci(2);
      result.ci_h_1 = ci(3);
      result.ci_h_2 = ci(4);
      result.ci_drift = ci(5);
      size_t idx = 6;
      for (int k = 0; k < result.gm; ++k, idx += 2)
        result.ci_gauss_markov.push_back({ci(idx), ci(idx + 1)});
      for (int j = 0; j < result.sin; ++j, idx += 2)
        result.ci_sinusoids.push_back({ci(idx), ci(idx + 1)});
    }
  }
  result.summary.evaluations = P.evaluations();
  result.summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return result;
}

}  // namespace mocapnoise
