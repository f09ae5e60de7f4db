// Restarted flexible GMRES (FGMRES(m), Saad 1993) for A x = b with right preconditioning
// x = M^{-1} u. Flexible: the preconditioned directions are kept, so M may change from one
// iteration to the next (e.g. an inner iterative solve); with a fixed M it is GMRES.
// Not flexible (resize(..., false)): M must be fixed; only the Krylov basis V is stored and the
// update is M^{-1} (V y), one more preconditioner application per restart for half the memory
// (the LFD's 2x2-block system on large meshes).
// Recycled (set_recycle(true)): a solve starts with the corrections the previous solve kept, for a
// sequence of systems with one operator and several right-hand sides (the LFD's modes).
// Augmented (resize(..., augment = k), LGMRES(m - k, k) of Baker, Jessup & Manteuffel 2005): after
// the first cycle the last k of the m directions of a cycle are the corrections of the k cycles
// before (normalised) instead of M^{-1} v_j; restarted GMRES loses the slow components at each
// restart and stalls, the kept corrections carry them over (measured on the LFD, docs/lfd.md).
// Verified (set_verify(true)): the solve ends on the tolerance only once the true residual
// b - A x meets it, not the Givens recurrence alone: where A is only nearly linear (a
// finite-difference J v) or M only nearly fixed, the two part (the LFD with a coarse-grid
// correction in its preconditioner: recurrence 1e-4, true residual 5e-4, docs/lfd.md), and the
// solve then goes on from x. The solve then always ends on a true residual (also at max_iter),
// which is what rel_residual reports: one operator application per solve more than unverified.
// The operator, the preconditioner and the inner product are the caller's (the fosc
// Newton-Krylov solver uses finite-difference J v, block ILU(0) and a scaled, block-summed
// inner product); vector updates are element-wise, so a deterministic inner product makes the
// whole solve independent of the thread count.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "vector_ops.hpp"

namespace fosc::linalg {

struct GmresResult {
  int iterations = 0;     // operator applications inside the Arnoldi loops
  double rel_residual = 0;  // |b - A x| / |b|: the true one if verified, else as tracked by the
                            // Givens rotations
};

class FGMRES {
 public:
  // n: vector length; restart: directions per cycle m; flexible: keep M^{-1} v_j (M may vary);
  // augment: previous cycles' corrections among the m directions (< m)
  void resize(size_t n, int restart, bool flexible = true, int augment = 0) {
    n_ = n;
    m_ = std::max(1, restart);
    flexible_ = flexible;
    k_ = std::max(0, std::min(augment, m_ - 1));
    A_.assign((size_t)k_ * n, 0.0);
    d_.assign(k_ > 0 ? n : 0, 0.0);
    V.assign((size_t)(m_ + 1) * n, 0.0);
    Z.assign((size_t)(flexible ? m_ : 1) * n, 0.0);
    H.assign((size_t)(m_ + 1) * m_, 0.0);
    cs.assign(m_, 0.0);
    sn.assign(m_, 0.0);
    g.assign(m_ + 1, 0.0);
    y.assign(m_, 0.0);
    r.assign(n, 0.0);
  }

  // recycle: the next solve starts with the kept corrections of this one (same operator, other b)
  void set_recycle(bool on) { recycle_ = on; }
  // verify: stop on the tolerance only when the true residual meets it, and report the true one
  void set_verify(bool on) { verify_ = on; }

