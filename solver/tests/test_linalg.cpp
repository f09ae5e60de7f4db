// linalg/: block ILU(0) against a dense reference, thread-count independence, FGMRES on known systems.
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "../src/linalg/block_csr.hpp"
#include "../src/linalg/block_ilu.hpp"
#include "../src/linalg/gmres.hpp"

#include "harness.hpp"


using namespace fosc::linalg;


// A chain of 4 segments S0-S1-S2-S3 of 4 rows each, numbered S0, S2 (colour 0), S1, S3 (colour 1)
// as the mesh numbers its BFS blocks; plus a few chords inside segments so that ILU(0) drops fill.
struct Case {
  std::vector<std::vector<int>> rows;
  std::vector<int> block_start{0, 4, 8, 12, 16}, colour_start{0, 2, 4};
};
static Case chain_case() {
  Case cs;
  const int seg_first[4] = {0, 8, 4, 12};  // row of the first node of S0, S1, S2, S3
  std::vector<int> node_row;
  for (int s = 0; s < 4; ++s)
    for (int k = 0; k < 4; ++k) node_row.push_back(seg_first[s] + k);
  cs.rows.assign(16, {});
  auto edge = [&](int a, int b) { cs.rows[a].push_back(b); cs.rows[b].push_back(a); };
  for (int i = 0; i + 1 < 16; ++i) edge(node_row[i], node_row[i + 1]);
  edge(node_row[0], node_row[2]);   // chords inside S0 and S1: fill-in that ILU(0) drops
  edge(node_row[5], node_row[7]);
  return cs;
}

static void fill_random(BlockCSR<double>& A, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < A.n; ++i)
    for (int k = A.row_start[i]; k < A.row_start[i + 1]; ++k)
      for (int e = 0; e < NB2; ++e) A.block(k)[e] = u(rng) + ((A.col[k] == i && e % 6 == 0) ? 12.0 : 0.0);
}

// dense block ILU(0) with the pattern mask (the textbook IKJ algorithm), factors in place
static void dense_ilu0(const BlockCSR<double>& A, std::vector<double>& D, int n) {
  const int N = NB * n;
  auto at = [&](int r, int c) -> double& { return D[(size_t)r * N + c]; };
  auto mask = [&](int i, int j) { return A.find(i, j) >= 0; };
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < i; ++k) {
      if (!mask(i, k)) continue;
      double inv[NB2];
      for (int a = 0; a < NB; ++a)
        for (int b = 0; b < NB; ++b) inv[NB * a + b] = at(NB * k + a, NB * k + b);
      invert_block(inv);
      double l[NB2];
      for (int a = 0; a < NB; ++a)
        for (int b = 0; b < NB; ++b) {
          double t = 0;
          for (int c = 0; c < NB; ++c) t += at(NB * i + a, NB * k + c) * inv[NB * c + b];
          l[NB * a + b] = t;
        }
      for (int a = 0; a < NB; ++a)
        for (int b = 0; b < NB; ++b) at(NB * i + a, NB * k + b) = l[NB * a + b];
      for (int j = k + 1; j < n; ++j) {
        if (!mask(i, j) || !mask(k, j)) continue;
        for (int a = 0; a < NB; ++a)
          for (int b = 0; b < NB; ++b) {
            double t = 0;
            for (int c = 0; c < NB; ++c) t += l[NB * a + c] * at(NB * k + c, NB * j + b);
            at(NB * i + a, NB * j + b) -= t;
          }
      }
    }
}

// (L U)^{-1} b from the dense factors (unit block-lower L, block-upper U)
static std::vector<double> dense_lu_solve(const std::vector<double>& D, int n, const std::vector<double>& b) {
  const int N = NB * n;
  std::vector<double> y(b);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < i; ++k)
      for (int a = 0; a < NB; ++a)
        for (int c = 0; c < NB; ++c) y[NB * i + a] -= D[(size_t)(NB * i + a) * N + NB * k + c] * y[NB * k + c];
  for (int i = n - 1; i >= 0; --i) {
    double s[NB];
    for (int a = 0; a < NB; ++a) {
      s[a] = y[NB * i + a];
      for (int j = i + 1; j < n; ++j)
        for (int c = 0; c < NB; ++c) s[a] -= D[(size_t)(NB * i + a) * N + NB * j + c] * y[NB * j + c];
    }
    double inv[NB2];
    for (int a = 0; a < NB; ++a)
      for (int c = 0; c < NB; ++c) inv[NB * a + c] = D[(size_t)(NB * i + a) * N + NB * i + c];
    invert_block(inv);
    for (int a = 0; a < NB; ++a) {
      double t = 0;
      for (int c = 0; c < NB; ++c) t += inv[NB * a + c] * s[c];
      y[NB * i + a] = t;
    }
  }
  return y;
}

