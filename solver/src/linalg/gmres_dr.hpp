// GMRES with deflated restarting, GMRES-DR(m, k) (R. B. Morgan, "GMRES with deflated restarting",
// SIAM J. Sci. Comput. 24(1), 20-37, 2002), for A x = b with a fixed right preconditioner M:
// x = x0 + M^{-1} (V y), only the Arnoldi basis V of A M^{-1} stored.
// Why: restarted GMRES(m) throws the Krylov space away at each restart, and with it the few
// eigendirections of A M^{-1} near the origin that a cycle of m directions resolves only in
// part; the residual then stalls within every cycle (the LFD's medium-mesh solves at the 600-
// iteration cap with GMRES(60), docs/lfd.md). At a restart GMRES-DR keeps the k harmonic Ritz
// vectors of smallest harmonic Ritz value and the residual: the next cycle starts from a
// (k + 1)-vector orthonormal basis with A M^{-1} V_k = V_{k+1} H_k (Morgan's Theorem 3.1), so the
// slow directions stay in the space, at the price of k of the m directions.
// A complex pair of harmonic Ritz values contributes the real and the imaginary part of its
// vector (the same real span), so a cycle may keep k + 1.
// Verified (set_verify(true)): as FGMRES's (gmres.hpp): the solve ends on the tolerance only once
// the true residual b - A x meets it (a finite-difference A is only nearly linear), and reports it.
// The small dense problems (the least squares of each iteration, the (m x m) harmonic eigenproblem,
// the QR of the kept vectors) are Eigen's. The operator, the preconditioner and the inner product
// are the caller's; vector updates are element-wise, so a deterministic inner product makes the
// solve independent of the thread count.
#pragma once
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <vector>

#include "gmres.hpp"  // GmresResult
#include "vector_ops.hpp"

namespace fosc::linalg {

class GmresDR {
 public:
  // n: vector length; restart: directions per cycle m; deflate: harmonic Ritz vectors kept at a
  // restart (0 = plain restarted GMRES(m); at most m - 2)
  void resize(size_t n, int restart, int deflate) {
    n_ = n;
    m_ = std::max(2, restart);
    k_ = std::max(0, std::min(deflate, m_ - 2));
    V.assign((size_t)(m_ + 2) * n, 0.0);  // the basis and one scratch vector
    z.assign(n, 0.0);
    r.assign(n, 0.0);
  }
  void set_verify(bool on) { verify_ = on; }
  // restarts of the last solve at which the harmonic Ritz vectors were kept
  int deflated_restarts() const { return n_deflated_; }

