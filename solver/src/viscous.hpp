// Viscous (Navier-Stokes) kernels of the cell-centred finite-volume solver: face gradients,
// Sutherland viscosity, the viscous flux with heat flux and its thin-shear-layer Jacobian.
// Header-only so they inline into the face loops (called by viscous_residual.cpp and implicit.cpp).
//
// Conventions: primitive state W = (rho, u, v, w, p) as in numerics.hpp; conservative
// U = (rho, rho u, rho v, rho w, E). The viscous flux F_v is what the momentum and energy
// equations receive through a face of area vector S (pointing from cell L to cell R):
// R_L += (F_inv - F_v) . S, R_R -= (F_inv - F_v) . S.
#pragma once
#include <cmath>

namespace fosc::viscous {

// Perfect gas with Sutherland viscosity; Pr and Pr_t as on the NASA Turbulence Modeling
// Resource ("Implementing Turbulence Models into the Compressible RANS Equations"), mu_ref,
// T_ref, S of Sutherland's law for air (White, Viscous Fluid Flow). The Python side (mesh y+
// estimate, fosc/mesh/boundary_layer.py) uses the same three constants.
struct Gas {
  double gamma = 1.4, R = 287.058;
  double Pr = 0.72, Pr_t = 0.9;
  double mu_ref = 1.716e-5, T_ref = 273.15, S = 110.4;
  double cp() const { return gamma * R / (gamma - 1.0); }
};

inline double sutherland(double T, const Gas& g) {
  // t^1.5 as t sqrt(t): sqrt inlines, pow is a libm call, and this runs per face and cell in
  // every viscous residual (6.5 % of a RANS run's time in pow, ANF tiny RANS mesh, perf)
  const double t = T / g.T_ref;
  return g.mu_ref * t * std::sqrt(t) * (g.T_ref + g.S) / (T + g.S);
}

// Gradient of one variable q at the face between cells L and R (centres xL, xR): the mean of
// the two cells' least-squares gradients, with its component along the cell-to-cell unit
// vector e replaced by the difference quotient (qR - qL)/|xR - xL|. Without the correction the
// averaged gradient decouples neighbouring cells (odd-even modes); with it the operator sees
// the direct difference, also on skewed prisms and tetrahedra.
inline void face_gradient(const double* gL, const double* gR, double qL, double qR,
                          const double* xL, const double* xR, double* gf) {
  double t[3] = {xR[0] - xL[0], xR[1] - xL[1], xR[2] - xL[2]};
  double len = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
  double e[3] = {t[0] / len, t[1] / len, t[2] / len};
  double g[3] = {0.5 * (gL[0] + gR[0]), 0.5 * (gL[1] + gR[1]), 0.5 * (gL[2] + gR[2])};
  double corr = (qR - qL) / len - (g[0] * e[0] + g[1] * e[1] + g[2] * e[2]);
  for (int k = 0; k < 3; ++k) gf[k] = g[k] + corr * e[k];
}

// Viscous flux through area vector S: gu[i][j] = du_i/dx_j and gT = grad T at the face, u the
// face velocity, mu and mu_t the molecular and eddy viscosity at the face (mu_t = 0 for laminar
// flow and for SA-neg with nu_tilde < 0). Stokes' hypothesis; heat flux
// q = -cp (mu/Pr + mu_t/Pr_t) grad T. F[0] = 0, F[1..3] = tau . S, F[4] = (u . tau - q) . S.
inline void flux(const double gu[3][3], const double* gT, const double* u, double mu, double mu_t,
                 const double* S, const Gas& gas, double* F) {
  const double me = mu + mu_t;
  const double k = gas.cp() * (mu / gas.Pr + mu_t / gas.Pr_t);
  const double div = gu[0][0] + gu[1][1] + gu[2][2];
  double tau[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      tau[i][j] = me * (gu[i][j] + gu[j][i] - (i == j ? 2.0 / 3.0 * div : 0.0));
  F[0] = 0.0;
  double work = 0.0;
  for (int i = 0; i < 3; ++i) {
    F[i + 1] = tau[i][0] * S[0] + tau[i][1] * S[1] + tau[i][2] * S[2];
    work += u[i] * F[i + 1];
  }
  F[4] = work + k * (gT[0] * S[0] + gT[1] * S[1] + gT[2] * S[2]);
}

// Thin-shear-layer form of the flux: only the derivative normal to the face, taken as the
// difference between the cells over the distance ln = |xR - xL|^2 / ((xR - xL) . n) (what the
// corrected face gradient gives when the LS gradients vanish). The approximate Jacobian below is
// this function's exact Jacobian for frozen mu, mu_t.
inline double tsl_distance(const double* S, const double* xL, const double* xR) {
  double a = std::sqrt(S[0] * S[0] + S[1] * S[1] + S[2] * S[2]);
  double t[3] = {xR[0] - xL[0], xR[1] - xL[1], xR[2] - xL[2]};
  double tn = (t[0] * S[0] + t[1] * S[1] + t[2] * S[2]) / a;
  return (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]) / tn;
}

inline double temperature(const double* W, const Gas& g) { return W[4] / (W[0] * g.R); }

inline void tsl_flux(const double* WL, const double* WR, double mu, double mu_t, const double* S,
                     const double* xL, const double* xR, const Gas& gas, double* F) {
  const double a = std::sqrt(S[0] * S[0] + S[1] * S[1] + S[2] * S[2]);
  const double n[3] = {S[0] / a, S[1] / a, S[2] / a};
  const double c = a / tsl_distance(S, xL, xR);
  const double me = mu + mu_t, k = gas.cp() * (mu / gas.Pr + mu_t / gas.Pr_t);
  double du[3] = {WR[1] - WL[1], WR[2] - WL[2], WR[3] - WL[3]};
  double dun = du[0] * n[0] + du[1] * n[1] + du[2] * n[2];
  double dT = temperature(WR, gas) - temperature(WL, gas);
  F[0] = 0.0;
  F[4] = k * c * dT;
  for (int i = 0; i < 3; ++i) {
    F[i + 1] = me * c * (du[i] + dun * n[i] / 3.0);
    F[4] += 0.5 * (WL[i + 1] + WR[i + 1]) * F[i + 1];
  }
}

// d(rho, u, v, w, T)/dU at primitive state W (rows: primitive, columns: conservative).
inline void primitive_jacobian(const double* W, const Gas& g, double P[5][5]) {
  const double r = W[0], u[3] = {W[1], W[2], W[3]}, p = W[4], g1 = g.gamma - 1.0;
  const double q2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) P[i][j] = 0.0;
  P[0][0] = 1.0;
  for (int i = 0; i < 3; ++i) {
    P[i + 1][0] = -u[i] / r;
    P[i + 1][i + 1] = 1.0 / r;
    P[4][i + 1] = -g1 * u[i] / (r * g.R);
  }
  P[4][0] = (0.5 * g1 * q2 - p / r) / (r * g.R);
  P[4][4] = g1 / (r * g.R);
}