static std::vector<double> to_dense(const BlockCSR<double>& A, const double* shift) {
  const int N = NB * A.n;
  std::vector<double> D((size_t)N * N, 0.0);
  for (int i = 0; i < A.n; ++i)
    for (int k = A.row_start[i]; k < A.row_start[i + 1]; ++k)
      for (int a = 0; a < NB; ++a)
        for (int b = 0; b < NB; ++b) D[(size_t)(NB * i + a) * N + NB * A.col[k] + b] = A.block(k)[NB * a + b];
  if (shift)
    for (int i = 0; i < A.n; ++i)
      for (int a = 0; a < NB; ++a) D[(size_t)(NB * i + a) * N + NB * i + a] += shift[i];
  return D;
}

static void test_ilu_matches_dense_ilu0() {
  Case cs = chain_case();
  BlockCSR<double> A;
  A.set_pattern(cs.rows);
  fill_random(A, 7);
  std::vector<double> shift(A.n);
  for (int i = 0; i < A.n; ++i) shift[i] = 0.5 + 0.1 * i;
  BlockILU0<double> ilu;
  ilu.setup(A, cs.block_start, cs.colour_start);
  ilu.factor(A, shift.data());
  std::vector<double> D = to_dense(A, shift.data());
  dense_ilu0(A, D, A.n);
  std::vector<double> b(NB * A.n);
  for (size_t i = 0; i < b.size(); ++i) b[i] = std::sin(1.0 + i);
  std::vector<double> ref = dense_lu_solve(D, A.n, b), z(b.size());
  ilu.apply(b.data(), z.data());
  double err = 0, mx = 0;
  for (size_t i = 0; i < b.size(); ++i) { err = std::max(err, std::fabs(z[i] - ref[i])); mx = std::max(mx, std::fabs(ref[i])); }
  FOSC_CHECKF(err <= 1e-12 * mx, "ILU(0) apply differs from the dense ILU(0): %.3e (scale %.3e)", err, mx);
  // the dropped fill-in makes ILU(0) inexact here: it must differ from the exact solve
  std::vector<double> Ad = to_dense(A, shift.data()), x(b.size());
  // exact solve by dense LU with the full pattern
  {
    const int N = NB * A.n;
    std::vector<double> M = Ad;
    std::vector<double> rhs = b;
    for (int c = 0; c < N; ++c) {
      int p = c;
      for (int r = c + 1; r < N; ++r) if (std::fabs(M[(size_t)r * N + c]) > std::fabs(M[(size_t)p * N + c])) p = r;
      for (int k = 0; k < N; ++k) std::swap(M[(size_t)p * N + k], M[(size_t)c * N + k]);
      std::swap(rhs[p], rhs[c]);
      for (int r = c + 1; r < N; ++r) {
        double f = M[(size_t)r * N + c] / M[(size_t)c * N + c];
        for (int k = c; k < N; ++k) M[(size_t)r * N + k] -= f * M[(size_t)c * N + k];
        rhs[r] -= f * rhs[c];
      }
    }
    for (int r = N - 1; r >= 0; --r) {
      double s = rhs[r];
      for (int k = r + 1; k < N; ++k) s -= M[(size_t)r * N + k] * x[k];
      x[r] = s / M[(size_t)r * N + r];
    }
  }
  double dex = 0;
  for (size_t i = 0; i < b.size(); ++i) dex = std::max(dex, std::fabs(z[i] - x[i]));
  FOSC_CHECKF(dex > 1e-8 * mx, "ILU(0) with dropped fill should not be the exact solve (diff %.3e)", dex);
}