  // matvec(x, y): y = A x; precond(v, z): z = M^{-1} v; dot(a, b) -> double. x: initial guess in,
  // solution out. Stops at |r| <= tol |b| or after max_iter operator applications.
  // report(int it, double rel, bool true_residual): after every iteration the least-squares
  // estimate of |r| / |b|, and wherever the true residual b - A x is evaluated, that one.
  template <class MatVec, class Precond, class Dot, class Report>
  GmresResult solve(MatVec&& matvec, Precond&& precond, Dot&& dot, const double* b, double* x, double tol,
                    int max_iter, Report&& report) {
    using Eigen::MatrixXd;
    using Eigen::VectorXd;
    const long N = (long)n_;
    const int m = m_;
    GmresResult out;
    n_deflated_ = 0;
    const double bnorm = std::sqrt(dot(b, b));
    if (!(bnorm > 0)) {
      for (long i = 0; i < N; ++i) x[i] = 0.0;
      return out;
    }
    const double target = tol * bnorm;
    bool x_zero = true;
    for (long i = 0; i < N && x_zero; ++i) x_zero = x[i] == 0.0;
    MatrixXd H = MatrixXd::Zero(m + 1, m);  // A M^{-1} V_nc = V_{nc+1} H (leading block)
    VectorXd c = VectorXd::Zero(m + 1);     // the cycle's start residual in the basis: r = V (c - H y)
    VectorXd y;
    int it = 0, j0 = 0;  // j0: columns a deflated restart carries into the cycle
    bool fresh = true;   // the cycle starts from the true residual
    double res = bnorm;
    while (true) {
      if (fresh) {
        true_residual(matvec, b, x, x_zero);
        const double beta = std::sqrt(dot(r.data(), r.data()));
        res = beta;
        if (!x_zero) report(it, beta / bnorm, true);
        if (beta <= target || it >= max_iter) break;
        double* v0 = vec(0);
        copy(N, r.data(), v0);
        scale(N, 1.0 / beta, v0);
        H.setZero();
        c.setZero();
        c(0) = beta;
        j0 = 0;
      }
      int nc = j0;
      double hn = 1.0;
      auto least_squares = [&](int cols) {  // y = argmin |c - H y| over the first cols columns
        y = H.topLeftCorner(cols + 1, cols).householderQr().solve(c.head(cols + 1));
        res = (c.head(cols + 1) - H.topLeftCorner(cols + 1, cols) * y).norm();
      };
      for (int j = j0; j < m && it < max_iter; ++j) {
        ++it;
        precond(vec(j), z.data());
        double* w = vec(j + 1);
        matvec(z.data(), w);
        // modified Gram-Schmidt, once more where it cancelled most of w: the kept vectors are
        // combinations of a whole cycle's, so orthogonality is not left to a single pass
        const double w0 = std::sqrt(dot(w, w));
        for (int pass = 0; pass < 2; ++pass) {
          for (int i = 0; i <= j; ++i) {
            const double h = dot(w, vec(i));
            H(i, j) += h;
            axpy(N, -h, vec(i), w);
          }
          hn = std::sqrt(dot(w, w));
          if (!(hn < 0.1 * w0)) break;
        }
        H(j + 1, j) = hn;
        if (hn > 0) scale(N, 1.0 / hn, w);
        nc = j + 1;
        least_squares(nc);
        report(it, res / bnorm, false);
        if (res <= target || !(hn > 0)) break;
      }
      if (nc == j0) least_squares(nc);  // max_iter reached at the start of a deflated cycle
      // x += M^{-1} (V_nc y)
      combine(y, nc, z.data());
      precond(z.data(), tmp());
      axpy(N, 1.0, tmp(), x);
      x_zero = false;
      const bool stop = res <= target || it >= max_iter || !(hn > 0);
      if (stop || nc < m || k_ == 0) {
        if (stop && !verify_) break;
        fresh = true;  // verified: the true residual decides (at the top); k = 0: plain restart
        continue;
      }
      // deflated restart after a full cycle
      const VectorXd s = c - H * y;  // the least-squares residual, r = V_{m+1} s
      const MatrixXd G = harmonic_ritz_basis(H, m);
      const int kk = (int)G.cols();
      if (kk <= 0) {  // no harmonic Ritz vectors (singular or failed eigenproblem): plain restart
        fresh = true;
        continue;
      }
      MatrixXd P0 = MatrixXd::Zero(m + 1, kk + 1);
      P0.topLeftCorner(m, kk) = G;
      P0.col(kk) = s;
      const MatrixXd P = Eigen::HouseholderQR<MatrixXd>(P0).householderQ() * MatrixXd::Identity(m + 1, kk + 1);
      const MatrixXd Hk = P.transpose() * H * P.topLeftCorner(m, kk);  // (kk + 1) x kk
      const VectorXd ck = P.transpose() * s;
      rotate_basis(P);
      H.setZero();
      H.topLeftCorner(kk + 1, kk) = Hk;
      c.setZero();
      c.head(kk + 1) = ck;
      res = ck.norm();
      j0 = kk;
      fresh = false;
      ++n_deflated_;
    }
    out.iterations = it;
    out.rel_residual = res / bnorm;
    return out;
  }

 private:
  double* vec(int j) { return V.data() + (size_t)j * n_; }
  double* tmp() { return V.data() + (size_t)(m_ + 1) * n_; }  // scratch after the basis