// Approximate Jacobians AL = dF_v/dU_L, AR = dF_v/dU_R of the viscous flux (the exact ones of
// tsl_flux with mu, mu_t frozen), for the implicit operator.
inline void tsl_jacobian(const double* WL, const double* WR, double mu, double mu_t,
                         const double* S, const double* xL, const double* xR, const Gas& gas,
                         double AL[5][5], double AR[5][5]) {
  const double a = std::sqrt(S[0] * S[0] + S[1] * S[1] + S[2] * S[2]);
  const double n[3] = {S[0] / a, S[1] / a, S[2] / a};
  const double c = a / tsl_distance(S, xL, xR);
  const double me = mu + mu_t, k = gas.cp() * (mu / gas.Pr + mu_t / gas.Pr_t);
  double F[5];
  tsl_flux(WL, WR, mu, mu_t, S, xL, xR, gas, F);
  double uf[3] = {0.5 * (WL[1] + WR[1]), 0.5 * (WL[2] + WR[2]), 0.5 * (WL[3] + WR[3])};
  // M = dF/d(rho, u, v, w, T)_R; the L derivative is -M except for the energy row's
  // dependence on the face velocity, which is +F/2 on both sides
  double M[5][5] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M[i + 1][j + 1] = me * c * ((i == j ? 1.0 : 0.0) + n[i] * n[j] / 3.0);
  for (int j = 0; j < 3; ++j) {
    double s = 0.0;
    for (int i = 0; i < 3; ++i) s += uf[i] * M[i + 1][j + 1];
    M[4][j + 1] = s;
  }
  M[4][4] = k * c;
  double ML[5][5];
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) ML[i][j] = -M[i][j];
  for (int j = 0; j < 3; ++j) {
    M[4][j + 1] += 0.5 * F[j + 1];
    ML[4][j + 1] += 0.5 * F[j + 1];
  }
  double PL[5][5], PR[5][5];
  primitive_jacobian(WL, gas, PL);
  primitive_jacobian(WR, gas, PR);
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      double sl = 0.0, sr = 0.0;
      for (int m = 0; m < 5; ++m) {
        sl += ML[i][m] * PL[m][j];
        sr += M[i][m] * PR[m][j];
      }
      AL[i][j] = sl;
      AR[i][j] = sr;
    }
}

