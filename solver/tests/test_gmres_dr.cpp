// linalg/gmres_dr.hpp: GMRES with deflated restarting against plain restarted GMRES and an exact solution.
#include <cmath>
#include <vector>

#include "../src/linalg/gmres.hpp"
#include "../src/linalg/gmres_dr.hpp"
#include "harness.hpp"

using fosc::linalg::FGMRES;
using fosc::linalg::GmresDR;
using fosc::linalg::GmresResult;

namespace {

// Morgan's (2002) test matrix: bidiagonal, diagonal 1, 2, ..., n, superdiagonal 0.1. The few
// eigenvalues near the origin are what a restarted GMRES(m) keeps losing; b = ones; the exact
// solution by back substitution.
struct Bidiagonal {
  int n;
  void apply(const double* x, double* y) const {
    for (int i = 0; i < n; ++i) y[i] = (i + 1.0) * x[i] + (i + 1 < n ? 0.1 * x[i + 1] : 0.0);
  }
  std::vector<double> exact(const std::vector<double>& b) const {
    std::vector<double> x(n);
    for (int i = n - 1; i >= 0; --i) x[i] = (b[i] - (i + 1 < n ? 0.1 * x[i + 1] : 0.0)) / (i + 1.0);
    return x;
  }
};

double plain_dot(const double* a, const double* b, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += a[i] * b[i];
  return s;
}

struct Solved {
  GmresResult r;
  double true_rel, err;
  int deflated;
};

Solved solve_dr(const Bidiagonal& A, int restart, int deflate, double tol, int max_iter, bool verify = false) {
  const int n = A.n;
  std::vector<double> b(n, 1.0), x(n, 0.0), Ax(n);
  GmresDR gm;
  gm.resize(n, restart, deflate);
  gm.set_verify(verify);
  auto mv = [&](const double* v, double* w) { A.apply(v, w); };
  auto id = [&](const double* v, double* w) { for (int i = 0; i < n; ++i) w[i] = v[i]; };
  auto dot = [&](const double* p, const double* q) { return plain_dot(p, q, n); };
  Solved s;
  s.r = gm.solve(mv, id, dot, b.data(), x.data(), tol, max_iter, [](int, double, bool) {});
  s.deflated = gm.deflated_restarts();
  A.apply(x.data(), Ax.data());
  double rr = 0, err = 0;
  const std::vector<double> xs = A.exact(b);
  for (int i = 0; i < n; ++i) {
    rr += (b[i] - Ax[i]) * (b[i] - Ax[i]);
    err = std::max(err, std::fabs(x[i] - xs[i]) / std::fabs(xs[i]));
  }
  s.true_rel = std::sqrt(rr / n);
  s.err = err;
  return s;
}

}  // namespace

// Deflation keeps the small eigenvalues' directions over the restarts: on Morgan's matrix
// GMRES-DR(20, 5) reaches 1e-10 in a fraction of GMRES(20)'s iterations, at the exact solution.
FOSC_TEST(deflated_restarts_converge_where_plain_restarts_stall) {
  const Bidiagonal A{1000};
  const Solved plain = solve_dr(A, 20, 0, 1e-10, 20000);
  const Solved dr = solve_dr(A, 20, 5, 1e-10, 20000);
  FOSC_CHECKF(dr.r.rel_residual <= 1e-10 && dr.true_rel <= 2e-10 && dr.err < 1e-8,
              "GMRES-DR(20, 5): reported %.3e, true %.3e, max relative error %.3e after %d iterations",
              dr.r.rel_residual, dr.true_rel, dr.err, dr.r.iterations);
  FOSC_CHECKF(dr.deflated > 0, "GMRES-DR(20, 5): no deflated restart (%d)", dr.deflated);
  FOSC_CHECKF(plain.r.rel_residual <= 1e-10 && plain.true_rel <= 2e-10,
              "GMRES(20): reported %.3e, true %.3e after %d iterations", plain.r.rel_residual, plain.true_rel,
              plain.r.iterations);
  FOSC_CHECKF(2 * dr.r.iterations < plain.r.iterations, "GMRES-DR(20, 5) %d iterations, GMRES(20) %d",
              dr.r.iterations, plain.r.iterations);
}