  // r = b - A x (b when x is zero)
  template <class MatVec>
  void true_residual(MatVec&& matvec, const double* b, const double* x, bool x_zero) {
    const long N = (long)n_;
    if (x_zero) {
      copy(N, b, r.data());
      return;
    }
    double* rp = r.data();
    matvec(x, rp);
#pragma omp parallel for schedule(static) if (N > 50000)
    for (long i = 0; i < N; ++i) rp[i] = b[i] - rp[i];
  }
  // out = V_cols y
  void combine(const Eigen::VectorXd& y, int cols, double* out) {
    const long N = (long)n_;
    const double* yp = y.data();
    const size_t nn = n_;
    const double* vp = V.data();
#pragma omp parallel for schedule(static) if (N > 50000)
    for (long q = 0; q < N; ++q) {
      double s = 0;
      for (int l = 0; l < cols; ++l) s += yp[l] * vp[(size_t)l * nn + q];
      out[q] = s;
    }
  }

  // A real basis (m x kk, not orthonormal) of the harmonic Ritz vectors of the cycle's H (m + 1 x m)
  // with the smallest |theta|, at least k_ of them (a complex pair whole); no columns if the
  // harmonic problem is singular or the eigensolver fails.
  // Harmonic Ritz pairs: (F + h^2 F^{-T} e_m e_m^T) g = theta g, F = H(0:m, 0:m), h = H(m, m-1).
  Eigen::MatrixXd harmonic_ritz_basis(const Eigen::MatrixXd& H, int m) const {
    using Eigen::MatrixXd;
    using Eigen::VectorXd;
    const MatrixXd F = H.topRows(m);
    Eigen::FullPivLU<MatrixXd> lu(F.transpose());
    if (!lu.isInvertible()) return MatrixXd(m, 0);
    VectorXd em = VectorXd::Zero(m);
    em(m - 1) = 1.0;
    const VectorXd f = lu.solve(em);
    MatrixXd Hh = F;
    Hh.col(m - 1) += H(m, m - 1) * H(m, m - 1) * f;
    Eigen::EigenSolver<MatrixXd> es(Hh);
    if (es.info() != Eigen::Success) return MatrixXd(m, 0);
    const Eigen::VectorXcd ev = es.eigenvalues();
    const Eigen::MatrixXcd EV = es.eigenvectors();
    std::vector<int> order(m);
    for (int i = 0; i < m; ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return std::abs(ev(a)) < std::abs(ev(b)); });
    MatrixXd G(m, std::min(m - 1, k_ + 1));
    int cols = 0;
    for (int idx : order) {
      if (cols >= k_) break;
      if (ev(idx).imag() < 0) continue;  // its conjugate's real and imaginary parts span it
      if (ev(idx).imag() == 0) {
        G.col(cols++) = EV.col(idx).real();
      } else {
        if (cols + 2 > G.cols()) break;
        G.col(cols++) = EV.col(idx).real();
        G.col(cols++) = EV.col(idx).imag();
      }
    }
    G.conservativeResize(m, cols);
    return G;
  }

  // V_{0..kk} <- V_{0..m} P, element by element in place (each element's m + 1 values read first)
  void rotate_basis(const Eigen::MatrixXd& P) {
    const long N = (long)n_;
    const int rows = (int)P.rows(), cols = (int)P.cols();
    const size_t nn = n_;
    double* vp = V.data();
#pragma omp parallel if (N > 50000)
    {
      std::vector<double> buf(rows);
#pragma omp for schedule(static)
      for (long q = 0; q < N; ++q) {
        for (int i = 0; i < rows; ++i) buf[i] = vp[(size_t)i * nn + q];
        for (int l = 0; l < cols; ++l) {
          double s = 0;
          for (int i = 0; i < rows; ++i) s += buf[i] * P(i, l);
          vp[(size_t)l * nn + q] = s;
        }
      }
    }
  }

  bool verify_ = false;
  int n_deflated_ = 0;
  size_t n_ = 0;
  int m_ = 2, k_ = 0;
  std::vector<double> V, z, r;
};

}  // namespace fosc::linalg