// No-slip adiabatic wall face (area A, unit normal n out of the cell, cell centre at distance d
// from the face plane): the one-sided difference from the cell centre to the wall, in the
// thin-shear-layer form (only the wall-normal derivative; on the first cell of a boundary layer
// the tangential derivatives are smaller by the cell aspect ratio). u the cell velocity, uw the
// wall velocity (ALE: the face's own velocity), mu the viscosity at the wall (the cell's
// temperature: adiabatic). F as flux(): F[1..3] = tau . S, F[4] = uw . tau . S (no heat flux).
inline void wall_flux(const double* u, const double* uw, double mu, double A, const double* n, double d,
                      double* F) {
  const double c = mu * A / d;
  const double du[3] = {uw[0] - u[0], uw[1] - u[1], uw[2] - u[2]};
  const double dun = du[0] * n[0] + du[1] * n[1] + du[2] * n[2];
  F[0] = 0.0;
  F[4] = 0.0;
  for (int i = 0; i < 3; ++i) {
    F[i + 1] = c * (du[i] + dun * n[i] / 3.0);
    F[4] += uw[i] * F[i + 1];
  }
}

// dF/dU of wall_flux for frozen mu (the cell's conservative variables U; W its primitive state).
inline void wall_jacobian(const double* W, const double* uw, double mu, double A, const double* n, double d,
                          const Gas& gas, double J[5][5]) {
  const double c = mu * A / d;
  double M[5][5] = {};  // dF/d(rho, u, v, w, T)
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) M[i + 1][j + 1] = -c * ((i == j ? 1.0 : 0.0) + n[i] * n[j] / 3.0);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) M[4][j + 1] += uw[i] * M[i + 1][j + 1];
  double P[5][5];
  primitive_jacobian(W, gas, P);
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      double s = 0.0;
      for (int m = 0; m < 5; ++m) s += M[i][m] * P[m][j];
      J[i][j] = s;
    }
}

// Viscous spectral radius of a face for the implicit diagonal and the pseudo-time step:
// 2 max(4/3, gamma (mu/Pr + mu_t/Pr_t) / (mu + mu_t)) (mu + mu_t) / rho A / ln, which makes the
// scalar (Rusanov-type) splitting of LU-SGS carry the diffusion operator's diagonal.
inline double spectral_radius(double mu, double mu_t, double rho, double A, double ln, const Gas& g) {
  const double me = mu + mu_t;
  const double kt = g.gamma * (mu / g.Pr + mu_t / g.Pr_t) / me;
  return 2.0 * (kt > 4.0 / 3.0 ? kt : 4.0 / 3.0) * me / rho * A / ln;
}

}  // namespace fosc::viscous
