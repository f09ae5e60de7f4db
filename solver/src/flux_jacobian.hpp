// Jacobians of the first-order fluxes and of the boundary ghost states (numerics, header-only).
//
// What is linearised (the preconditioner's operator J1 = dR1/dU, R1 the first-order residual):
// - Interior face: the Roe flux F = 1/2 (F(U_L) + F(U_R) - |A~| (U_R - U_L)) with |A~| (the
//   Roe-averaged absolute flux Jacobian, eigenvalues |q - c|, |q|, |q + c| relative to the moving
//   face, Harten's entropy fix on the acoustic ones exactly as in fosc::roe) held FROZEN:
//     dF/dU_L = 1/2 (A(U_L) + |A~|),   dF/dU_R = 1/2 (A(U_R) - |A~|),
//   A(U) the exact Jacobian of the ALE flux F(U) = (u.n - v_n) U + p (0, n, u.n). This is the
//   exact Jacobian of the Roe flux wherever U_L = U_R (the neglected term is d|A~|/dU (U_R - U_L));
//   it is used for both flux choices (HLLC, the default, and Roe): HLLC's dissipation at equal
//   states is not Roe's, which only weakens the preconditioner, not the Newton-Krylov answer (the
//   Krylov operator is the finite-difference derivative of the true residual).
// - Boundary faces: F(U_L, G(U_L)) with the ghost state G of the boundary condition (wall and
//   symmetry mirror u_R = u_L - 2 (u_L.n - v_n) n, characteristic far field, outflow copy):
//     dF/dU_L = dF/dU_L + dF/dU_R dG/dU_L,   dG/dU_L exact (forward-mode dual numbers through
//   the same templated ghost-state function that the residual uses).
#pragma once
#include <cmath>

#include "fosc.hpp"
#include "numerics.hpp"

