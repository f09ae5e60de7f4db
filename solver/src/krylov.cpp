// Newton-Krylov: FGMRES right-preconditioned by block ILU(0) of the first-order Jacobian (or
// LU-SGS), finite-difference Jacobian-vector products. See krylov.hpp and docs/solver.md.
#include "krylov.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>

static const int KB = 1024;  // dot-product block (cells); fixed, independent of the thread count

StateDot::StateDot(const Config& c) {
  double V2 = c.u_inf * c.u_inf + c.v_inf * c.v_inf + c.w_inf * c.w_inf;
  double cinf = std::sqrt(c.gamma * c.p_inf / c.rho_inf);
  double vref = std::max(std::sqrt(V2), cinf);
  double sc[5] = {c.rho_inf, c.rho_inf * vref, c.rho_inf * vref, c.rho_inf * vref, c.rho_inf * vref * vref};
  for (int k = 0; k < 5; ++k) w[k] = 1.0 / (sc[k] * sc[k]);
}

double StateDot::operator()(const double* a, const double* b, int ncell) const {
  const bool par = ncell >= 20000;  // small vectors: serial (same arithmetic either way)
  const int nb = (ncell + KB - 1) / KB;
  if ((int)blk.size() < nb) blk.resize(nb);
  double* bs = blk.data();
  const double w0 = w[0], w1 = w[1], w4 = w[4];
#pragma omp parallel for schedule(static) if (par)
  for (int q = 0; q < nb; ++q) {
    double s = 0;
    const int e = std::min(ncell, (q + 1) * KB);
    for (int c = q * KB; c < e; ++c) {
      const double* x = a + 5 * c;
      const double* y_ = b + 5 * c;
      s += w0 * x[0] * y_[0] + w1 * (x[1] * y_[1] + x[2] * y_[2] + x[3] * y_[3]) + w4 * x[4] * y_[4];
    }
    bs[q] = s;
  }
  double s = 0;
  for (int q = 0; q < nb; ++q) s += bs[q];
  return s;
}

FdJacobian::FdJacobian(Solver& s, const StateDot& d) : S(s), dot(d), Up(5 * (size_t)s.m.ncell) {}

void FdJacobian::set_base(const double* u0, const double* r0, const Frame& f, int ord) {
  U0 = u0;
  R0 = r0;
  fr = &f;
  order = ord;
  urms = std::sqrt(dot(u0, u0, S.m.ncell) / (5.0 * S.m.ncell));
}

void FdJacobian::apply(const double* z, double* out, const double* diag) {
  const int N = 5 * S.m.ncell;
  const bool par = S.m.ncell >= 20000;
  const double zr = std::sqrt(dot(z, z, S.m.ncell) / N);
  if (!(zr > 0)) {
#pragma omp parallel for schedule(static) if (par)
    for (int i = 0; i < N; ++i) out[i] = 0.0;
    return;
  }
  const double eps = step * (1.0 + urms) / zr;
  double* up = Up.data();
  const double* ub = U0;
#pragma omp parallel for schedule(static) if (par)
  for (int i = 0; i < N; ++i) up[i] = ub[i] + eps * z[i];
  S.residual(up, *fr, order);
  const double ie = 1.0 / eps;
  const double* r = S.Res.data();
  const double* r0 = R0;
  if (diag) {
#pragma omp parallel for schedule(static) if (par)
    for (int c = 0; c < N / 5; ++c)
      for (int k = 0; k < 5; ++k) {
        const int i = 5 * c + k;
        out[i] = (r[i] - r0[i]) * ie + diag[c] * z[i];
      }
  } else {
#pragma omp parallel for schedule(static) if (par)
    for (int i = 0; i < N; ++i) out[i] = (r[i] - r0[i]) * ie;
  }
}

Krylov::Krylov(Solver& s) : S(s), m(s.m), sd(s.cfg), jac(s, sd) {
  const Config& c = S.cfg;
  const int n = m.ncell;
  n5 = 5 * n;
  gm.resize(n5, std::max(1, c.gmres_restart));
  R0.resize(n5);
  W0.resize(S.W.size());
  L0.resize(S.lamA.size());
  pt.resize(n);
  relax.assign(n, 1.0);
  jv_order = c.gmres_jv_order;
  par = n >= 20000;  // small vectors: serial (same arithmetic either way)
  dbg = std::getenv("FOSC_KRYLOV_DEBUG") != nullptr;
  if (c.gmres_preconditioner == 0) J1.reset(new FirstOrderJacobian(S, c.ilu_single != 0));
}

double Krylov::ser_cfl(double cfl_base, double r_ref, double r, double cfl_max) const {
  if (cfl_max < 0) cfl_max = S.cfg.gmres_cfl_max;
  double c = cfl_base;
  if (r > 0 && r_ref > r) c = cfl_base * (r_ref / r);
  return std::min(std::max(c, cfl_base), std::max(cfl_base, cfl_max));
}

void Krylov::precond(const double* v, double* out) {
  if (J1) {
    J1->apply(v, out);
    return;
  }
  std::swap(S.W, W0);
  std::swap(S.lamA, L0);
  S.lusgs(v, Dp, out);
  if (S.cfg.gmres_precond_sweeps > 1) S.sgs_sweeps(v, Dp, out, S.cfg.gmres_precond_sweeps - 1);
  std::swap(S.W, W0);
  std::swap(S.lamA, L0);
  S.forget_sgs_sums();  // the sums were of W0, L0
}

void Krylov::matvec(const double* zz, double* out) {
  jac.apply(zz, out, pt.data());
  ++n_res;
}

