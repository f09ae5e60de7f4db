// Solver state and helpers: set-up, free stream, the update with its positivity safeguard, the
// residual norm and the forces. residual.cpp and lusgs.cpp hold the other members. All loops are
// deterministic: reductions use fixed blocks.
#include "solver.hpp"

#include <omp.h>

#include <cstdlib>
#include <cstring>

#include "numerics.hpp"

using namespace fosc;

Frame make_frame(double th, double om, const double* d, const double* v) {
  Frame f;
  f.th = th;
  f.c = std::cos(th);
  f.s = std::sin(th);
  f.om = om;
  for (int k = 0; k < 3; ++k) { f.d[k] = d[k]; f.vp[k] = v[k]; }
  // body components of the pivot velocity: R^T v
  f.vb[0] = v[0] * f.c - v[2] * f.s;
  f.vb[1] = v[1];
  f.vb[2] = v[0] * f.s + v[2] * f.c;
  return f;
}

static const int NB = 1024;  // reduction block size (fixed: independent of the thread count)

Solver::Solver(const Mesh& mesh, const Config& c) : m(mesh), cfg(c), g(c.gamma) {
  Winf[0] = cfg.rho_inf; Winf[1] = cfg.u_inf; Winf[2] = cfg.v_inf; Winf[3] = cfg.w_inf; Winf[4] = cfg.p_inf;
  double V2 = cfg.u_inf * cfg.u_inf + cfg.v_inf * cfg.v_inf + cfg.w_inf * cfg.w_inf;
  Uinf[0] = Winf[0];
  for (int k = 1; k < 4; ++k) Uinf[k] = Winf[0] * Winf[k];
  Uinf[4] = Winf[4] / (g - 1.0) + 0.5 * Winf[0] * V2;
  qinf = 0.5 * cfg.rho_inf * V2;
  int n = m.ncell, nf = m.nface + m.nbface;
  W.resize(5 * (size_t)n);
  G.assign(15 * (size_t)n, 0.0);
  Res.resize(5 * (size_t)n);
  Dsum.resize(n);
  Dall.resize(n);
  damp.assign(n, 0);
  flux.resize(5 * (size_t)nf);
  lamA.resize(nf);
  nI.resize(3 * (size_t)nf);
  vnf.resize(nf);
  bp.resize(m.nbface);
  Wb.resize(5 * (size_t)m.nbface);
  Psi.assign(5 * (size_t)n, 1.0);
  double cinf = std::sqrt(g * cfg.p_inf / cfg.rho_inf);
  double vref = std::max(std::sqrt(V2), cinf);
  ref2 = {cfg.rho_inf * cfg.rho_inf, vref * vref, vref * vref, vref * vref, cfg.p_inf * cfg.p_inf};
  blocksum.resize((n + NB - 1) / NB);
  mean_vol = m.total_volume / n;
  wallf.assign(m.nbface, 0);
  for (int b = 0; b < m.nbface; ++b) wallf[b] = (m.btype[b] == BC_WALL || m.btype[b] == BC_SYMMETRY) ? 1 : 0;
  wcell.assign(n, -1);
  for (int b = 0; b < m.nbface; ++b)
    if (wallf[b]) {
      int c = m.fL[m.nface + b];
      if (wcell[c] < 0) { wcell[c] = 0; }
    }
  for (int c = 0; c < n; ++c)
    if (wcell[c] >= 0) { wcell[c] = (int)wlist.size(); wlist.push_back(c); }
  Dn.assign(6 * wlist.size(), 0.0);
  Minv.assign(6 * wlist.size(), 0.0);
  // the Gauss-Seidel sweeps' neighbour lists: per cell its interior neighbours j < c, then j > c,
  // each side in half-face order (lusgs.cpp)
  sw_start.assign(n + 1, 0);
  sw_mid.assign(n, 0);
  sw_nb.reserve(2 * (size_t)m.nface);
  sw_face.reserve(2 * (size_t)m.nface);
  for (int c = 0; c < n; ++c) {
    sw_start[c] = (int)sw_nb.size();
    for (int side = 0; side < 2; ++side) {
      if (side == 1) sw_mid[c] = (int)sw_nb.size();
      for (int h = m.hf_start[c]; h < m.hf_start[c + 1]; ++h) {
        const int j = m.hf_nb[h];
        if (j >= 0 && (j > c) == (side == 1)) {
          sw_nb.push_back(j);
          sw_face.push_back(m.hf_face[h]);
        }
      }
    }
  }
  sw_start[n] = (int)sw_nb.size();
  sgs_other.assign(5 * (size_t)n, 0.0);
  viscous = cfg.model != 0;
  gas.gamma = cfg.gamma;
  gas.R = cfg.gas_constant;
  if (viscous) {
    Vc.assign(4 * (size_t)n, 0.0);
    Vg.assign(12 * (size_t)n, 0.0);
    Vb.assign(4 * (size_t)m.nbface, 0.0);
    fluxv.assign(5 * (size_t)nf, 0.0);
    lamv.assign(nf, 0.0);
    tauw.assign(3 * (size_t)m.nbface, 0.0);
    yplus.assign(m.nbface, 0.0);
    mut.assign(n, 0.0);
    wdist.assign(m.nbface, 0.0);
    for (int b = 0; b < m.nbface; ++b) {
      const int f = m.nface + b;
      double d = 0.0;
      for (int k = 0; k < 3; ++k) d += m.fdxL[3 * f + k] * m.fn[3 * f + k];
      if (!(d > 0)) throw FoscError(2, "mesh: a boundary face's cell centre lies on or outside its plane (face " +
                                           std::to_string(b) + ")");
      wdist[b] = d;
    }
  }
  turbulent = cfg.model == 2;
  if (turbulent) sa_setup();
}