static void test_ilu_exact_without_fill() {
  // a pure chain in one block has no fill-in: ILU(0) = LU, apply() solves A z = b exactly
  std::vector<std::vector<int>> rows(10);
  for (int i = 0; i + 1 < 10; ++i) { rows[i].push_back(i + 1); rows[i + 1].push_back(i); }
  BlockCSR<double> A;
  A.set_pattern(rows);
  fill_random(A, 3);
  BlockILU0<double> ilu;
  ilu.setup(A, {0, 10}, {0, 1});
  ilu.factor(A, nullptr);
  std::vector<double> b(50), z(50), Az(50);
  for (int i = 0; i < 50; ++i) b[i] = std::cos(0.3 * i);
  ilu.apply(b.data(), z.data());
  A.multiply(z.data(), Az.data());
  double err = 0;
  for (int i = 0; i < 50; ++i) err = std::max(err, std::fabs(Az[i] - b[i]));
  FOSC_CHECKF(err < 1e-13, "ILU(0) of a fill-free pattern is not exact: |A z - b| = %.3e", err);
}

static void test_ilu_thread_independent_and_float() {
  Case cs = chain_case();
  BlockCSR<double> A;
  A.set_pattern(cs.rows);
  fill_random(A, 11);
  std::vector<double> b(NB * A.n), z1(b.size()), z2(b.size()), zf(b.size());
  for (size_t i = 0; i < b.size(); ++i) b[i] = 1.0 / (1.0 + i);
  BlockILU0<double> ilu;
  ilu.setup(A, cs.block_start, cs.colour_start);
  omp_set_num_threads(1);
  ilu.factor(A, nullptr);
  ilu.apply(b.data(), z1.data());
  omp_set_num_threads(2);
  ilu.factor(A, nullptr);
  ilu.apply(b.data(), z2.data());
  bool same = true;
  for (size_t i = 0; i < b.size(); ++i) same = same && z1[i] == z2[i];
  FOSC_CHECKF(same, "ILU(0) differs between 1 and 2 threads");
  BlockILU0<float> ilf;
  ilf.setup(A, cs.block_start, cs.colour_start);
  ilf.factor(A, nullptr);
  ilf.apply(b.data(), zf.data());
  double err = 0, mx = 0;
  for (size_t i = 0; i < b.size(); ++i) { err = std::max(err, std::fabs(zf[i] - z1[i])); mx = std::max(mx, std::fabs(z1[i])); }
  FOSC_CHECKF(err < 1e-5 * mx, "float ILU(0) is not within single precision of the double one: %.3e", err);
}

static void test_ilu_rejects_coupled_colour() {
  Case cs = chain_case();
  cs.rows[0].push_back(5);  // S0 - S2 (both colour 0)
  cs.rows[5].push_back(0);
  BlockCSR<double> A;
  A.set_pattern(cs.rows);
  BlockILU0<double> ilu;
  bool threw = false;
  try { ilu.setup(A, cs.block_start, cs.colour_start); } catch (const std::invalid_argument&) { threw = true; }
  FOSC_CHECKF(threw, "ILU setup accepted two coupled blocks of one colour");
}

static double plain_dot(const double* a, const double* b, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += a[i] * b[i];
  return s;
}

// y = (tridiag(-1.2, 3, 0.4) + corner e_1 e_n^T) x: non-symmetric, non-normal
static void tridiag_matvec(int n, double corner, const double* x, double* y) {
  for (int i = 0; i < n; ++i) {
    double s = 3.0 * x[i];
    if (i > 0) s += -1.2 * x[i - 1];
    if (i + 1 < n) s += 0.4 * x[i + 1];
    if (i == 0) s += corner * x[n - 1];
    y[i] = s;
  }
}

