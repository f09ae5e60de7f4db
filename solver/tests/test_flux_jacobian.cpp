// flux_jacobian.hpp against central finite differences of the fluxes and ghost states that the
// residual uses (numerics.hpp). Where a Jacobian is exact the tolerance is the finite-difference
// error (~1e-7 relative); the frozen-|A~| Roe Jacobian is exact only at U_L = U_R, and elsewhere its
// error must shrink in proportion to |U_R - U_L|.
#include <cmath>
#include <cstdio>

#include "../src/flux_jacobian.hpp"

#include "harness.hpp"


using namespace fosc;


static const double g = 1.4;
static const double nrm0[3] = {0.48, -0.6, 0.64};  // unit normal
static const double vn0 = 37.0;                   // moving face

// primitive states: rho, u, v, w, p (SI-like magnitudes as in the ANF case)
static const double WA[5] = {1.2, 520.0, 30.0, -40.0, 1.0e5};
static const double WB[5] = {0.9, 300.0, -80.0, 60.0, 0.6e5};

static void to_cons(const double* W, double* U) { prim_to_cons(W, g, U); }

// relative max-norm difference of two 5x5 matrices, scaled per column by the column's magnitude
static double rel_err(const double* A, const double* B) {
  double e = 0;
  for (int c = 0; c < 5; ++c) {
    double s = 1e-300;
    for (int r = 0; r < 5; ++r) s = std::max(s, std::max(std::fabs(A[5 * r + c]), std::fabs(B[5 * r + c])));
    for (int r = 0; r < 5; ++r) e = std::max(e, std::fabs(A[5 * r + c] - B[5 * r + c]) / s);
  }
  return e;
}

// central differences of f: U (conservative, 5) -> 5 values
template <class F>
static void fd_jacobian(F&& f, const double* U, double* J) {
  for (int c = 0; c < 5; ++c) {
    double up[5], um[5], fp[5], fm[5];
    for (int k = 0; k < 5; ++k) up[k] = um[k] = U[k];
    double h = 1e-6 * (std::fabs(U[c]) + 1e-3 * std::fabs(U[4]) / 500.0);
    up[c] += h;
    um[c] -= h;
    f(up, fp);
    f(um, fm);
    for (int r = 0; r < 5; ++r) J[5 * r + c] = (fp[r] - fm[r]) / (2 * h);
  }
}

static void test_ale_flux_jacobian() {
  double U[5], A[25], Afd[25];
  to_cons(WA, U);
  double W[5];
  cons_to_prim(U, g, W);
  ale_flux_jacobian(W, nrm0, vn0, g, A);
  fd_jacobian([](const double* u, double* F) { double w[5]; cons_to_prim(u, g, w); flux_ale(w, nrm0, vn0, 1.0 / (g - 1), F); }, U, Afd);
  double e = rel_err(A, Afd);
  FOSC_CHECKF(e < 1e-6, "ALE flux Jacobian vs finite differences: %.3e", e);
}

static void roe_of_cons(const double* uL, const double* uR, double* F) {
  double wl[5], wr[5], lam;
  cons_to_prim(uL, g, wl);
  cons_to_prim(uR, g, wr);
  roe(wl, wr, nrm0, vn0, g, F, lam);
}

static void test_roe_jacobian_exact_at_equal_states() {
  for (const double* W : {WA, WB}) {
    double U[5], JL[25], JR[25], fL[25], fR[25];
    to_cons(W, U);
    roe_flux_jacobian(W, W, nrm0, vn0, g, JL, JR);
    fd_jacobian([&](const double* u, double* F) { roe_of_cons(u, U, F); }, U, fL);
    fd_jacobian([&](const double* u, double* F) { roe_of_cons(U, u, F); }, U, fR);
    double eL = rel_err(JL, fL), eR = rel_err(JR, fR);
    FOSC_CHECKF(eL < 1e-5 && eR < 1e-5, "Roe Jacobian at U_L = U_R vs finite differences: L %.3e R %.3e", eL, eR);
  }
  // a face with |q| near c (the entropy fix is active on one acoustic wave)
  double W[5] = {1.0, 340.0, 0.0, 0.0, 1.0e5};
  const double n[3] = {1.0, 0.0, 0.0};
  double c = std::sqrt(g * W[4] / W[0]);
  W[1] = c * 1.02;  // |q - c| = 0.02 c < delta = 0.1 (|q| + c)
  double U[5], JL[25], JR[25], fL[25];
  to_cons(W, U);
  roe_flux_jacobian(W, W, n, 0.0, g, JL, JR);
  fd_jacobian([&](const double* u, double* F) {
    double wl[5], wr[5], lam;
    cons_to_prim(u, g, wl);
    cons_to_prim(U, g, wr);
    roe(wl, wr, n, 0.0, g, F, lam);
  }, U, fL);
  double e = rel_err(JL, fL);
  FOSC_CHECKF(e < 1e-5, "Roe Jacobian with the entropy fix active vs finite differences: %.3e", e);
}