void Solver::set_uniform(double* U) const {
  for (int c = 0; c < m.ncell; ++c)
    for (int k = 0; k < 5; ++k) U[5 * c + k] = Uinf[k];
}

int Solver::update(double* U, const double* dU) {
  // U += a dU per cell: a halved (down to 1/256) until the density stays above 2 % of its old
  // value and the pressure positive; then the entropy floor p >= smin rho^gamma (smin =
  // entropy_floor * p_inf / rho_inf^gamma) is imposed by raising the energy. The minimum entropy
  // principle of the Euler equations (entropy never drops below the free-stream value) makes this
  // inactive in a physical solution; it stops the implicit update from producing "cold" near-vacuum
  // cells (p -> 0 at finite density, Mach 1e5) behind blunt bases, which otherwise never recover.
  const int n = m.ncell;
  const double gm1 = g - 1.0;
  const bool debug_damp = std::getenv("FOSC_DEBUG_DAMP") != nullptr;
  const double smin = cfg.entropy_floor * cfg.p_inf / std::pow(cfg.rho_inf, g);
  int damped = 0;
  char* dampf = damp.data();
#pragma omp parallel for schedule(static) reduction(+ : damped)
  for (int c = 0; c < n; ++c) {
    double* u = U + 5 * c;
    const double* du = dU + 5 * c;
    double a = 1.0;
    for (int t = 0; t < 8; ++t) {
      double r = u[0] + a * du[0];
      double mx = u[1] + a * du[1], my = u[2] + a * du[2], mz = u[3] + a * du[3], e = u[4] + a * du[4];
      double p = gm1 * (e - 0.5 * (mx * mx + my * my + mz * mz) / r);
      if (r > 0.02 * u[0] && p > 0 && std::isfinite(p)) break;
      a *= 0.5;
    }
    if (a < 1.0 / 128) {
      // no acceptable fraction: with the entropy floor keep the (density-safe) smallest step
      double r = u[0] + a * du[0];
      if (smin <= 0 || !(r > 0.02 * u[0]) || !std::isfinite(r)) a = 0.0;
    }
    if (a < 1.0) ++damped;
    dampf[c] = a < 1.0 ? 1 : 0;
    if (a < 1.0 && debug_damp && c % 7 == 0) {
#pragma omp critical
      std::printf("damp c %d a %.4g x %.4f %.4f %.4f rho %.4g p %.4g drho %.4g dE %.4g h %.3g\n", c, a, m.xc[3 * c],
                  m.xc[3 * c + 1], m.xc[3 * c + 2], u[0], gm1 * (u[4] - 0.5 * (u[1] * u[1] + u[2] * u[2] + u[3] * u[3]) / u[0]),
                  du[0], du[4], m.hcell[c]);
    }
    for (int k = 0; k < 5; ++k) u[k] += a * du[k];
    if (smin > 0) {
      double k2 = 0.5 * (u[1] * u[1] + u[2] * u[2] + u[3] * u[3]) / u[0];
      double p = gm1 * (u[4] - k2);
      double pf = smin * std::pow(u[0], g);
      if (!(p >= pf)) u[4] = pf / gm1 + k2;
    }
  }
  return damped;
}