static void test_gmres_known_system() {
  // A = tridiag(-1.2, 3, 0.4) + 0.5 e_1 e_n^T (n = 60), x* known
  const int n = 60;
  auto matvec = [&](const double* x, double* y) { tridiag_matvec(n, 0.5, x, y); };
  std::vector<double> xs(n), b(n), x(n, 0.0);
  for (int i = 0; i < n; ++i) xs[i] = std::sin(0.2 * i) + 0.1 * i;
  matvec(xs.data(), b.data());
  FGMRES gm;
  gm.resize(n, 15);
  auto id = [&](const double* v, double* z) { for (int i = 0; i < n; ++i) z[i] = v[i]; };
  auto dot = [&](const double* a, const double* c) { return plain_dot(a, c, n); };
  GmresResult r = gm.solve(matvec, id, dot, b.data(), x.data(), 1e-12, 500);
  double err = 0;
  for (int i = 0; i < n; ++i) err = std::max(err, std::fabs(x[i] - xs[i]));
  FOSC_CHECKF(r.rel_residual <= 1e-12 && err < 1e-9, "GMRES(15): rel %.3e, error %.3e after %d iterations", r.rel_residual, err,
        r.iterations);
  // the tracked residual is the true one
  std::vector<double> Ax(n);
  matvec(x.data(), Ax.data());
  double rr = 0, bb = 0;
  for (int i = 0; i < n; ++i) { rr += (b[i] - Ax[i]) * (b[i] - Ax[i]); bb += b[i] * b[i]; }
  FOSC_CHECKF(std::sqrt(rr / bb) < 1e-11, "GMRES: true residual %.3e", std::sqrt(rr / bb));
  // finite termination: full GMRES (restart >= n) on an n = 8 system reaches round-off in <= 8 iterations
  const int m = 8;
  std::vector<double> M(m * m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) M[i * m + j] = (i == j ? 4.0 : 0.0) + std::sin(1.0 + i * 7 + j * 3);
  auto mv8 = [&](const double* xx, double* y) { for (int i = 0; i < m; ++i) { double s = 0; for (int j = 0; j < m; ++j) s += M[i * m + j] * xx[j]; y[i] = s; } };
  std::vector<double> b8(m, 1.0), x8(m, 0.0);
  FGMRES g8;
  g8.resize(m, m);
  auto id8 = [&](const double* v, double* z) { for (int i = 0; i < m; ++i) z[i] = v[i]; };
  auto dot8 = [&](const double* a, const double* c) { return plain_dot(a, c, m); };
  GmresResult r8 = g8.solve(mv8, id8, dot8, b8.data(), x8.data(), 1e-13, 100);
  FOSC_CHECKF(r8.iterations <= m && r8.rel_residual < 1e-12, "full GMRES on 8x8: %d iterations, rel %.3e", r8.iterations,
        r8.rel_residual);
  // with a preconditioner that changes each call (flexible): still converges
  int calls = 0;
  auto varprec = [&](const double* v, double* z) { ++calls; double w = 1.0 / (3.0 + 0.1 * (calls % 3)); for (int i = 0; i < n; ++i) z[i] = w * v[i]; };
  std::fill(x.begin(), x.end(), 0.0);
  GmresResult rv = gm.solve(matvec, varprec, dot, b.data(), x.data(), 1e-10, 500);
  FOSC_CHECKF(rv.rel_residual <= 1e-10, "FGMRES with a varying preconditioner: rel %.3e", rv.rel_residual);
  // not flexible (basis only, M applied once per restart), fixed Jacobi-like M: the same
  // iterates as the flexible form to round-off; the report sees every iteration and the restarts
  auto jac = [&](const double* v, double* z) { for (int i = 0; i < n; ++i) z[i] = v[i] / (3.0 + 0.01 * i); };
  std::vector<double> xf(n, 0.0), xn(n, 0.0);
  GmresResult rf = gm.solve(matvec, jac, dot, b.data(), xf.data(), 1e-11, 500);
  FGMRES gn;
  gn.resize(n, 15, false);
  int reports = 0, restarts = 0;
  double last_true = 1;
  GmresResult rn = gn.solve(matvec, jac, dot, b.data(), xn.data(), 1e-11, 500, [&](int, double rel, bool restart) {
    ++reports;
    if (restart) { ++restarts; last_true = rel; }
  });
  double dx = 0;
  for (int i = 0; i < n; ++i) dx = std::max(dx, std::fabs(xf[i] - xn[i]));
  FOSC_CHECKF(rn.iterations == rf.iterations && dx < 1e-10 && rn.rel_residual <= 1e-11,
              "GMRES (not flexible): %d iterations (flexible %d), |x - x_flexible| %.3e", rn.iterations, rf.iterations, dx);
  FOSC_CHECKF(reports == rn.iterations + restarts && (rn.iterations <= 15 || (restarts > 0 && last_true < 1)),
              "GMRES report: %d calls for %d iterations and %d restarts", reports, rn.iterations, restarts);
}