static void test_roe_dissipation_matches_roe_flux() {
  // 1/2 (F_L + F_R - |A~| (U_R - U_L)) must be fosc::roe exactly (Roe identities), any states
  double UL[5], UR[5], Ab[25], FL[5], FR[5], F[5], lam;
  to_cons(WA, UL);
  to_cons(WB, UR);
  roe_abs_jacobian(WA, WB, nrm0, vn0, g, Ab);
  flux_ale(WA, nrm0, vn0, 1.0 / (g - 1), FL);
  flux_ale(WB, nrm0, vn0, 1.0 / (g - 1), FR);
  roe(WA, WB, nrm0, vn0, g, F, lam);
  double e = 0, s = 0;
  for (int r = 0; r < 5; ++r) {
    double d = 0;
    for (int c = 0; c < 5; ++c) d += Ab[5 * r + c] * (UR[c] - UL[c]);
    double F2 = 0.5 * (FL[r] + FR[r] - d);
    e = std::max(e, std::fabs(F2 - F[r]));
    s = std::max(s, std::fabs(F[r]));
  }
  FOSC_CHECKF(e < 1e-12 * s, "frozen |A~| (U_R - U_L) differs from fosc::roe's dissipation: %.3e of %.3e", e, s);
}

static void test_roe_jacobian_error_shrinks_with_jump() {
  // away from U_L = U_R the neglected d|A~|/dU (U_R - U_L) is first order in the jump
  double errs[2];
  for (int t = 0; t < 2; ++t) {
    double eps = t == 0 ? 1e-2 : 1e-3;
    double WR[5];
    for (int k = 0; k < 5; ++k) WR[k] = WA[k] * (1.0 + eps * (k % 2 ? 1.0 : -0.7));
    double UL[5], UR[5], JL[25], JR[25], fL[25];
    to_cons(WA, UL);
    to_cons(WR, UR);
    roe_flux_jacobian(WA, WR, nrm0, vn0, g, JL, JR);
    fd_jacobian([&](const double* u, double* F) { roe_of_cons(u, UR, F); }, UL, fL);
    errs[t] = rel_err(JL, fL);
  }
  FOSC_CHECKF(errs[1] < 0.2 * errs[0] && errs[0] < 0.1, "frozen-|A~| error does not shrink with the jump: %.3e -> %.3e", errs[0],
        errs[1]);
}

static const double Winf[5] = {1.2, 680.0, 0.0, 0.0, 1.0e5};  // M ~ 2 free stream

static void ghost_of_cons(int bc, const double* n, double vn, const double* u, double* out) {
  double w[5], wr[5];
  cons_to_prim(u, g, w);
  if (bc == BC_WALL || bc == BC_SYMMETRY) mirror_ghost(w, n, vn, wr);
  else if (bc == BC_FARFIELD) farfield_ghost(w, n, vn, Winf, g, wr);
  else for (int k = 0; k < 5; ++k) wr[k] = w[k];
  prim_to_cons(wr, g, out);
}

static void test_ghost_jacobians() {
  struct C { int bc; double n[3]; double vn; double W[5]; const char* what; };
  const double c0 = std::sqrt(g * 1e5 / 1.2);
  C cases[] = {
      {BC_WALL, {0.48, -0.6, 0.64}, 12.0, {1.2, 300.0, 40.0, -20.0, 1e5}, "moving wall"},
      {BC_SYMMETRY, {0.0, 1.0, 0.0}, 0.0, {1.1, 500.0, 3.0, 10.0, 0.9e5}, "symmetry"},
      {BC_FARFIELD, {-0.6, 0.8, 0.0}, 5.0, {1.2, 100.0, 0.4 * c0, 0.0, 1e5}, "far field, subsonic inflow"},
      {BC_FARFIELD, {0.0, 1.0, 0.0}, 0.0, {1.1, 600.0, 0.3 * c0, 5.0, 0.9e5}, "far field, subsonic outflow"},
      {BC_FARFIELD, {1.0, 0.0, 0.0}, 0.0, {1.1, 700.0, 3.0, 5.0, 0.9e5}, "far field, supersonic outflow"},
      {BC_FARFIELD, {-1.0, 0.0, 0.0}, 0.0, {1.1, 700.0, 3.0, 5.0, 0.9e5}, "far field, supersonic inflow"},
      {BC_OUTFLOW, {1.0, 0.0, 0.0}, 0.0, {1.1, 700.0, 3.0, 5.0, 0.9e5}, "outflow"},
  };
  for (const C& cs : cases) {
    double U[5], WR[5], dG[25], fd[25];
    to_cons(cs.W, U);
    ghost_jacobian(cs.bc, U, cs.n, cs.vn, Winf, g, WR, dG);
    fd_jacobian([&](const double* u, double* out) { ghost_of_cons(cs.bc, cs.n, cs.vn, u, out); }, U, fd);
    double e = rel_err(dG, fd);
    FOSC_CHECKF(e < 1e-5, "ghost Jacobian, %s: %.3e", cs.what, e);
    double Wc[5];
    ghost_of_cons(cs.bc, cs.n, cs.vn, U, Wc);
    double wr2[5];
    cons_to_prim(Wc, g, wr2);
    for (int k = 0; k < 5; ++k) FOSC_CHECKF(std::fabs(WR[k] - wr2[k]) <= 1e-12 * std::fabs(wr2[k]) + 1e-12, "ghost state, %s", cs.what);
  }
}