namespace fosc {

// ---- forward-mode dual numbers (value + N directional derivatives), for the ghost Jacobians
template <int N>
struct Dual {
  double v = 0, d[N] = {};
  Dual() = default;
  Dual(double x) : v(x) {}  // NOLINT: constants promote implicitly
};
template <int N> inline double value(const Dual<N>& a) { return a.v; }
inline double value(double a) { return a; }
#define FOSC_DUAL_BINOP(OP, DV)                                                             \
  template <int N> inline Dual<N> operator OP(const Dual<N>& a, const Dual<N>& b) {        \
    Dual<N> r; r.v = a.v OP b.v; for (int i = 0; i < N; ++i) r.d[i] = DV; return r;         \
  }                                                                                         \
  template <int N> inline Dual<N> operator OP(const Dual<N>& a, double bv) { return a OP Dual<N>(bv); } \
  template <int N> inline Dual<N> operator OP(double av, const Dual<N>& b) { return Dual<N>(av) OP b; }
FOSC_DUAL_BINOP(+, a.d[i] + b.d[i])
FOSC_DUAL_BINOP(-, a.d[i] - b.d[i])
FOSC_DUAL_BINOP(*, a.d[i] * b.v + a.v * b.d[i])
FOSC_DUAL_BINOP(/, (a.d[i] * b.v - a.v * b.d[i]) / (b.v * b.v))
#undef FOSC_DUAL_BINOP
template <int N> inline Dual<N> operator-(const Dual<N>& a) { Dual<N> r; r.v = -a.v; for (int i = 0; i < N; ++i) r.d[i] = -a.d[i]; return r; }
template <int N> inline Dual<N> sqrt(const Dual<N>& a) {
  Dual<N> r; r.v = std::sqrt(a.v);
  for (int i = 0; i < N; ++i) r.d[i] = 0.5 * a.d[i] / r.v;
  return r;
}
template <int N> inline Dual<N> pow(const Dual<N>& a, double e) {
  Dual<N> r; r.v = std::pow(a.v, e);
  const double dv = e * std::pow(a.v, e - 1.0);
  for (int i = 0; i < N; ++i) r.d[i] = dv * a.d[i];
  return r;
}

// ---- ghost states (templated: T = double in the residual, Dual<5> for the Jacobian)
// Wall / symmetry: mirror of the relative normal velocity (u.n = v_n on the face).
template <typename T>
inline void mirror_ghost(const T* WL, const double* n, double vn, T* WR) {
  T q = WL[1] * n[0] + WL[2] * n[1] + WL[3] * n[2] - vn;
  WR[0] = WL[0];
  for (int d = 0; d < 3; ++d) WR[1 + d] = WL[1 + d] - 2.0 * q * n[d];
  WR[4] = WL[4];
}

// Characteristic far field (Riemann invariants; supersonic inflow = free stream, supersonic
// outflow = interior state). Winf: free-stream primitive state.
template <typename T>
// pressure_outlet (model != euler): a subsonic outflow takes the interior state at the free-stream
// pressure instead of the Riemann-invariant state, which in a boundary layer or wake leaving the
// domain mixes the slow fluid's invariant with the free stream's and sucks the layer out (measured
// on the laminar plate: Cp -0.08 at the outflow, cf 5-15 % high upstream of it). Only where the
// interior flow is subsonic as a whole: on the lateral far field of a supersonic body the flow
// runs along the boundary (normal Mach ~0, total Mach ~2) and its weak shocks cross it; p_inf
// imposed behind them, switching on and off with the sign of the normal velocity, held the ANF
// RANS tiny steady residual at 4e-2, 98.5 % of it in 10 such far-field cells (docs/rans.md).
inline void farfield_ghost(const T* WL, const double* n, double vn, const double* Winf, double g, T* WR,
                           bool pressure_outlet = false) {
  using std::pow;
  using std::sqrt;
  const double gm1 = g - 1.0;
  T ci = sqrt(g * WL[4] / WL[0]);
  const double cinf = std::sqrt(g * Winf[4] / Winf[0]);
  T uni = WL[1] * n[0] + WL[2] * n[1] + WL[3] * n[2];
  const double uninf = Winf[1] * n[0] + Winf[2] * n[1] + Winf[3] * n[2];
  T qi = uni - vn;
  const double qinf_n = uninf - vn;
  if (qinf_n <= -cinf) {
    for (int k = 0; k < 5; ++k) WR[k] = Winf[k];
  } else if (value(qi) >= value(ci)) {
    for (int k = 0; k < 5; ++k) WR[k] = WL[k];
  } else if (pressure_outlet && value(qi) > 0 &&
             value(WL[1] * WL[1] + WL[2] * WL[2] + WL[3] * WL[3]) < value(ci * ci)) {
    for (int k = 0; k < 4; ++k) WR[k] = WL[k];
    WR[4] = Winf[4];
  } else {
    T Rp = qi + 2.0 * ci / gm1;
    const double Rm = qinf_n - 2.0 * cinf / gm1;
    T qb = 0.5 * (Rp + Rm), cb = 0.25 * gm1 * (Rp - Rm);
    if (value(qb) < 0) {  // inflow: entropy and tangential velocity of the free stream
      const double s = Winf[4] / std::pow(Winf[0], g);
      T rb = pow(cb * cb / (g * s), 1.0 / gm1);
      WR[0] = rb;
      for (int d = 0; d < 3; ++d) WR[1 + d] = Winf[1 + d] + (qb + vn - uninf) * n[d];
      WR[4] = rb * cb * cb / g;
    } else {  // outflow: those of the interior
      T s = WL[4] / pow(WL[0], g);
      T rb = pow(cb * cb / (g * s), 1.0 / gm1);
      WR[0] = rb;
      for (int d = 0; d < 3; ++d) WR[1 + d] = WL[1 + d] + (qb + vn - uni) * n[d];
      WR[4] = rb * cb * cb / g;
    }
  }
}

template <typename T>
inline void cons_to_prim(const T* U, double g, T* W) {
  W[0] = U[0];
  W[1] = U[1] / U[0];
  W[2] = U[2] / U[0];
  W[3] = U[3] / U[0];
  W[4] = (g - 1.0) * (U[4] - 0.5 * (U[1] * W[1] + U[2] * W[2] + U[3] * W[3]));
}
template <typename T>
inline void prim_to_cons(const T* W, double g, T* U) {
  U[0] = W[0];
  U[1] = W[0] * W[1];
  U[2] = W[0] * W[2];
  U[3] = W[0] * W[3];
  U[4] = W[4] / (g - 1.0) + 0.5 * W[0] * (W[1] * W[1] + W[2] * W[2] + W[3] * W[3]);
}

// dG/dU_L (row-major 5x5, conservative to conservative) of a boundary ghost state; also the
// ghost primitive state WR. bc: BC_WALL / BC_SYMMETRY / BC_FARFIELD / BC_OUTFLOW (fosc.hpp).
inline void ghost_jacobian(int bc, const double* UL, const double* n, double vn, const double* Winf, double g,
                           double* WR, double* dG, bool pressure_outlet = false) {
  using D5 = Dual<5>;
  D5 u[5], w[5], wr[5], ur[5];
  for (int k = 0; k < 5; ++k) { u[k] = D5(UL[k]); u[k].d[k] = 1.0; }
  cons_to_prim(u, g, w);
  if (bc == BC_WALL || bc == BC_SYMMETRY) mirror_ghost(w, n, vn, wr);
  else if (bc == BC_FARFIELD) farfield_ghost(w, n, vn, Winf, g, wr, pressure_outlet);
  else for (int k = 0; k < 5; ++k) wr[k] = w[k];
  prim_to_cons(wr, g, ur);
  for (int r = 0; r < 5; ++r) {
    WR[r] = wr[r].v;
    for (int c = 0; c < 5; ++c) dG[5 * r + c] = ur[r].d[c];
  }
}

// A = dF/dU (row-major) of the ALE flux at the primitive state W (columns from fosc::jac_vec).
inline void ale_flux_jacobian(const double* W, const double* n, double vn, double g, double* A) {
  for (int c = 0; c < 5; ++c) {
    double e[5] = {0, 0, 0, 0, 0}, col[5];
    e[c] = 1.0;
    jac_vec(W, n, vn, g, e, col);
    for (int r = 0; r < 5; ++r) A[5 * r + c] = col[r];
  }
}

// Frozen Roe dissipation matrix |A~| (row-major) for the primitive states WL, WR: the linear map
// dU -> D of fosc::roe at the same Roe average and entropy-fixed eigenvalues (by the Roe identities
// rho~ du = dm - u~ drho and dp = (g-1)(dE - u~.dm + k~ drho), D(U_R - U_L) equals fosc::roe's).
inline void roe_abs_jacobian(const double* WL, const double* WR, const double* n, double vn, double g, double* Aabs) {
  const double g1 = g - 1.0, g1inv = 1.0 / g1;
  const double rL = WL[0], rR = WR[0];
  const double sL = std::sqrt(rL), sR = std::sqrt(rR), inv = 1.0 / (sL + sR);
  const double u = (sL * WL[1] + sR * WR[1]) * inv, v = (sL * WL[2] + sR * WR[2]) * inv, w = (sL * WL[3] + sR * WR[3]) * inv;
  const double kL = 0.5 * (WL[1] * WL[1] + WL[2] * WL[2] + WL[3] * WL[3]);
  const double kR = 0.5 * (WR[1] * WR[1] + WR[2] * WR[2] + WR[3] * WR[3]);
  const double HL = (g * g1inv * WL[4] + rL * kL) / rL, HR = (g * g1inv * WR[4] + rR * kR) / rR;
  const double H = (sL * HL + sR * HR) * inv, k = 0.5 * (u * u + v * v + w * w);
  const double c = std::sqrt(std::max(g1 * (H - k), 1e-300));
  const double rho = sL * sR;
  const double un = u * n[0] + v * n[1] + w * n[2], q = un - vn;
  double l1 = std::fabs(q - c), l2 = std::fabs(q), l3 = std::fabs(q + c);
  const double delta = 0.1 * (std::fabs(q) + c);
  auto fix = [&](double l) { return l < delta ? 0.5 * (l * l / delta + delta) : l; };
  l1 = fix(l1);
  l3 = fix(l3);
  const double ic2 = 1.0 / (c * c);
  for (int col = 0; col < 5; ++col) {
    double dU[5] = {0, 0, 0, 0, 0};
    dU[col] = 1.0;
    const double dr = dU[0];
    const double du = (dU[1] - u * dr) / rho, dv = (dU[2] - v * dr) / rho, dw = (dU[3] - w * dr) / rho;
    const double dp = g1 * (dU[4] - u * dU[1] - v * dU[2] - w * dU[3] + k * dr);
    const double dun = du * n[0] + dv * n[1] + dw * n[2];
    const double a1 = (dp - rho * c * dun) * 0.5 * ic2, a3 = (dp + rho * c * dun) * 0.5 * ic2, a2 = dr - dp * ic2;
    double D[5];
    D[0] = l1 * a1 + l3 * a3 + l2 * a2;
    D[1] = l1 * a1 * (u - c * n[0]) + l3 * a3 * (u + c * n[0]) + l2 * (a2 * u + rho * (du - dun * n[0]));
    D[2] = l1 * a1 * (v - c * n[1]) + l3 * a3 * (v + c * n[1]) + l2 * (a2 * v + rho * (dv - dun * n[1]));
    D[3] = l1 * a1 * (w - c * n[2]) + l3 * a3 * (w + c * n[2]) + l2 * (a2 * w + rho * (dw - dun * n[2]));
    D[4] = l1 * a1 * (H - c * un) + l3 * a3 * (H + c * un) + l2 * (a2 * k + rho * (u * du + v * dv + w * dw - un * dun));
    for (int r = 0; r < 5; ++r) Aabs[5 * r + col] = D[r];
  }
}

// Face Jacobians of the (frozen-|A~|) Roe flux, per unit area: JL = dF/dU_L, JR = dF/dU_R.
inline void roe_flux_jacobian(const double* WL, const double* WR, const double* n, double vn, double g, double* JL,
                              double* JR) {
  double AL[25], AR[25], Ab[25];
  ale_flux_jacobian(WL, n, vn, g, AL);
  ale_flux_jacobian(WR, n, vn, g, AR);
  roe_abs_jacobian(WL, WR, n, vn, g, Ab);
  for (int e = 0; e < 25; ++e) {
    JL[e] = 0.5 * (AL[e] + Ab[e]);
    JR[e] = 0.5 * (AR[e] - Ab[e]);
  }
}

}  // namespace fosc