static void test_gmres_augmented() {
  // 1-D convection-diffusion, n = 200, GMRES(10) with 3 of the 10 directions the previous cycles'
  // corrections (LGMRES), flexible or not: reaches the true residual 1e-9 and the same solution
  // (whether it needs fewer iterations depends on the system; on this one it does not)
  const int n = 200;
  auto matvec = [&](const double* x, double* y) {
    for (int i = 0; i < n; ++i) y[i] = 2.0 * x[i] - (i > 0 ? 1.4 * x[i - 1] : 0.0) - (i + 1 < n ? 0.6 * x[i + 1] : 0.0);
  };
  std::vector<double> b(n), x0;
  for (int i = 0; i < n; ++i) b[i] = 1.0 + std::cos(0.3 * i);
  auto id = [&](const double* v, double* z) { for (int i = 0; i < n; ++i) z[i] = 0.5 * v[i]; };
  auto dot = [&](const double* a, const double* c) { return plain_dot(a, c, n); };
  for (int variant = 0; variant < 3; ++variant) {
    FGMRES gm;
    gm.resize(n, 10, variant != 2, variant == 0 ? 0 : 3);
    std::vector<double> x(n, 0.0), Ax(n);
    GmresResult r = gm.solve(matvec, id, dot, b.data(), x.data(), 1e-10, 5000);
    matvec(x.data(), Ax.data());
    double rr = 0, bb = 0, dx = 0;
    for (int i = 0; i < n; ++i) { rr += (b[i] - Ax[i]) * (b[i] - Ax[i]); bb += b[i] * b[i]; }
    if (variant == 0) x0 = x;
    for (int i = 0; i < n; ++i) dx = std::max(dx, std::fabs(x[i] - x0[i]));
    FOSC_CHECKF(std::sqrt(rr / bb) < 1e-9 && r.rel_residual <= 1e-10 && dx < 1e-6,
                "GMRES variant %d: true residual %.3e after %d iterations, |x - x_gmres| %.3e", variant,
                std::sqrt(rr / bb), r.iterations, dx);
  }
}

FOSC_TEST(block_ilu0_matches_dense_ilu0_with_dropped_fill) { test_ilu_matches_dense_ilu0(); }
FOSC_TEST(block_ilu0_exact_without_fill) { test_ilu_exact_without_fill(); }
FOSC_TEST(block_ilu0_thread_count_independent_and_float_close) { test_ilu_thread_independent_and_float(); }
FOSC_TEST(block_ilu0_rejects_coupled_blocks_of_one_colour) { test_ilu_rejects_coupled_colour(); }
FOSC_TEST(fgmres_solves_known_systems) { test_gmres_known_system(); }
FOSC_TEST(augmented_gmres_reaches_the_solution) { test_gmres_augmented(); }