static void test_boundary_face_jacobian() {
  // d/dU_L F(U_L, G(U_L)) at states where the ghost equals the interior state (wall: no relative
  // normal velocity; far field: free stream; outflow), where the frozen-|A~| Jacobian is exact
  struct C { int bc; double n[3]; double vn; double W[5]; const char* what; };
  C cases[] = {
      {BC_WALL, {0.6, 0.0, 0.8}, 20.0, {1.2, 20.0 * 0.6 + 80.0 * 0.8, 30.0, 20.0 * 0.8 - 80.0 * 0.6, 1e5}, "moving wall"},
      // n.u_inf / c_inf = 0.2: subsonic outflow (at n.u_inf = 0 the ghost switches branch: a kink)
      {BC_FARFIELD, {0.1, 0.6, std::sqrt(0.63)}, 0.0, {1.2, 680.0, 0.0, 0.0, 1e5}, "far field at the free stream"},
      {BC_OUTFLOW, {1.0, 0.0, 0.0}, 0.0, {1.1, 700.0, 3.0, 5.0, 0.9e5}, "outflow"},
  };
  for (const C& cs : cases) {
    double U[5], WR[5], dG[25], JL[25], JR[25], Jt[25], fd[25];
    to_cons(cs.W, U);
    ghost_jacobian(cs.bc, U, cs.n, cs.vn, Winf, g, WR, dG);
    double Wc[5];
    cons_to_prim(U, g, Wc);
    roe_flux_jacobian(Wc, WR, cs.n, cs.vn, g, JL, JR);
    for (int r = 0; r < 5; ++r)
      for (int q = 0; q < 5; ++q) {
        double s = JL[5 * r + q];
        for (int p = 0; p < 5; ++p) s += JR[5 * r + p] * dG[5 * p + q];
        Jt[5 * r + q] = s;
      }
    fd_jacobian([&](const double* u, double* F) {
      double ur[5], wl[5], wr[5], lam;
      ghost_of_cons(cs.bc, cs.n, cs.vn, u, ur);
      cons_to_prim(u, g, wl);
      cons_to_prim(ur, g, wr);
      roe(wl, wr, cs.n, cs.vn, g, F, lam);
    }, U, fd);
    double e = rel_err(Jt, fd);
    FOSC_CHECKF(e < 1e-5, "boundary face Jacobian, %s: %.3e", cs.what, e);
  }
}

FOSC_TEST(ale_flux_jacobian_matrix_matches_finite_differences) { test_ale_flux_jacobian(); }
FOSC_TEST(roe_frozen_jacobian_exact_at_equal_states) { test_roe_jacobian_exact_at_equal_states(); }
FOSC_TEST(roe_frozen_dissipation_reproduces_roe_flux) { test_roe_dissipation_matches_roe_flux(); }
FOSC_TEST(roe_frozen_jacobian_error_first_order_in_jump) { test_roe_jacobian_error_shrinks_with_jump(); }
FOSC_TEST(boundary_ghost_jacobians_match_finite_differences) { test_ghost_jacobians(); }
FOSC_TEST(boundary_face_jacobians_match_finite_differences) { test_boundary_face_jacobian(); }

// The viscous models' pressure outlet (farfield_ghost(..., pressure_outlet = true)): the interior
// state at p_inf where a subsonic flow leaves; where the flow leaves slowly across the boundary
// but runs supersonic along it (the lateral far field of the ANF), the characteristic state, as
// without the outlet (imposing p_inf there behind the nose's shock held the RANS ANF residual)
FOSC_TEST(pressure_outlet_only_where_the_leaving_flow_is_subsonic) {
  const double n[3] = {0.0, 1.0, 0.0};
  const double slow[5] = {1.1, 60.0, 20.0, 0.0, 0.95e5};   // |u| 63 m/s < c 348 m/s, leaving
  const double fast[5] = {1.1, 600.0, 20.0, 0.0, 1.05e5};  // |u| 600 m/s > c 366 m/s, leaving at 20 m/s
  double a[5], b[5];
  farfield_ghost(slow, n, 0.0, Winf, g, a, true);
  FOSC_CHECK(a[0] == slow[0] && a[1] == slow[1] && a[2] == slow[2] && a[4] == Winf[4],
             "subsonic outflow: interior state at the free-stream pressure");
  farfield_ghost(fast, n, 0.0, Winf, g, a, true);
  farfield_ghost(fast, n, 0.0, Winf, g, b, false);
  bool same = true;
  for (int k = 0; k < 5; ++k) same = same && a[k] == b[k];
  FOSC_CHECK(same && std::fabs(a[4] - Winf[4]) > 1e3, "supersonic tangential outflow: the Riemann-invariant state");
}
