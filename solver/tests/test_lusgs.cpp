// The LU-SGS sweeps (lusgs.cpp): the sweeps that reuse each pass's half of the off-diagonal sum
// against plain symmetric Gauss-Seidel written out here, and the solution they converge to against
// the linear system itself.
#include <algorithm>

#include "harness.hpp"
#include "numerics.hpp"

namespace {

// a box case with a non-uniform state on a moving frame: every face's Jacobian different
struct SweepCase {
  unit::Case c = unit::box_case(4, 0.25);
  Solver S{c.mesh, c.cfg};
  int n = c.mesh.ncell;
  std::vector<double> U, D, rhs;
  Frame fr;
  SweepCase() {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    U.resize(5 * (size_t)n);
    for (int i = 0; i < n; ++i) {
      double W[5];
      unit::random_state(rng, 150.0, W);
      unit::conservative(W, c.cfg.gamma, &U[5 * (size_t)i]);
    }
    const double d[3] = {0.01, 0, -0.02}, v[3] = {20.0, 0.0, -35.0};
    fr = make_frame(0.1, 30.0, d, v);
    S.residual(U.data(), fr, 1);
    // the dual-time diagonal: 0.5 sum lambda A (the Rusanov split) plus a physical-step term
    D.resize(n);
    for (int i = 0; i < n; ++i) D[i] = 0.5 * S.Dsum[i] + 0.2 * S.Dall[i];
    rhs.resize(5 * (size_t)n);
    for (auto& r : rhs) r = u(rng);
    S.prepare_wall_diag(D.data(), 0.5);
  }
  // the off-diagonal product of cell c, sum_j 0.5 (A dF_j - lambda A dU_j), all interior neighbours
  void offdiag(int c, const double* dU, double* s) const {
    for (int k = 0; k < 5; ++k) s[k] = 0;
    const Mesh& m = c_mesh();
    for (int h = m.hf_start[c]; h < m.hf_start[c + 1]; ++h) {
      const int j = m.hf_nb[h];
      if (j < 0) continue;
      const int f = m.hf_face[h];
      const double sg = j < c ? -1.0 : 1.0;
      const double nn[3] = {sg * S.nI[3 * f], sg * S.nI[3 * f + 1], sg * S.nI[3 * f + 2]};
      double dF[5];
      fosc::jac_vec(&S.W[5 * (size_t)j], nn, sg * S.vnf[f], S.g, dU + 5 * j, dF);
      for (int k = 0; k < 5; ++k) s[k] += 0.5 * (m.fA[f] * dF[k] - S.lamA[f] * dU[5 * j + k]);
    }
  }
  const Mesh& c_mesh() const { return c.mesh; }
  // plain symmetric Gauss-Seidel: every relaxation sums over all its neighbours
  void plain_sweeps(std::vector<double>& dU, int nsweep) const {
    auto relax = [&](int i) {
      double s[5];
      offdiag(i, dU.data(), s);
      for (int k = 0; k < 5; ++k) dU[5 * i + k] = (rhs[5 * i + k] - s[k]) / D[i];
    };
    for (int sw = 0; sw < nsweep; ++sw) {
      for (int i = 0; i < n; ++i) relax(i);
      for (int i = n - 1; i >= 0; --i) relax(i);
    }
  }
};

double max_rel_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double num = 0, den = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    num = std::max(num, std::fabs(a[i] - b[i]));
    den = std::max(den, std::fabs(b[i]));
  }
  return num / den;
}

}  // namespace

FOSC_TEST(sgs_sweeps_with_half_sums_equal_plain_symmetric_gauss_seidel) {
  // the cells are numbered so that the colour-parallel forward pass relaxes them in index order
  // (ordering.cpp); the sweeps that reuse half of each sum must then be plain Gauss-Seidel
  SweepCase t;
  FOSC_CHECK(t.S.wlist.empty(), "the box case has no wall cells (every marker a far field)");
  std::vector<double> dU(5 * (size_t)t.n, 0.0), ref;
  t.S.lusgs(t.rhs.data(), t.D.data(), dU.data());
  ref = dU;
  t.S.sgs_sweeps(t.rhs.data(), t.D.data(), dU.data(), 3);  // sums carried over from lusgs()
  t.plain_sweeps(ref, 3);
  FOSC_CHECK_LE(max_rel_diff(dU, ref), 1e-12, "sgs_sweeps after lusgs against plain Gauss-Seidel");
  // one sweep at a time, each call continuing from the sums the one before left
  std::vector<double> dU1(5 * (size_t)t.n, 0.0);
  t.S.lusgs(t.rhs.data(), t.D.data(), dU1.data());
  for (int i = 0; i < 3; ++i) t.S.sgs_sweeps(t.rhs.data(), t.D.data(), dU1.data(), 1);
  FOSC_CHECK_LE(max_rel_diff(dU1, ref), 1e-12, "three single sweeps against plain Gauss-Seidel");
  // sums kept from before a new residual evaluation are stale: recomputed, not reused
  // (the same arrays as the call before, so only the new evaluation tells them apart)
  std::vector<double> ref2 = dU1;
  std::vector<double> U2 = t.U;
  for (size_t i = 0; i < U2.size(); i += 5) U2[i + 4] *= 1.05;
  t.S.residual(U2.data(), t.fr, 1);
  t.S.sgs_sweeps(t.rhs.data(), t.D.data(), dU1.data(), 2);
  t.plain_sweeps(ref2, 2);
  FOSC_CHECK_LE(max_rel_diff(dU1, ref2), 1e-12, "sweeps after a new residual against plain Gauss-Seidel");
}

FOSC_TEST(sgs_sweeps_converge_to_the_solution_of_the_split_system) {
  // (D + O) dU = rhs: diagonally dominant here, so Gauss-Seidel converges; its residual after 40
  // sweeps pins that the sweeps solve that system, not only agree with another sweep
  SweepCase t;
  std::vector<double> dU(5 * (size_t)t.n, 0.0);
  t.S.lusgs(t.rhs.data(), t.D.data(), dU.data());
  t.S.sgs_sweeps(t.rhs.data(), t.D.data(), dU.data(), 40);
  double num = 0, den = 0;
  for (int i = 0; i < t.n; ++i) {
    double s[5];
    t.offdiag(i, dU.data(), s);
    for (int k = 0; k < 5; ++k) {
      num = std::max(num, std::fabs(t.D[i] * dU[5 * i + k] + s[k] - t.rhs[5 * i + k]));
      den = std::max(den, std::fabs(t.rhs[5 * i + k]));
    }
  }
  FOSC_CHECK_LE(num / den, 1e-10, "relative residual of (D + O) dU = rhs after 40 symmetric sweeps");
}