// Without deflation it is restarted GMRES: the same iterates as gmres.hpp's non-flexible FGMRES.
FOSC_TEST(gmres_dr_without_deflation_is_restarted_gmres) {
  const Bidiagonal A{300};
  const int n = A.n;
  std::vector<double> b(n, 1.0), x1(n, 0.0), x2(n, 0.0);
  auto mv = [&](const double* v, double* w) { A.apply(v, w); };
  auto jac = [&](const double* v, double* w) { for (int i = 0; i < n; ++i) w[i] = v[i] / (1.0 + 0.5 * i); };
  auto dot = [&](const double* p, const double* q) { return plain_dot(p, q, n); };
  FGMRES f;
  f.resize(n, 15, false);
  const GmresResult rf = f.solve(mv, jac, dot, b.data(), x1.data(), 1e-11, 3000);
  GmresDR g;
  g.resize(n, 15, 0);
  const GmresResult rg = g.solve(mv, jac, dot, b.data(), x2.data(), 1e-11, 3000, [](int, double, bool) {});
  double dx = 0;
  for (int i = 0; i < n; ++i) dx = std::max(dx, std::fabs(x1[i] - x2[i]));
  FOSC_CHECKF(rf.iterations == rg.iterations && dx < 1e-9, "FGMRES %d, GMRES-DR(15, 0) %d iterations, |dx| %.3e",
              rf.iterations, rg.iterations, dx);
}

// Three complex pairs near the origin (2x2 rotation blocks of modulus 0.02-0.06 in a diagonal
// 1..n): kept whole as their real and imaginary parts, the six directions make GMRES-DR(20, 6)
// converge in a fraction of GMRES(20)'s iterations (measured: 311 against 10,152), to the true
// residual it reports.
FOSC_TEST(gmres_dr_keeps_complex_harmonic_ritz_pairs) {
  const int n = 400;
  auto mv = [&](const double* v, double* w) {
    for (int i = 0; i < n; ++i) w[i] = (i + 1.0) * v[i];
    for (int p = 0; p < 3; ++p) {
      const double rr = 0.02 * (p + 1), t = 0.7 + 0.3 * p;
      const int i = 2 * p;
      w[i] = rr * (std::cos(t) * v[i] - std::sin(t) * v[i + 1]);
      w[i + 1] = rr * (std::sin(t) * v[i] + std::cos(t) * v[i + 1]);
    }
  };
  auto id = [&](const double* v, double* w) { for (int i = 0; i < n; ++i) w[i] = v[i]; };
  auto dot = [&](const double* p, const double* q) { return plain_dot(p, q, n); };
  int its[2];
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<double> b(n, 1.0), x(n, 0.0), Ax(n);
    GmresDR g;
    g.resize(n, 20, pass == 0 ? 0 : 6);
    g.set_verify(true);
    const GmresResult r = g.solve(mv, id, dot, b.data(), x.data(), 1e-10, 20000, [](int, double, bool) {});
    mv(x.data(), Ax.data());
    double rr = 0;
    for (int i = 0; i < n; ++i) rr += (b[i] - Ax[i]) * (b[i] - Ax[i]);
    const double t = std::sqrt(rr / n);
    FOSC_CHECKF(r.rel_residual <= 1e-10 && std::fabs(t - r.rel_residual) <= 1e-6 * t + 1e-15 &&
                    (pass == 0 || g.deflated_restarts() > 0),
                "GMRES-DR(20, %d): reported %.3e, true %.3e, %d iterations, %d deflated restarts", pass ? 6 : 0,
                r.rel_residual, t, r.iterations, g.deflated_restarts());
    its[pass] = r.iterations;
  }
  FOSC_CHECKF(5 * its[1] < its[0], "GMRES-DR(20, 6) %d iterations, GMRES(20) %d", its[1], its[0]);
}