  // matvec(const double* x, double* y): y = A x; precond(const double* v, double* z): z = M^{-1} v;
  // dot(const double* a, const double* b) -> double. x: initial guess in, solution out.
  // Stops at |r| <= tol |b| or after max_iter operator applications.
  // report(int it, double rel, bool restart): after every iteration the recurrence estimate of
  // |r| / |b|, and at each restart the true one (r = b - A x evaluated).
  template <class MatVec, class Precond, class Dot>
  GmresResult solve(MatVec&& matvec, Precond&& precond, Dot&& dot, const double* b, double* x, double tol,
                    int max_iter) {
    return solve(matvec, precond, dot, b, x, tol, max_iter, [](int, double, bool) {});
  }
  template <class MatVec, class Precond, class Dot, class Report>
  GmresResult solve(MatVec&& matvec, Precond&& precond, Dot&& dot, const double* b, double* x, double tol,
                    int max_iter, Report&& report) {
    const long N = (long)n_;
    GmresResult out;
    const double bnorm = std::sqrt(dot(b, b));
    if (!(bnorm > 0)) {
      axpby(N, 0.0, x, 0.0, x);
      return out;
    }
    const double target = tol * bnorm;
    int it = 0, n_aug = 0, newest = -1;  // corrections kept so far; A_ slot of the newest
    if (recycle_) { n_aug = n_aug_; newest = newest_; }
    double res = bnorm;
    bool x_zero = true;
    for (long i = 0; i < N && x_zero; ++i) x_zero = x[i] == 0.0;
    while (true) {
      double* v0 = V.data();
      if (x_zero) {
        copy(N, b, v0);
      } else {
        matvec(x, r.data());
        const double* rp = r.data();
#pragma omp parallel for schedule(static) if (N > 50000)
        for (long i = 0; i < N; ++i) v0[i] = b[i] - rp[i];
      }
      double beta = std::sqrt(dot(v0, v0));
      res = beta;
      if (!x_zero) report(it, beta / bnorm, true);
      if (beta <= target || it >= max_iter) break;
      axpby(N, 0.0, v0, 1.0 / beta, v0);
      std::fill(g.begin(), g.end(), 0.0);
      g[0] = beta;
      int k = 0;
      const int na = std::min(n_aug, k_), mk = m_ - na;  // Krylov directions, then na corrections
      for (int j = 0; j < m_ && it < max_iter; ++j) {
        ++it;
        double* vj = V.data() + (size_t)j * n_;
        double* w = V.data() + (size_t)(j + 1) * n_;
        double* zj;
        if (j < mk) {
          zj = Z.data() + (flexible_ ? (size_t)j * n_ : 0);
          precond(vj, zj);
        } else {  // the (j - mk)-th newest correction
          zj = A_.data() + (size_t)((newest - (j - mk) + k_) % k_) * n_;
          if (flexible_) copy(N, zj, Z.data() + (size_t)j * n_);
        }
        matvec(zj, w);
        for (int i = 0; i <= j; ++i) {  // modified Gram-Schmidt
          const double* vi = V.data() + (size_t)i * n_;
          double h = dot(w, vi);
          H[(size_t)i * m_ + j] = h;
          axpby(N, -h, vi, 1.0, w);
        }
        double hn = std::sqrt(dot(w, w));
        H[(size_t)(j + 1) * m_ + j] = hn;
        if (hn > 0) axpby(N, 0.0, w, 1.0 / hn, w);
        for (int i = 0; i < j; ++i) {
          double a = H[(size_t)i * m_ + j], c = H[(size_t)(i + 1) * m_ + j];
          H[(size_t)i * m_ + j] = cs[i] * a + sn[i] * c;
          H[(size_t)(i + 1) * m_ + j] = -sn[i] * a + cs[i] * c;
        }
        double a = H[(size_t)j * m_ + j], c = H[(size_t)(j + 1) * m_ + j];
        double rr = std::hypot(a, c);
        cs[j] = rr > 0 ? a / rr : 1.0;
        sn[j] = rr > 0 ? c / rr : 0.0;
        H[(size_t)j * m_ + j] = rr;
        H[(size_t)(j + 1) * m_ + j] = 0.0;
        g[j + 1] = -sn[j] * g[j];
        g[j] = cs[j] * g[j];
        res = std::fabs(g[j + 1]);
        k = j + 1;
        report(it, res / bnorm, false);
        if (res <= target || !(hn > 0)) break;
      }
      for (int i = k - 1; i >= 0; --i) {  // y = H^{-1} g
        double s = g[i];
        for (int l = i + 1; l < k; ++l) s -= H[(size_t)i * m_ + l] * y[l];
        double d = H[(size_t)i * m_ + i];
        y[i] = d != 0 ? s / d : 0.0;
      }
      const size_t nn = n_;
      const double* yp = y.data();
      if (flexible_ && k_ == 0) {
        const double* zp = Z.data();
#pragma omp parallel for schedule(static) if (N > 50000)
        for (long q = 0; q < N; ++q) {
          double s = x[q];
          for (int l = 0; l < k; ++l) s += yp[l] * zp[(size_t)l * nn + q];
          x[q] = s;
        }
      } else {  // the correction d = Z y (not flexible: M^{-1} (V y) over the Krylov part + the kept ones)
        double* dp = k_ > 0 ? d_.data() : Z.data();
        const int kk = std::min(k, mk);
        if (flexible_) {
          const double* zp = Z.data();
#pragma omp parallel for schedule(static) if (N > 50000)
          for (long q = 0; q < N; ++q) {
            double s = 0;
            for (int l = 0; l < k; ++l) s += yp[l] * zp[(size_t)l * nn + q];
            dp[q] = s;
          }
        } else {
          const double* vp = V.data();
          double* rp = r.data();
#pragma omp parallel for schedule(static) if (N > 50000)
          for (long q = 0; q < N; ++q) {
            double s = 0;
            for (int l = 0; l < kk; ++l) s += yp[l] * vp[(size_t)l * nn + q];
            rp[q] = s;
          }
          precond(rp, dp);
          for (int l = kk; l < k; ++l)
            axpby(N, yp[l], A_.data() + (size_t)((newest - (l - mk) + k_) % k_) * n_, 1.0, dp);
        }
        axpby(N, 1.0, dp, 1.0, x);
        const double dn = k_ > 0 ? std::sqrt(dot(dp, dp)) : 0.0;
        if (dn > 0) {  // keep the normalised correction, in the slot of the oldest
          newest = (newest + 1) % k_;
          axpby(N, 1.0 / dn, dp, 0.0, A_.data() + (size_t)newest * n_);
          ++n_aug;
        }
      }
      x_zero = false;
      // verified: always back to the top, which evaluates the true residual and stops there
      if (!verify_ && (res <= target || it >= max_iter)) break;
    }
    out.iterations = it;
    out.rel_residual = res / bnorm;
    n_aug_ = n_aug;
    newest_ = newest;
    return out;
  }

 private:
  bool recycle_ = false, verify_ = false;
  int n_aug_ = 0, newest_ = -1;
  size_t n_ = 0;
  int m_ = 1, k_ = 0;
  bool flexible_ = true;
  std::vector<double> A_, d_;  // kept corrections (k_ slots, a ring), the current one
  std::vector<double> V, Z, H, cs, sn, g, y, r;
};

}  // namespace fosc::linalg
