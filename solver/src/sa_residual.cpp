// Spalart-Allmaras (model = sa; SA-neg of the NASA TMR, sa.hpp), solved segregated from the mean
// flow: after each mean-flow residual evaluation sa_residual() builds the SA residual and its
// implicit operator from that evaluation (W, the velocity gradients Vg, the face normals and grid
// speeds); after the mean-flow update sa_update() solves (diag + pseudo-time + off) dn = -R* by
// symmetric Gauss-Seidel sweeps on the LU-SGS colouring (thread-count independent) and updates
// nu_tilde; the next mean-flow residual takes mu_t = rho nu_tilde f_v1 from it (viscous_residual.cpp:
// a function of U and nu_tilde only, so a restart from both continues bit for bit).
//
// Discretisation, kinematic form (the TMR's, without the rho weighting of its conservative form):
// - convection u . grad nu_tilde: first-order upwind, sum over the faces where fluid enters the
//   cell of |q| (nu_tilde_c - nu_tilde_upwind), q the volume flux relative to the moving face;
// - diffusion (1/sigma) [div((nu + nu_tilde) grad nu_tilde) + c_b2 |grad nu_tilde|^2] as
//   (1/sigma) [(1 + c_b2) div(D_f grad) - c_b2 D_c laplacian] with the difference quotient
//   normal to each face (the thin-shear-layer distance of viscous.hpp), D of SA-neg
//   (sa::diffusion_coefficient; constant-nu approximation of the c_b2 term, as SU2 does);
// - source: sa::source at the cell (vorticity from the cell gradients, exact wall distance);
//   implicit part max(0, d(destruction - production)/dnu_tilde).
// Boundaries: wall nu_tilde = 0 (diffusion to the wall over the cell's wall distance); far field
// nu_tilde_inf = 3 nu_inf where fluid enters; symmetry and outflow: no flux.
#include <omp.h>

#include "sa.hpp"
#include "colour_sweep.hpp"
#include "solver.hpp"
#include "wall_distance.hpp"

using namespace fosc;
namespace fv = fosc::viscous;

void Solver::sa_setup() {
  const int n = m.ncell;
  std::vector<WallDistance::Triangle> tris;
  for (int b = 0; b < m.nbface; ++b) {
    if (m.btype[b] != BC_WALL) continue;
    const double* x = &m.bxyz[12 * (size_t)b];
    tris.push_back({x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]});
    tris.push_back({x[0], x[1], x[2], x[6], x[7], x[8], x[9], x[10], x[11]});  // degenerate for a triangle
  }
  if (tris.empty()) {
    dwall.assign(n, 1e30);  // no wall (e.g. the free-stream test): no wall destruction anywhere
  } else {
    WallDistance wd(std::move(tris));
    dwall = wd.distances(m.xc.data(), n);
  }
  const double T_inf = cfg.p_inf / (cfg.rho_inf * cfg.gas_constant);
  nu_inf = fv::sutherland(T_inf, gas) / cfg.rho_inf;
  nut.assign(n, 3.0 * nu_inf);
  nut_n = nut;
  nut_nm1 = nut;
  sa_res.assign(n, 0.0);
  sa_diag.assign(n, 0.0);
  sa_dn.assign(n, 0.0);
  sa_off.assign(m.hf_nb.size(), 0.0);
}

