// Newton-Krylov: GMRES(m) right-preconditioned by LU-SGS, finite-difference Jacobian-vector
// products. See krylov.hpp and docs/solver.md "Krylov inner solver".
#include "krylov.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

static const int KB = 1024;  // dot-product block (cells); fixed, independent of the thread count

Krylov::Krylov(Solver& s) : S(s), m(s.m) {
  const Config& c = S.cfg;
  const int n = m.ncell;
  n5 = 5 * n;
  double V2 = c.u_inf * c.u_inf + c.v_inf * c.v_inf + c.w_inf * c.w_inf;
  double cinf = std::sqrt(c.gamma * c.p_inf / c.rho_inf);
  double vref = std::max(std::sqrt(V2), cinf);
  double sc[5] = {c.rho_inf, c.rho_inf * vref, c.rho_inf * vref, c.rho_inf * vref, c.rho_inf * vref * vref};
  for (int k = 0; k < 5; ++k) wgt[k] = 1.0 / (sc[k] * sc[k]);
  const int mr = std::max(1, c.gmres_restart);
  V.assign((size_t)(mr + 1) * n5, 0.0);
  H.assign((size_t)(mr + 1) * mr, 0.0);
  cs.assign(mr, 0.0);
  sn.assign(mr, 0.0);
  gv.assign(mr + 1, 0.0);
  y.assign(mr, 0.0);
  R0.resize(n5);
  W0.resize(S.W.size());
  L0.resize(S.lamA.size());
  pt.resize(n);
  Up.resize(n5);
  z.resize(n5);
  w.resize(n5);
  blk.resize((n + KB - 1) / KB);
  jv_order = c.gmres_jv_order;
  par = n >= 20000;  // small vectors: serial (same arithmetic either way)
  dbg = std::getenv("FOSC_KRYLOV_DEBUG") != nullptr;
}

double Krylov::ser_cfl(double cfl_base, double r_ref, double r) const {
  double c = cfl_base;
  if (r > 0 && r_ref > r) c = cfl_base * (r_ref / r);
  return std::min(std::max(c, cfl_base), std::max(cfl_base, S.cfg.gmres_cfl_max));
}