long Solver::cap_change(const double* U, double* dU, double c, double* factor) const {
  if (!(c > 0) && !factor) return 0;  // off, and no factors asked for: no pass over the cells
  const int n = m.ncell;
  const double gm1 = g - 1.0;
  long cut = 0;
#pragma omp parallel for schedule(static) reduction(+ : cut)
  for (int i = 0; i < n; ++i) {
    const double* u = U + 5 * i;
    double* du = dU + 5 * i;
    double a = 1.0;
    if (c > 0) {
      const double ir = 1.0 / u[0];
      const double vx = u[1] * ir, vy = u[2] * ir, vz = u[3] * ir, k = 0.5 * (vx * vx + vy * vy + vz * vz);
      const double p = gm1 * (u[4] - k * u[0]);
      const double dp = gm1 * (du[4] - vx * du[1] - vy * du[2] - vz * du[3] + k * du[0]);  // linearised
      const double f = std::max(std::fabs(du[0]) / u[0], std::fabs(dp) / p);
      if (f > c) a = c / f;
    }
    if (factor) factor[i] = a;
    if (a < 1.0) {
      for (int q = 0; q < 5; ++q) du[q] *= a;
      ++cut;
    }
  }
  return cut;
}

double Solver::norm_rho(const double* R) const {
  const int n = m.ncell;
  const int nb = (n + NB - 1) / NB;
  double* bs = const_cast<double*>(blocksum.data());
  const double iv2 = 1.0 / ref2[1];
#pragma omp parallel for schedule(static)
  for (int b = 0; b < nb; ++b) {
    double s = 0;
    int e = std::min(n, (b + 1) * NB);
    if (viscous) {
      // the momentum residual too (over the reference speed): a uniform start along a plate
      // has no density residual, only the wall's shear
      for (int c = b * NB; c < e; ++c) {
        const double* r = R + 5 * c;
        s += r[0] * r[0] + (r[1] * r[1] + r[2] * r[2] + r[3] * r[3]) * iv2;
      }
    } else {
      for (int c = b * NB; c < e; ++c) {
        double x = R[5 * c];
        s += x * x;
      }
    }
    bs[b] = s;
  }
  double s = 0;
  for (int b = 0; b < nb; ++b) s += bs[b];
  return std::sqrt(s / n) / mean_vol;
}

Coeffs Solver::forces() const {
  double F[3] = {0, 0, 0}, M[3] = {0, 0, 0};
  const double* p0 = cfg.moment;
  for (int b = 0; b < m.nbface; ++b) {
    if (m.btype[b] != BC_WALL) continue;
    int f = m.nface + b;
    double dp = (bp[b] - cfg.p_inf) * m.fA[f];
    const double* nb = &m.fn[3 * f];
    double fx = dp * nb[0], fy = dp * nb[1], fz = dp * nb[2];
    double rx = m.fxc[3 * f] - p0[0], ry = m.fxc[3 * f + 1] - p0[1], rz = m.fxc[3 * f + 2] - p0[2];
    F[0] += fx; F[1] += fy; F[2] += fz;
    M[0] += ry * fz - rz * fy;
    M[1] += rz * fx - rx * fz;
    M[2] += rx * fy - ry * fx;
  }
  double Fv[3] = {0, 0, 0}, Mv[3] = {0, 0, 0};
  if (viscous)
    for (int b = 0; b < m.nbface; ++b) {
      if (m.btype[b] != BC_WALL) continue;
      const int f = m.nface + b;
      const double A = m.fA[f];
      const double fx = tauw[3 * b] * A, fy = tauw[3 * b + 1] * A, fz = tauw[3 * b + 2] * A;
      const double rx = m.fxc[3 * f] - p0[0], ry = m.fxc[3 * f + 1] - p0[1], rz = m.fxc[3 * f + 2] - p0[2];
      Fv[0] += fx; Fv[1] += fy; Fv[2] += fz;
      Mv[0] += ry * fz - rz * fy;
      Mv[1] += rz * fx - rx * fz;
      Mv[2] += rx * fy - ry * fx;
    }
  Coeffs co;
  double qs = qinf * cfg.ref_area;
  double sf = cfg.symmetry_factor;
  if (!(qs > 0)) qs = 1.0;
  for (int k = 0; k < 3; ++k) {
    co.c[k] = sf * F[k] / qs;
    co.c[3 + k] = sf * M[k] / (qs * cfg.ref_length);
  }
  if (viscous)
    for (int k = 0; k < 3; ++k) {
      co.cv[k] = sf * Fv[k] / qs;
      co.cv[3 + k] = sf * Mv[k] / (qs * cfg.ref_length);
      co.c[k] += co.cv[k];
      co.c[3 + k] += co.cv[3 + k];
    }
  if (sf > 1.5) {
    // symmetric half model (symmetry plane y = 0, symmetry_factor 2): the full body has no side
    // force and no rolling or yawing moment
    co.c[1] = 0.0;
    co.c[3] = 0.0;
    co.c[5] = 0.0;
    co.cv[1] = 0.0;
    co.cv[3] = 0.0;
    co.cv[5] = 0.0;
  }
  return co;
}