void Solver::sa_residual() {
  const int n = m.ncell, nfi = m.nface;
  const sa::Constants sc;
  const double nut_far = 3.0 * nu_inf;
#pragma omp parallel for schedule(static)
  for (int c = 0; c < n; ++c) {
    const double* wc = &W[5 * c];
    const double nuc = fv::sutherland(fv::temperature(wc, gas), gas) / wc[0];
    const double Dc = sa::diffusion_coefficient(nut[c], nuc, sc);
    double r = 0.0, dg = 0.0;
    for (int h = m.hf_start[c]; h < m.hf_start[c + 1]; ++h) {
      const int f = m.hf_face[h], j = m.hf_nb[h];
      const bool left = m.fL[f] == c;
      const double sg = left ? 1.0 : -1.0;
      const double* ni = &nI[3 * f];
      const double A = m.fA[f];
      double off = 0.0;
      if (j >= 0) {
        const double* wj = &W[5 * j];
        const double q = sg * (0.5 * ((wc[1] + wj[1]) * ni[0] + (wc[2] + wj[2]) * ni[1] + (wc[3] + wj[3]) * ni[2]) - vnf[f]) * A;
        if (q < 0) {
          r += -q * (nut[c] - nut[j]);
          dg += -q;
          off += q;
        }
        const double nuj = fv::sutherland(fv::temperature(wj, gas), gas) / wj[0];
        const double Df = sa::diffusion_coefficient(0.5 * (nut[c] + nut[j]), 0.5 * (nuc + nuj), sc);
        const double Sb[3] = {m.fn[3 * f] * A, m.fn[3 * f + 1] * A, m.fn[3 * f + 2] * A};
        const double k = ((1.0 + sc.cb2) * Df - sc.cb2 * Dc) * A / fv::tsl_distance(Sb, &m.xc[3 * m.fL[f]], &m.xc[3 * m.fR[f]]);
        r -= k * (nut[j] - nut[c]);
        const double kp = k > 0 ? k : 0.0;
        dg += kp;
        off -= kp;
      } else {
        const int b = f - nfi, bt = m.btype[b];
        if (bt == BC_WALL) {
          const double Df = sa::diffusion_coefficient(0.5 * nut[c], nuc, sc);
          const double k = ((1.0 + sc.cb2) * Df - sc.cb2 * Dc) * A / wdist[b];
          r += k * nut[c];
          dg += k > 0 ? k : 0.0;
        } else if (bt == BC_FARFIELD) {
          const double q = (wc[1] * ni[0] + wc[2] * ni[1] + wc[3] * ni[2] - vnf[f]) * A;
          if (q < 0) {
            r += -q * (nut[c] - nut_far);
            dg += -q;
          }
        }
      }
      sa_off[h] = off;
    }
    // source: vorticity |curl u| from the body-frame gradients (Vg: du_k/dx_d at 12 c + 3 k + d)
    const double* g = &Vg[12 * c];
    const double ox = g[7] - g[5], oy = g[2] - g[6], oz = g[3] - g[1];
    const double omega = std::sqrt(ox * ox + oy * oy + oz * oz);
    const sa::Source s = sa::source(nut[c], nuc, omega, dwall[c], 0.0, sc);
    const double V = m.vol[c];
    r -= V * (s.production - s.destruction);
    const double ds = s.destruction_dnut - s.production_dnut;
    dg += ds > 0 ? V * ds : 0.0;
    sa_res[c] = r;
    sa_diag[c] = dg;
  }
}

double Solver::sa_update(const double* pt, double dt, double a0, double a1, double a2) {
  const int n = m.ncell;
  std::vector<double> rhs(n), dia(n);
#pragma omp parallel for schedule(static)
  for (int c = 0; c < n; ++c) {
    double r = sa_res[c], d = sa_diag[c] + pt[c];
    if (dt > 0) {
      const double v = m.vol[c] / dt;
      r += v * (a0 * nut[c] - a1 * nut_n[c] + a2 * nut_nm1[c]);
      d += a0 * v;
    }
    rhs[c] = -r;
    dia[c] = d;
    sa_dn[c] = 0.0;
  }
  double* dn = sa_dn.data();
  auto relax = [&](int c, bool) {
    double r = rhs[c];
    for (int h = m.hf_start[c]; h < m.hf_start[c + 1]; ++h) {
      const int j = m.hf_nb[h];
      if (j >= 0) r -= sa_off[h] * dn[j];
    }
    dn[c] = r / dia[c];
  };
  symmetric_colour_sweeps(m, 2, relax);
  double s = 0.0;
  for (int c = 0; c < n; ++c) {
    nut[c] += dn[c];
    s += rhs[c] * rhs[c];
  }
  return std::sqrt(s / n) / mean_vol;
}

double Solver::sa_norm() const {
  double s = 0.0;
  for (int c = 0; c < m.ncell; ++c) s += sa_res[c] * sa_res[c];
  return std::sqrt(s / m.ncell) / mean_vol;
}
