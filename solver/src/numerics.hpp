// Flux functions and small kernels (header-only so they inline into the loops).
#pragma once
#include <algorithm>
#include <cmath>

namespace fosc {

// ALE Euler flux through a face with unit normal n moving with normal speed vn; W primitive.
inline void flux_ale(const double* W, const double* n, double vn, double g1inv, double* F) {
  double r = W[0], u = W[1], v = W[2], w = W[3], p = W[4];
  double un = u * n[0] + v * n[1] + w * n[2];
  double q = un - vn;
  double E = p * g1inv + 0.5 * r * (u * u + v * v + w * w);
  double rq = r * q;
  F[0] = rq;
  F[1] = rq * u + p * n[0];
  F[2] = rq * v + p * n[1];
  F[3] = rq * w + p * n[2];
  F[4] = E * q + p * un;
}

// HLLC (Toro / Batten) in the moving-face frame. lam: max |wave speed| relative to the face.
inline void hllc(const double* WL, const double* WR, const double* n, double vn, double g, double* F, double& lam) {
  const double g1inv = 1.0 / (g - 1.0);
  double rL = WL[0], uL = WL[1], vL = WL[2], wL = WL[3], pL = WL[4];
  double rR = WR[0], uR = WR[1], vR = WR[2], wR = WR[3], pR = WR[4];
  double unL = uL * n[0] + vL * n[1] + wL * n[2], unR = uR * n[0] + vR * n[1] + wR * n[2];
  double qL = unL - vn, qR = unR - vn;
  double kL = 0.5 * (uL * uL + vL * vL + wL * wL), kR = 0.5 * (uR * uR + vR * vR + wR * wR);
  double EL = pL * g1inv + rL * kL, ER = pR * g1inv + rR * kR;
  double cL = std::sqrt(g * pL / rL), cR = std::sqrt(g * pR / rR);
  double sL = std::sqrt(rL), sR = std::sqrt(rR), inv = 1.0 / (sL + sR);
  double ua = (sL * uL + sR * uR) * inv, va = (sL * vL + sR * vR) * inv, wa = (sL * wL + sR * wR) * inv;
  double HL = (EL + pL) / rL, HR = (ER + pR) / rR, Ha = (sL * HL + sR * HR) * inv;
  double ka = 0.5 * (ua * ua + va * va + wa * wa);
  double ca = std::sqrt(std::max((g - 1.0) * (Ha - ka), 1e-300));
  double qa = ua * n[0] + va * n[1] + wa * n[2] - vn;
  double SL = std::min(qL - cL, qa - ca), SR = std::max(qR + cR, qa + ca);
  lam = std::max(std::fabs(qa) + ca, std::max(-SL, SR));
  if (SL >= 0.0) {
    double rq = rL * qL;
    F[0] = rq; F[1] = rq * uL + pL * n[0]; F[2] = rq * vL + pL * n[1]; F[3] = rq * wL + pL * n[2];
    F[4] = EL * qL + pL * unL;
    return;
  }
  if (SR <= 0.0) {
    double rq = rR * qR;
    F[0] = rq; F[1] = rq * uR + pR * n[0]; F[2] = rq * vR + pR * n[1]; F[3] = rq * wR + pR * n[2];
    F[4] = ER * qR + pR * unR;
    return;
  }
  double aL = rL * (SL - qL), aR = rR * (SR - qR);
  double SM = (pR - pL + aL * qL - aR * qR) / (aL - aR);
  if (SM >= 0.0) {
    double ps = pL + aL * (SM - qL);
    double iv = 1.0 / (SL - SM), d = SL - qL, dp = ps - pL;
    double rs = rL * d * iv;
    double mu = (d * rL * uL + dp * n[0]) * iv, mv = (d * rL * vL + dp * n[1]) * iv, mw = (d * rL * wL + dp * n[2]) * iv;
    double es = (d * EL - pL * unL + ps * (SM + vn)) * iv;
    F[0] = SM * rs; F[1] = SM * mu + ps * n[0]; F[2] = SM * mv + ps * n[1]; F[3] = SM * mw + ps * n[2];
    F[4] = SM * es + ps * (SM + vn);
  } else {
    double ps = pR + aR * (SM - qR);
    double iv = 1.0 / (SR - SM), d = SR - qR, dp = ps - pR;
    double rs = rR * d * iv;
    double mu = (d * rR * uR + dp * n[0]) * iv, mv = (d * rR * vR + dp * n[1]) * iv, mw = (d * rR * wR + dp * n[2]) * iv;
    double es = (d * ER - pR * unR + ps * (SM + vn)) * iv;
    F[0] = SM * rs; F[1] = SM * mu + ps * n[0]; F[2] = SM * mv + ps * n[1]; F[3] = SM * mw + ps * n[2];
    F[4] = SM * es + ps * (SM + vn);
  }
}

// Roe flux with Harten entropy fix, moving face.
inline void roe(const double* WL, const double* WR, const double* n, double vn, double g, double* F, double& lam) {
  const double g1 = g - 1.0, g1inv = 1.0 / g1;
  double FL[5], FR[5];
  flux_ale(WL, n, vn, g1inv, FL);
  flux_ale(WR, n, vn, g1inv, FR);
  double rL = WL[0], rR = WR[0];
  double sL = std::sqrt(rL), sR = std::sqrt(rR), inv = 1.0 / (sL + sR);
  double u = (sL * WL[1] + sR * WR[1]) * inv, v = (sL * WL[2] + sR * WR[2]) * inv, w = (sL * WL[3] + sR * WR[3]) * inv;
  double kL = 0.5 * (WL[1] * WL[1] + WL[2] * WL[2] + WL[3] * WL[3]);
  double kR = 0.5 * (WR[1] * WR[1] + WR[2] * WR[2] + WR[3] * WR[3]);
  double HL = (g * g1inv * WL[4] + rL * kL) / rL, HR = (g * g1inv * WR[4] + rR * kR) / rR;
  double H = (sL * HL + sR * HR) * inv, k = 0.5 * (u * u + v * v + w * w);
  double c = std::sqrt(std::max(g1 * (H - k), 1e-300));
  double rho = sL * sR;
  double un = u * n[0] + v * n[1] + w * n[2], q = un - vn;
  double dr = rR - rL, dp = WR[4] - WL[4];
  double du = WR[1] - WL[1], dv = WR[2] - WL[2], dw = WR[3] - WL[3];
  double dun = du * n[0] + dv * n[1] + dw * n[2];
  double l1 = std::fabs(q - c), l2 = std::fabs(q), l3 = std::fabs(q + c);
  double delta = 0.1 * (std::fabs(q) + c);
  auto fix = [&](double l) { return l < delta ? 0.5 * (l * l / delta + delta) : l; };
  l1 = fix(l1); l3 = fix(l3);
  lam = std::fabs(q) + c;
  double a1 = (dp - rho * c * dun) / (2 * c * c);
  double a3 = (dp + rho * c * dun) / (2 * c * c);
  double a2 = dr - dp / (c * c);
  double D[5];
  // wave 1 (u - c n), wave 3 (u + c n), entropy + shear waves
  D[0] = l1 * a1 + l3 * a3 + l2 * a2;
  D[1] = l1 * a1 * (u - c * n[0]) + l3 * a3 * (u + c * n[0]) + l2 * (a2 * u + rho * (du - dun * n[0]));
  D[2] = l1 * a1 * (v - c * n[1]) + l3 * a3 * (v + c * n[1]) + l2 * (a2 * v + rho * (dv - dun * n[1]));
  D[3] = l1 * a1 * (w - c * n[2]) + l3 * a3 * (w + c * n[2]) + l2 * (a2 * w + rho * (dw - dun * n[2]));
  D[4] = l1 * a1 * (H - c * un) + l3 * a3 * (H + c * un) +
         l2 * (a2 * k + rho * (u * du + v * dv + w * dw - un * dun));
  for (int i = 0; i < 5; ++i) F[i] = 0.5 * (FL[i] + FR[i] - D[i]);
}

// Jacobian-vector product of the ALE flux: dF = A(W; n, vn) dU (dU conservative).
inline void jac_vec(const double* W, const double* n, double vn, double g, const double* dU, double* dF) {
  double r = W[0], u = W[1], v = W[2], w = W[3], p = W[4];
  double un = u * n[0] + v * n[1] + w * n[2], q = un - vn;
  double k = 0.5 * (u * u + v * v + w * w);
  double H = g / (g - 1.0) * p / r + k;
  double dmn = dU[1] * n[0] + dU[2] * n[1] + dU[3] * n[2];
  double dp = (g - 1.0) * (dU[4] - u * dU[1] - v * dU[2] - w * dU[3] + k * dU[0]);
  double dq = dmn - un * dU[0];  // = rho d(un)
  dF[0] = dmn - vn * dU[0];
  dF[1] = dU[1] * q + u * dq + dp * n[0];
  dF[2] = dU[2] * q + v * dq + dp * n[1];
  dF[3] = dU[3] * q + w * dq + dp * n[2];
  dF[4] = dU[4] * q + dp * un + H * dq;
}

// second-order face value phi_c + theta grad . dx: theta = 1 unless the density or the pressure
// would fall below 10 % of the cell's, then the theta that keeps them at 10 %. Continuous in the
// states: the former fallback to the cell value where rho or p would not be positive switched the
// face flux by a jump, and at alpha 45 (ANF coarse) a cluster of cells at a fin's trailing edge flipped
// between two states every inner iteration, the step's residual stopping at 6 % of its first
inline void reconstruct_face(const double* w, const double* gw, const double* dx, double* W) {
  double d[5];
  for (int k = 0; k < 5; ++k) d[k] = gw[3 * k] * dx[0] + gw[3 * k + 1] * dx[1] + gw[3 * k + 2] * dx[2];
  double th = 1.0;
  if (d[0] < -0.9 * w[0]) th = std::min(th, -0.9 * w[0] / d[0]);
  if (d[4] < -0.9 * w[4]) th = std::min(th, -0.9 * w[4] / d[4]);
  if (!std::isfinite(th)) th = 0.0;
  for (int k = 0; k < 5; ++k) W[k] = w[k] + th * d[k];
}

inline double venkat(double d1, double d2, double eps2) {
  // d1: allowed max/min difference, d2: unlimited extrapolated difference (nonzero)
  double num = (d1 * d1 + eps2) * d2 + 2.0 * d2 * d2 * d1;
  double den = d2 * (d1 * d1 + 2.0 * d2 * d2 + d1 * d2 + eps2);
  return num / den;
}

}  // namespace fosc
