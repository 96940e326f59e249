// Joint BOBYQA refinement of amplitudes and nonlinear parameters on the GLS objective
// (refine.h, docs/method.md §4.3).

#include "fit/refine.h"

#include <nlopt.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "fit/polish.h"
#include "mocapnoise/analysis.h"

namespace mocapnoise::fit_internal {

namespace {

// BOBYQA stops at 1e-8 relative change in the parameters or 1e-9 absolute in Q (Q is O(n_tau)).
constexpr double kXtolRel = 1e-8;
constexpr double kFtolAbs = 1e-9;
// Evaluations per parameter: the quadratic model alone needs 2 D + 1 to start.
constexpr int kEvaluationsPerParameter = 150;
// Each log amplitude moves at most a factor e^3 (20) from its varpro value: the IRLS amplitudes
// are close to the optimum, and a wider box only slows BOBYQA's first steps.
constexpr double kLogAmplitudeBox = 3.0;
// First steps: a few per cent in each log parameter.
constexpr double kInitialStep = 0.05;
// The Levenberg-Marquardt finish: BOBYQA stops where Q no longer falls by kFtolAbs, which in
// the log amplitudes is ~1e-6 from the minimum (Q's curvature there is the EDF, 1e2-1e4), so
// two curves equal to 1e-11 could give amplitudes 1e-5 apart. Newton steps on the residuals
// take it to round-off: a result then depends on the curve, not on where BOBYQA stopped.
constexpr int kNewtonIterations = 60;
constexpr int kMarquardtIterations = 12;  // then Newton steps
constexpr double kNewtonStepTol = 1e-12;  // |step| in the log parameters
constexpr double kInitialDamping = 1e-6;  // Marquardt's lambda, relative to diag(J^T J)
constexpr double kMaxDamping = 1e12;
constexpr double kHessianStep = 1e-4;  // central differences of the gradient
// A Newton step is taken when it lowers Q or, where Q is flat to round-off (within kFlatQ
// relative), when it shrinks the gradient and is under kContraction of the step before.
constexpr double kContraction = 0.9;
constexpr double kFlatQ = 1e-10;

struct Context {
  Problem* problem;
  Structure structure;
  std::vector<size_t> active;  // columns whose amplitude is refined
  size_t columns;
  double log_tc_hi;
  ProgressSink* sink;
  bool cancelled = false;
};

// x = [log c_j for the active columns, encoded theta].
void Split(const Context& ctx, const double* x, Theta* th, std::vector<double>* c) {
  c->assign(ctx.columns, 0.0);
  for (size_t a = 0; a < ctx.active.size(); ++a) (*c)[ctx.active[a]] = std::exp(x[a]);
  *th = DecodeTheta(x + ctx.active.size(), ctx.structure);
}

double Objective(unsigned, const double* x, double*, void* data) {
  auto* ctx = static_cast<Context*>(data);
  if (ctx->sink && ctx->sink->Cancelled()) {
    ctx->cancelled = true;
    return HUGE_VAL;
  }
  Theta th;
  std::vector<double> c;
  Split(*ctx, x, &th, &c);
  double excess = 0;
  if (!th.tc_s.empty()) excess = std::max(0.0, std::log(th.tc_s.back()) - ctx->log_tc_hi);
  if (excess > 0) th.tc_s.back() = std::exp(ctx->log_tc_hi);
  ctx->problem->CountEvaluation();
  const double q = ctx->problem->Objective(ctx->problem->ModelFor(th, c));
  if (!std::isfinite(q)) return kNonFiniteObjective;
  return q + kTcPenalty * excess * excess * (1 + q);
}

// BOBYQA over x within [lo, hi]; false when cancelled or NLopt failed.
bool Bobyqa(Context& ctx, const std::vector<double>& lo, const std::vector<double>& hi,
            size_t amplitudes, std::vector<double>* x) {
  const unsigned dim = unsigned(x->size());
  const NloptHandle opt(nlopt_create(NLOPT_LN_BOBYQA, dim));
  nlopt_set_lower_bounds(opt.get(), lo.data());
  nlopt_set_upper_bounds(opt.get(), hi.data());
  nlopt_set_min_objective(opt.get(), Objective, &ctx);
  nlopt_set_xtol_rel(opt.get(), kXtolRel);
  nlopt_set_ftol_abs(opt.get(), kFtolAbs);
  nlopt_set_maxeval(opt.get(), kEvaluationsPerParameter * int(dim));
  std::vector<double> step(dim, kInitialStep);
  for (size_t i = amplitudes; i < dim; ++i) step[i] = std::min(kInitialStep, 0.5 * (hi[i] - lo[i]));
  nlopt_set_initial_step(opt.get(), step.data());
  double q = 0;
  const nlopt_result r = nlopt_optimize(opt.get(), x->data(), &q);
  return !(ctx.cancelled || r < 0);
}

// Whitened residuals at x, or false where the model is not positive or the last T_c is above
// the curve's (the BOBYQA objective's penalty region, never entered here).
bool Residuals(Context& ctx, const double* x, std::vector<double>* z) {
  Theta th;
  std::vector<double> c;
  Split(ctx, x, &th, &c);
  if (!th.tc_s.empty() && std::log(th.tc_s.back()) > ctx.log_tc_hi) return false;
  ctx.problem->CountEvaluation();
  if (!ctx.problem->GlsResiduals(ctx.problem->ModelFor(th, c), z)) return false;
  for (double v : *z) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

// d(residual_i)/dx_k at x, exactly: the amplitudes' columns (M is linear in exp(x_k)), the
// T_c and f0 slopes in closed form (GaussMarkovAvarDlnTc, SinusoidAvarDlnF0); through the
// deviance residual's derivative and the whitening. (Central differences of the model kept
// ~1e-10 of it: a floor under the gradient that left fits 1e-7 apart for equal curves.)
bool Jacobian(Context& ctx, const std::vector<double>& x, Eigen::MatrixXd* jac) {
  Problem& P = *ctx.problem;
  const size_t dim = x.size(), n = size_t(P.n());
  Theta th;
  std::vector<double> c;
  Split(ctx, x.data(), &th, &c);
  const std::vector<double> model = P.ModelFor(th, c);
  const auto& cols = P.Columns(th);
  std::vector<double> dd_dm(n);  // d(residual)/dM = slope in r times dr/dM = -r/M
  for (size_t i = 0; i < n; ++i) {
    if (!(model[i] > 0)) return false;
    const double r = P.s()[i] / model[i];
    dd_dm[i] = DevianceResidualSlope(P.edf()[i], r) * (-r / model[i]);
  }
  jac->resize(Eigen::Index(n), Eigen::Index(dim));
  // The GM columns' T_c slopes in closed form: x holds ln T_1 and ln(T_k / T_k-1), so
  // coordinate k moves ln T_j for every j >= k.
  const size_t gm = th.tc_s.size(), first_gm = cols.size() - gm - th.f0_hz.size();
  std::vector<std::vector<double>> slopes(gm, std::vector<double>(n));
  for (size_t j = 0; j < gm; ++j) {
    for (size_t i = 0; i < n; ++i) {
      slopes[j][i] = c[first_gm + j] * GaussMarkovAvarDlnTc(P.tau_s()[i], th.tc_s[j], P.grid());
    }
  }
  std::vector<double> column(n);
  for (size_t k = 0; k < dim; ++k) {
    if (k < ctx.active.size()) {
      const size_t j = ctx.active[k];
      for (size_t i = 0; i < n; ++i) column[i] = c[j] * cols[j][i];
    } else if (k - ctx.active.size() < gm) {
      std::fill(column.begin(), column.end(), 0.0);
      for (size_t j = k - ctx.active.size(); j < gm; ++j) {
        for (size_t i = 0; i < n; ++i) column[i] += slopes[j][i];
      }
    } else {
      const size_t j = k - ctx.active.size() - gm;  // x holds ln f0_j
      for (size_t i = 0; i < n; ++i) {
        column[i] = c[first_gm + gm + j] * SinusoidAvarDlnF0(P.tau_s()[i], th.f0_hz[j], P.grid());
      }
    }
    for (size_t i = 0; i < n; ++i) column[i] *= dd_dm[i];
    P.Whiten(column);
    for (size_t i = 0; i < n; ++i) (*jac)(Eigen::Index(i), Eigen::Index(k)) = column[i];
  }
  return true;
}

// J^T r at x (the gradient of Q/2).
bool Gradient(Context& ctx, const std::vector<double>& x, Eigen::VectorXd* g) {
  std::vector<double> z;
  Eigen::MatrixXd jac;
  if (!Residuals(ctx, x.data(), &z) || !Jacobian(ctx, x, &jac)) return false;
  *g = jac.transpose() * Eigen::Map<const Eigen::VectorXd>(z.data(), Eigen::Index(z.size()));
  return true;
}

// The Hessian of Q/2 over the `free` coordinates by central differences of the gradient,
// symmetrised; false where a probe leaves the valid region.
bool HalfHessian(Context& ctx, const std::vector<double>& x, const std::vector<Eigen::Index>& free,
                 Eigen::MatrixXd* h) {
  const Eigen::Index nf = Eigen::Index(free.size());
  h->resize(nf, nf);
  std::vector<double> xp = x;
  Eigen::VectorXd gp, gm;
  for (Eigen::Index a = 0; a < nf; ++a) {
    const size_t k = size_t(free[size_t(a)]);
    const double step = kHessianStep * std::max(1.0, std::abs(x[k]));
    xp[k] = x[k] + step;
    const bool up = Gradient(ctx, xp, &gp);
    xp[k] = x[k] - step;
    const bool down = Gradient(ctx, xp, &gm);
    xp[k] = x[k];
    if (!up || !down) return false;
    for (Eigen::Index b = 0; b < nf; ++b) {
      (*h)(b, a) = (gp(free[size_t(b)]) - gm(free[size_t(b)])) / (2 * step);
    }
  }
  *h = 0.5 * (*h + h->transpose()).eval();
  return true;
}

double SumOfSquares(const std::vector<double>& z) {
  double q = 0;
  for (double v : z) q += v * v;
  return q;
}

// Projected Levenberg-Marquardt from x within [lo, hi], then damped Newton steps: coordinates
// on a bound whose gradient points out of the box stay there.
void NewtonFinish(Context& ctx, const std::vector<double>& lo, const std::vector<double>& hi,
                  std::vector<double>* x) {
  const size_t dim = x->size();
  std::vector<double> z, zp, trial;
  if (!Residuals(ctx, x->data(), &z)) return;
  const size_t n = z.size();
  double q = SumOfSquares(z);
  double lambda = kInitialDamping;  // Marquardt's; relative to diag(J^T J)
  double mu = 0;                    // the Newton phase's; relative to |diag(H)|
  Eigen::MatrixXd jac;
  double previous_step = std::numeric_limits<double>::infinity();
  bool newton = false;
  for (int it = 0; it < kNewtonIterations; ++it) {
    if (ctx.sink && ctx.sink->Cancelled()) return;
    if (!Jacobian(ctx, *x, &jac)) return;
    const Eigen::Map<const Eigen::VectorXd> r(z.data(), Eigen::Index(n));
    const Eigen::VectorXd g = jac.transpose() * r;
    std::vector<Eigen::Index> free;
    for (size_t k = 0; k < dim; ++k) {
      const bool pinned_lo = (*x)[k] <= lo[k] && g(Eigen::Index(k)) > 0;
      const bool pinned_hi = (*x)[k] >= hi[k] && g(Eigen::Index(k)) < 0;
      if (!pinned_lo && !pinned_hi) free.push_back(Eigen::Index(k));
    }
    if (free.empty()) return;
    const Eigen::Index nf = Eigen::Index(free.size());
    Eigen::MatrixXd jf(Eigen::Index(n), nf);
    Eigen::VectorXd gf(nf);
    for (Eigen::Index a = 0; a < nf; ++a) {
      jf.col(a) = jac.col(free[size_t(a)]);
      gf(a) = g(free[size_t(a)]);
    }
    Eigen::MatrixXd curvature = jf.transpose() * jf;
    // Gauss-Newton leaves out sum r_i d2r_i, which with O(1) deviance residuals at the long
    // taus makes its steps converge linearly (slowly where a T_c is weakly determined); the
    // Newton phase uses the Hessian of Q/2 from central differences of the exact gradient.
    if (newton && !HalfHessian(ctx, *x, free, &curvature)) return;
    bool accepted = false;
    for (;;) {
      const double damping = newton ? mu : lambda;
      if (damping > kMaxDamping) break;
      Eigen::MatrixXd a = curvature;
      for (Eigen::Index k = 0; k < nf; ++k) {
        a(k, k) += damping * std::max(std::abs(curvature(k, k)), 1e-300);
      }
      const Eigen::VectorXd step = a.ldlt().solve(-gf);
      trial = *x;
      double moved = 0;
      for (Eigen::Index k = 0; k < nf; ++k) {
        const size_t i = size_t(free[size_t(k)]);
        trial[i] = std::clamp((*x)[i] + step(k), lo[i], hi[i]);
        moved = std::max(moved, std::abs(trial[i] - (*x)[i]));
      }
      if (!std::isfinite(moved)) return;
      if (moved < kNewtonStepTol) {
        if (newton || lambda <= kInitialDamping) return;  // converged
        break;                                            // only damping keeps the steps this small
      }
      bool better = Residuals(ctx, trial.data(), &zp);
      const double qp = better ? SumOfSquares(zp) : q;
      if (better && newton && !(qp < q)) {
        // Q is flat to round-off here; the gradient says whether x still moves towards the
        // stationary point: the step must shrink it, and be shorter than the one before.
        Eigen::VectorXd gt;
        better = Gradient(ctx, trial, &gt) && qp <= q * (1 + kFlatQ) &&
                 moved < kContraction * previous_step;
        if (better) {
          double before = 0, after = 0;
          for (Eigen::Index k : free) {
            before += g(k) * g(k);
            after += gt(k) * gt(k);
          }
          better = after < before;
        }
      } else if (better) {
        better = qp < q;
      }
      if (!better) {
        if (newton) {
          mu = mu == 0 ? kInitialDamping : 10 * mu;
        } else {
          lambda *= 10;
        }
        continue;
      }
      *x = trial;
      z = zp;
      q = qp;
      previous_step = moved;
      if (newton) {
        mu = mu <= kInitialDamping ? 0 : mu / 10;
      } else {
        lambda = std::max(lambda / 10, 1e-12);
      }
      accepted = true;
      break;
    }
    // Marquardt hands over to Newton when it can no longer lower Q or has had its iterations.
    if (!newton && (!accepted || it + 1 >= kMarquardtIterations)) {
      newton = true;
      previous_step = std::numeric_limits<double>::infinity();
    } else if (!accepted) {
      return;
    }
  }
}

}  // namespace

void RefineJointly(Problem& P, const Theta& seeds, ProgressSink* sink, StructureFit* f,
                   bool deviance_too) {
  const bool refined =
      P.weights() == FitWeights::kGls || (deviance_too && P.weights() == FitWeights::kEdf);
  if (!refined || !std::isfinite(f->eval.objective)) return;
  Context ctx{&P, f->structure, {}, f->eval.c.size(), std::log(P.tc_hi()), sink};
  std::vector<double> x, lo, hi;
  for (size_t j = 0; j < f->eval.c.size(); ++j) {
    const bool excluded = j < P.excluded().size() && P.excluded()[j];
    if (excluded || !(f->eval.c[j] > 0)) continue;
    ctx.active.push_back(j);
    const double u = std::log(f->eval.c[j]);
    x.push_back(u);
    lo.push_back(u - kLogAmplitudeBox);
    hi.push_back(u + kLogAmplitudeBox);
  }
  const size_t amplitudes = x.size();
  const std::vector<double> enc = EncodeTheta(f->theta);
  std::vector<double> tlo(enc.size()), thi(enc.size());
  PolishBounds(P, f->structure, seeds, &tlo, &thi);
  for (size_t i = 0; i < enc.size(); ++i) {
    x.push_back(std::clamp(enc[i], tlo[i], thi[i]));
    lo.push_back(tlo[i]);
    hi.push_back(thi[i]);
  }
  const unsigned dim = unsigned(x.size());
  if (dim == 0) return;
  if (dim >= 2) {  // BOBYQA needs two dimensions; a lone amplitude goes to Newton directly
    if (!Bobyqa(ctx, lo, hi, amplitudes, &x)) return;
  }
  NewtonFinish(ctx, lo, hi, &x);
  StructureFit g = *f;
  Split(ctx, x.data(), &g.theta, &g.eval.c);
  if (!g.theta.tc_s.empty()) g.theta.tc_s.back() = std::min(g.theta.tc_s.back(), P.tc_hi());
  g.eval.model = P.ModelFor(g.theta, g.eval.c);
  g.eval.objective = P.Objective(g.eval.model);
  g.eval.deviance = P.Deviance(g.eval.model);
  if (std::isfinite(g.eval.objective) && g.eval.objective < f->eval.objective) *f = std::move(g);
}

}  // namespace mocapnoise::fit_internal