double Krylov::dot(const double* a, const double* b) const {
  const bool par = this->par;
  const int n = m.ncell, nb = (n + KB - 1) / KB;
  double* bs = const_cast<double*>(blk.data());
  const double w0 = wgt[0], w1 = wgt[1], w4 = wgt[4];
#pragma omp parallel for schedule(static) if (par)
  for (int q = 0; q < nb; ++q) {
    double s = 0;
    const int e = std::min(n, (q + 1) * KB);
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

void Krylov::precond(const double* v, double* out) {
  std::swap(S.W, W0);
  std::swap(S.lamA, L0);
  S.lusgs(v, Dp, out);
  if (S.cfg.gmres_precond_sweeps > 1) S.sgs_sweeps(v, Dp, out, S.cfg.gmres_precond_sweeps - 1);
  std::swap(S.W, W0);
  std::swap(S.lamA, L0);
}

void Krylov::matvec(const double* zz, double* out) {
  const bool par = this->par;
  const int N = n5;
  double zr = std::sqrt(dot(zz, zz) / N);
  if (!(zr > 0)) {
#pragma omp parallel for schedule(static) if (par)
    for (int i = 0; i < N; ++i) out[i] = 0.0;
    return;
  }
  const double eps = 1.4901161193847656e-08 * (1.0 + urms) / zr;
  double* up = Up.data();
  const double* ub = Ub;
#pragma omp parallel for schedule(static) if (par)
  for (int i = 0; i < N; ++i) up[i] = ub[i] + eps * zz[i];
  S.residual(up, *frp, cur_order);
  ++n_res;
  const double ie = 1.0 / eps;
  const double* r = S.Res.data();
  const double* r0 = R0.data();
  const double* p = pt.data();
#pragma omp parallel for schedule(static) if (par)
  for (int c = 0; c < N / 5; ++c)
    for (int k = 0; k < 5; ++k) {
      int i = 5 * c + k;
      out[i] = (r[i] - r0[i]) * ie + p[c] * zz[i];
    }
}

int Krylov::solve(const double* U, const Frame& fr, int order, const double* rhs, const double* D, double* dU) {
  const int N = n5;
  const int mr = std::max(1, S.cfg.gmres_restart);
  const int maxit = S.cfg.gmres_max_iter > 0 ? S.cfg.gmres_max_iter : mr;
  const double tol = S.cfg.gmres_tol;
  const bool par = this->par;
  ++n_solves;
  Ub = U;
  frp = &fr;
  Dp = D;
  // base state for the preconditioner (the perturbed evaluations overwrite S.W and S.lamA)
  std::copy(S.W.begin(), S.W.end(), W0.begin());
  std::copy(S.lamA.begin(), S.lamA.end(), L0.begin());
  const bool frozen0 = S.limiter_frozen;
  cur_order = std::min(jv_order, order);  // never J v of a higher order than the residual
  if (cur_order != order) {
    S.residual(U, fr, cur_order);  // base of the differences (limiter recomputed if not frozen)
    ++n_res;
  }
  std::copy(S.Res.begin(), S.Res.end(), R0.begin());
  S.limiter_frozen = true;  // J v of the residual with the limiter of the base state
  urms = std::sqrt(dot(U, U) / N);

#pragma omp parallel for schedule(static) if (par)
  for (int i = 0; i < N; ++i) dU[i] = 0.0;
  const double beta0 = std::sqrt(dot(rhs, rhs));
  last_rel = 0;
  if (!(beta0 > 0)) {
    S.limiter_frozen = frozen0;
    return 0;
  }
  const double target = tol * beta0;
  int it = 0;
  double res = beta0;
  bool first = true;
  while (true) {
    double* v0 = V.data();
    if (first) {
#pragma omp parallel for schedule(static) if (par)
      for (int i = 0; i < N; ++i) v0[i] = rhs[i];
    } else {
      matvec(dU, w.data());
      const double* wp = w.data();
#pragma omp parallel for schedule(static) if (par)
      for (int i = 0; i < N; ++i) v0[i] = rhs[i] - wp[i];
    }
    first = false;
    double beta = std::sqrt(dot(v0, v0));
    res = beta;
    if (beta <= target || it >= maxit) break;
    {
      double ib = 1.0 / beta;
#pragma omp parallel for schedule(static) if (par)
      for (int i = 0; i < N; ++i) v0[i] *= ib;
    }
    std::fill(gv.begin(), gv.end(), 0.0);
    gv[0] = beta;
    int k = 0;  // columns built
    for (int j = 0; j < mr && it < maxit; ++j) {
      ++it;
      double* vj = V.data() + (size_t)j * N;
      double* vn = V.data() + (size_t)(j + 1) * N;
      precond(vj, z.data());
      matvec(z.data(), vn);
      // modified Gram-Schmidt
      for (int i = 0; i <= j; ++i) {
        const double* vi = V.data() + (size_t)i * N;
        double h = dot(vn, vi);
        H[(size_t)i * mr + j] = h;
#pragma omp parallel for schedule(static) if (par)
        for (int q = 0; q < N; ++q) vn[q] -= h * vi[q];
      }
      double hn = std::sqrt(dot(vn, vn));
      H[(size_t)(j + 1) * mr + j] = hn;
      if (hn > 0) {
        double ih = 1.0 / hn;
#pragma omp parallel for schedule(static) if (par)
        for (int q = 0; q < N; ++q) vn[q] *= ih;
      }
      // Givens rotations
      for (int i = 0; i < j; ++i) {
        double a = H[(size_t)i * mr + j], b = H[(size_t)(i + 1) * mr + j];
        H[(size_t)i * mr + j] = cs[i] * a + sn[i] * b;
        H[(size_t)(i + 1) * mr + j] = -sn[i] * a + cs[i] * b;
      }
      double a = H[(size_t)j * mr + j], b = H[(size_t)(j + 1) * mr + j];
      double r = std::hypot(a, b);
      cs[j] = r > 0 ? a / r : 1.0;
      sn[j] = r > 0 ? b / r : 0.0;
      H[(size_t)j * mr + j] = r;
      H[(size_t)(j + 1) * mr + j] = 0.0;
      gv[j + 1] = -sn[j] * gv[j];
      gv[j] = cs[j] * gv[j];
      res = std::fabs(gv[j + 1]);
      k = j + 1;
      if (res <= target || !(hn > 0)) break;
    }
    // y = H^{-1} g, dU += M^{-1} (V y)
    for (int i = k - 1; i >= 0; --i) {
      double s = gv[i];
      for (int l = i + 1; l < k; ++l) s -= H[(size_t)i * mr + l] * y[l];
      double d = H[(size_t)i * mr + i];
      y[i] = d != 0 ? s / d : 0.0;
    }
    double* t = w.data();
#pragma omp parallel for schedule(static) if (par)
    for (int q = 0; q < N; ++q) {
      double s = 0;
      for (int l = 0; l < k; ++l) s += y[l] * V[(size_t)l * N + q];
      t[q] = s;
    }
    precond(t, z.data());
    const double* zp = z.data();
#pragma omp parallel for schedule(static) if (par)
    for (int q = 0; q < N; ++q) dU[q] += zp[q];
    if (res <= target || it >= maxit) break;
  }
  n_iter += it;
  last_rel = res / beta0;
  if (dbg) std::printf("gmres: its %d rel %.3e\n", it, last_rel);
  S.limiter_frozen = frozen0;
  return it;
}