static void test_gmres_recycled() {
  // one operator, a second right-hand side: with the first solve's kept corrections (recycled)
  // the second still reaches its own true residual, i.e. the kept directions only augment the
  // space and carry nothing of the first solution into the second
  const int n = 200;
  auto matvec = [&](const double* x, double* y) {
    for (int i = 0; i < n; ++i) y[i] = 2.0 * x[i] - (i > 0 ? 1.4 * x[i - 1] : 0.0) - (i + 1 < n ? 0.6 * x[i + 1] : 0.0);
  };
  std::vector<double> b1(n), b2(n);
  for (int i = 0; i < n; ++i) { b1[i] = 1.0 + std::cos(0.3 * i); b2[i] = std::sin(0.05 * i) - 0.3; }
  auto id = [&](const double* v, double* z) { for (int i = 0; i < n; ++i) z[i] = 0.5 * v[i]; };
  auto dot = [&](const double* a, const double* c) { return plain_dot(a, c, n); };
  // (on this system the recycled solve is not faster; on the LFD's modes it is, docs/lfd.md)
  for (int recycle = 0; recycle < 2; ++recycle) {
    FGMRES gm;
    gm.resize(n, 10, false, 3);
    gm.set_recycle(recycle == 1);
    std::vector<double> x(n, 0.0), Ax(n);
    gm.solve(matvec, id, dot, b1.data(), x.data(), 1e-10, 5000);
    std::fill(x.begin(), x.end(), 0.0);
    GmresResult r = gm.solve(matvec, id, dot, b2.data(), x.data(), 1e-10, 5000);
    matvec(x.data(), Ax.data());
    double rr = 0, bb = 0;
    for (int i = 0; i < n; ++i) { rr += (b2[i] - Ax[i]) * (b2[i] - Ax[i]); bb += b2[i] * b2[i]; }
    FOSC_CHECKF(std::sqrt(rr / bb) < 1e-9, "recycle %d: second solve's true residual %.3e after %d iterations", recycle,
                std::sqrt(rr / bb), r.iterations);
  }
}
FOSC_TEST(recycled_gmres_solves_the_next_right_hand_side) { test_gmres_recycled(); }

// Non-flexible GMRES forms x = M^{-1} (V y) at each restart: with an M that is not fixed the
// Givens recurrence then reports a residual that x does not have. Verified, the solve goes on
// until the true residual meets the tolerance (the LFD's case of a nearly linear J v).
static void test_gmres_verified_stops_on_the_true_residual() {
  const int n = 60;
  auto matvec = [&](const double* x, double* y) { tridiag_matvec(n, 0.0, x, y); };
  std::vector<double> b(n);
  for (int i = 0; i < n; ++i) b[i] = std::cos(0.3 * i);
  auto dot = [&](const double* a, const double* c) { return plain_dot(a, c, n); };
  auto true_rel = [&](const std::vector<double>& x) {
    std::vector<double> Ax(n);
    matvec(x.data(), Ax.data());
    double rr = 0;
    for (int i = 0; i < n; ++i) rr += (b[i] - Ax[i]) * (b[i] - Ax[i]);
    return std::sqrt(rr / dot(b.data(), b.data()));
  };
  // non-flexible GMRES(40) from zero with a preconditioner that alternates between two scalings
  auto solve_alternating = [&](bool verify, double tol, int max_iter, std::vector<double>& x) {
    int calls = 0;
    auto varprec = [&](const double* v, double* z) {
      ++calls;
      const double w = 1.0 / (3.0 + 0.3 * (calls % 2));
      for (int i = 0; i < n; ++i) z[i] = w * v[i];
    };
    FGMRES gm;
    gm.resize(n, 40, false);
    gm.set_verify(verify);
    x.assign(n, 0.0);
    return gm.solve(matvec, varprec, dot, b.data(), x.data(), tol, max_iter);
  };
  const double tol = 1e-8;
  double rel[2], truth[2];
  for (int verify = 0; verify < 2; ++verify) {
    std::vector<double> x;
    GmresResult r = solve_alternating(verify == 1, tol, 400, x);
    rel[verify] = r.rel_residual;
    truth[verify] = true_rel(x);
  }
  // unverified: the recurrence says converged, x is not
  FOSC_CHECKF(rel[0] <= tol && truth[0] > 10 * tol, "unverified: recurrence %.3e, true %.3e", rel[0], truth[0]);
  FOSC_CHECKF(rel[1] <= tol && truth[1] <= tol && std::fabs(rel[1] - truth[1]) <= 1e-3 * truth[1] + 1e-15,
              "verified: reported %.3e, true %.3e", rel[1], truth[1]);
  // stopped by max_iter, a verified solve reports the true residual too
  {
    std::vector<double> x;
    GmresResult r = solve_alternating(true, 1e-14, 6, x);
    const double t = true_rel(x);
    FOSC_CHECKF(r.iterations == 6 && std::fabs(r.rel_residual - t) <= 1e-12 * t,
                "verified, max_iter 6: %d iterations, reported %.6e, true %.6e", r.iterations, r.rel_residual, t);
  }
}
FOSC_TEST(verified_gmres_stops_only_on_the_true_residual) { test_gmres_verified_stops_on_the_true_residual(); }