int Krylov::solve(const double* U, const Frame& fr, int order, const double* rhs, const double* D, double* dU) {
  const int N = n5;
  const int mr = std::max(1, S.cfg.gmres_restart);
  const int maxit = S.cfg.gmres_max_iter > 0 ? S.cfg.gmres_max_iter : mr;
  const bool par = this->par;
  ++n_solves;
  Dp = D;
  if (J1) {
    if (since_assembly < 0 || since_assembly + 1 >= S.cfg.jacobian_lag) {
      J1->assemble(U, fr);
      since_assembly = 0;
    } else {
      ++since_assembly;
    }
    J1->factor(pt.data());
  } else {
    // base state for the LU-SGS preconditioner (the perturbed evaluations overwrite S.W, S.lamA)
    std::copy(S.W.begin(), S.W.end(), W0.begin());
    std::copy(S.lamA.begin(), S.lamA.end(), L0.begin());
  }
  const bool frozen0 = S.limiter_frozen;
  cur_order = std::min(jv_order, order);  // never J v of a higher order than the residual
  if (cur_order != order) {
    S.residual(U, fr, cur_order);  // base of the differences (limiter recomputed if not frozen)
    ++n_res;
  }
  std::copy(S.Res.begin(), S.Res.end(), R0.begin());
  S.limiter_frozen = true;  // J v of the residual with the limiter of the base state
  jac.set_base(U, R0.data(), fr, cur_order);
  if (std::getenv("FOSC_KRYLOV_CHECK") && J1) {
    // consistency of the preconditioner's J1 with the finite-difference Jacobian, along rhs
    std::vector<double> a(N), b(N), ps(pt.size(), 0.0);
    std::swap(ps, pt);
    matvec(rhs, a.data());
    std::swap(ps, pt);
    J1->matrix().multiply(rhs, b.data());
    double num = 0, den = 0;
    for (int i = 0; i < N; ++i) { num += (a[i] - b[i]) * (a[i] - b[i]); den += a[i] * a[i]; }
    std::printf("J1 vs FD J along rhs: rel diff %.3e\n", std::sqrt(num / den));
    std::vector<double> z(N), az(N), fz(N);
    J1->apply(rhs, z.data());
    J1->matrix().multiply(z.data(), az.data());
    matvec(z.data(), fz.data());
    double e1 = 0, e2 = 0, rr = 0, big = 0; int ib = 0;
    for (int c = 0; c < N / 5; ++c) {
      double ec = 0;
      for (int k = 0; k < 5; ++k) {
        int i = 5 * c + k;
        double d = az[i] + pt[c] * z[i] - rhs[i];
        e1 += sd.w[k] * d * d; e2 += sd.w[k] * (fz[i] - rhs[i]) * (fz[i] - rhs[i]); rr += sd.w[k] * rhs[i] * rhs[i];
        ec += sd.w[k] * d * d;
      }
      if (ec > big) { big = ec; ib = c; }
    }
    std::printf("ILU: |(pt+J1) M^-1 r - r|/|r| = %.3e, with FD J %.3e; worst cell %d (%.3e of the total) x %.4f %.4f %.4f\n",
                std::sqrt(e1 / rr), std::sqrt(e2 / rr), ib, big / e1, m.xc[3 * ib], m.xc[3 * ib + 1], m.xc[3 * ib + 2]);
    {
      const double* u = U + 5 * ib;
      double pr = (S.g - 1) * (u[4] - 0.5 * (u[1] * u[1] + u[2] * u[2] + u[3] * u[3]) / u[0]);
      double vel = std::sqrt(u[1] * u[1] + u[2] * u[2] + u[3] * u[3]) / u[0];
      int nbf = 0; for (int h = m.hf_start[ib]; h < m.hf_start[ib + 1]; ++h) nbf += m.hf_nb[h] < 0;
      std::printf("  worst: rho/rinf %.3g p/pinf %.3g M %.3g pt %.3e Dall %.3e vol %.3e nbf %d\n", u[0] / S.cfg.rho_inf,
                  pr / S.cfg.p_inf, vel / std::sqrt(S.g * pr / u[0]), pt[ib], S.Dall[ib], m.vol[ib], nbf);
      const auto& M = J1->matrix();
      for (int k = M.row_start[ib]; k < M.row_start[ib + 1]; ++k) {
        double fn = 0; for (int e = 0; e < 25; ++e) fn = std::max(fn, std::fabs(M.block(k)[e]));
        std::printf("   block col %d %s max %.3e\n", M.col[k], M.col[k] == ib ? "(diag)" : "", fn);
      }
    }
  }
#pragma omp parallel for schedule(static) if (par)
  for (int i = 0; i < N; ++i) dU[i] = 0.0;
  fosc::linalg::GmresResult res = gm.solve([this](const double* x, double* y) { matvec(x, y); },
                                           [this](const double* v, double* z) { precond(v, z); },
                                           [this](const double* a, const double* b) { return dot(a, b); }, rhs, dU,
                                           S.cfg.gmres_tol, maxit);
  n_iter += res.iterations;
  last_rel = res.rel_residual;
  if (dbg) std::printf("gmres: its %d rel %.3e (J1: %ld assemblies %.3f s, %ld factorisations %.3f s)\n", res.iterations, last_rel,
                       J1 ? J1->n_assemble : 0L, J1 ? J1->t_assemble : 0.0, J1 ? J1->n_factor : 0L, J1 ? J1->t_factor : 0.0);
  S.limiter_frozen = frozen0;
  under_relax(U, dU);
  return res.iterations;
}

void Krylov::under_relax(const double* U, double* dU) { S.cap_change(U, dU, S.cfg.newton_max_change, relax.data()); }
