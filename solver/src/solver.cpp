// Residual, LU-SGS and helpers. All loops are deterministic: face loops write per-face
// results, cell loops gather in a fixed order, reductions use fixed blocks.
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
  norm_kind = std::getenv("FOSC_NORM") ? std::atoi(std::getenv("FOSC_NORM")) : 1;
}

void Solver::set_uniform(double* U) const {
  for (int c = 0; c < m.ncell; ++c)
    for (int k = 0; k < 5; ++k) U[5 * c + k] = Uinf[k];
}

static inline void rotate(const Frame& fr, const double* nb, double* ni) {
  ni[0] = nb[0] * fr.c + nb[2] * fr.s;
  ni[1] = nb[1];
  ni[2] = -nb[0] * fr.s + nb[2] * fr.c;
}

// Characteristic far-field ghost state (Riemann invariants; supersonic in/out) for interior state WL.
void Solver::farfield_state(const double* WL, const double* ni, double vn, double* WR) const {
  const double gm1 = g - 1.0;
  double ci = std::sqrt(g * WL[4] / WL[0]);
  double cinf = std::sqrt(g * Winf[4] / Winf[0]);
  double uni = WL[1] * ni[0] + WL[2] * ni[1] + WL[3] * ni[2];
  double uninf = Winf[1] * ni[0] + Winf[2] * ni[1] + Winf[3] * ni[2];
  double qi = uni - vn, qinf_n = uninf - vn;
  if (qinf_n <= -cinf) {
    for (int k = 0; k < 5; ++k) WR[k] = Winf[k];
  } else if (qi >= ci) {
    for (int k = 0; k < 5; ++k) WR[k] = WL[k];
  } else {
    double Rp = qi + 2.0 * ci / gm1, Rm = qinf_n - 2.0 * cinf / gm1;
    double qb = 0.5 * (Rp + Rm), cb = 0.25 * gm1 * (Rp - Rm);
    const double* ref = qb < 0 ? Winf : WL;
    double unref = qb < 0 ? uninf : uni;
    double s = ref[4] / std::pow(ref[0], g);
    double rb = std::pow(cb * cb / (g * s), 1.0 / gm1);
    double pb = rb * cb * cb / g;
    WR[0] = rb;
    for (int d = 0; d < 3; ++d) WR[1 + d] = ref[1 + d] + (qb + vn - unref) * ni[d];
    WR[4] = pb;
  }
}

void Solver::residual(const double* U, const Frame& fr, int order) {
  const int n = m.ncell, nfi = m.nface, nf = m.nface + m.nbface, nbf = m.nbface;
  const double gm1 = g - 1.0;
  const bool second = order == 2;
  const bool lim = cfg.limiter;
  const bool use_roe = cfg.flux == "roe";
  const double kfac = cfg.venkat_k / cfg.ref_length;
  double* Wp = W.data();
  double* Gp = G.data();
  double* Wbp = Wb.data();
  double* Psp = Psi.data();
  const bool frozen = limiter_frozen;
  double* Fp = flux.data();
  double* Lp = lamA.data();
  double* nIp = nI.data();
  double* vnp = vnf.data();
  double* Rp = Res.data();
  double* Dp = Dsum.data();
  double* Dap = Dall.data();
  const char* wallf_ = wallf.data();
  const int* hs = m.hf_start.data();
  const int* hnb = m.hf_nb.data();
  const int* hface = m.hf_face.data();
  const double* hw = m.hf_w.data();
  const bool use_ls = cfg.gradient == 0;
  const int* sts = m.st_start.data();
  const int* stn = m.st_nb.data();
  const float* stw = m.st_w.data();
  const double* lsi = m.ls_inv.data();
  const double* xcp = m.xc.data();
  const double* hdx = m.hf_dx.data();
  const double* r2 = ref2.data();
#pragma omp parallel
  {
#pragma omp for schedule(static)
    for (int c = 0; c < n; ++c) {
      const double* u = U + 5 * c;
      double* w = Wp + 5 * c;
      double ir = 1.0 / u[0];
      w[0] = u[0];
      w[1] = u[1] * ir;
      w[2] = u[2] * ir;
      w[3] = u[3] * ir;
      w[4] = gm1 * (u[4] - 0.5 * (u[1] * w[1] + u[2] * w[2] + u[3] * w[3]));
    }
    if (second) {
      // first-order boundary states (the boundary points of the gradient stencil):
      // wall/symmetry: cell state with the relative normal velocity removed (= mean of the cell
      // and its mirror ghost); far field: characteristic state; outflow: the cell state.
#pragma omp for schedule(static)
      for (int b = 0; b < nbf; ++b) {
        const int f = nfi + b, L = m.fL[f], bt = m.btype[b];
        const double* nb = &m.fn[3 * f];
        const double* wl = Wp + 5 * L;
        double* wb = Wbp + 5 * b;
        if (bt == BC_OUTFLOW) {
          for (int k = 0; k < 5; ++k) wb[k] = wl[k];
          continue;
        }
        double ni[3];
        rotate(fr, nb, ni);
        double vn = fr.vb[0] * nb[0] + fr.vb[1] * nb[1] + fr.vb[2] * nb[2] + fr.om * m.fSg[f];
        if (bt == BC_WALL || bt == BC_SYMMETRY) {
          double qr = wl[1] * ni[0] + wl[2] * ni[1] + wl[3] * ni[2] - vn;
          wb[0] = wl[0];
          for (int d = 0; d < 3; ++d) wb[1 + d] = wl[1 + d] - qr * ni[d];
          wb[4] = wl[4];
        } else {
          farfield_state(wl, ni, vn, wb);
        }
      }
#pragma omp for schedule(static)
      for (int c = 0; c < n; ++c) {
        const double* wi = Wp + 5 * c;
        double gr[15] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
        double mn[5] = {0, 0, 0, 0, 0}, mx[5] = {0, 0, 0, 0, 0};
        const int h0 = hs[c], h1 = hs[c + 1];
        if (use_ls) {
          // weighted least squares: g = Minv sum_j (dx_j / |dx_j|^2) (phi_j - phi_c)
          const double* xi = xcp + 3 * c;
          // sums by direction, each a run over the 5 variables: lets the compiler use SIMD across them
          double sx0[5] = {0, 0, 0, 0, 0}, sx1[5] = {0, 0, 0, 0, 0}, sx2[5] = {0, 0, 0, 0, 0};
          auto acc = [&](const double* wj, double dx0, double dx1, double dx2, double iw) {
            dx0 *= iw; dx1 *= iw; dx2 *= iw;
#pragma omp simd
            for (int k = 0; k < 5; ++k) {
              double d = wj[k] - wi[k];
              sx0[k] += dx0 * d;
              sx1[k] += dx1 * d;
              sx2[k] += dx2 * d;
              mn[k] = std::min(mn[k], d);
              mx[k] = std::max(mx[k], d);
            }
          };
          for (int q = sts[c]; q < sts[c + 1]; ++q) {
            int j = stn[q];
            const double* xj = xcp + 3 * j;
            acc(Wp + 5 * j, xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2], (double)stw[q]);
          }
          for (int h = h0; h < h1; ++h)
            if (hnb[h] < 0) {
              const double* dx = hdx + 3 * h;
              acc(Wbp + 5 * (hface[h] - nfi), dx[0], dx[1], dx[2], 1.0 / (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]));
            }
          const double* o = lsi + 6 * c;
          for (int k = 0; k < 5; ++k) {
            gr[3 * k] = o[0] * sx0[k] + o[1] * sx1[k] + o[2] * sx2[k];
            gr[3 * k + 1] = o[1] * sx0[k] + o[3] * sx1[k] + o[4] * sx2[k];
            gr[3 * k + 2] = o[2] * sx0[k] + o[4] * sx1[k] + o[5] * sx2[k];
          }
        } else {
          for (int h = h0; h < h1; ++h) {
            int j = hnb[h];
            const double* wj = j >= 0 ? Wp + 5 * j : Wbp + 5 * (hface[h] - nfi);
            const double* wt = hw + 3 * h;
            for (int k = 0; k < 5; ++k) {
              double d = wj[k] - wi[k];
              gr[3 * k] += wt[0] * d;
              gr[3 * k + 1] += wt[1] * d;
              gr[3 * k + 2] += wt[2] * d;
              mn[k] = std::min(mn[k], d);
              mx[k] = std::max(mx[k], d);
            }
          }
        }
        double* go = Gp + 15 * c;
        double* ps = Psp + 5 * c;
        if (lim && frozen) {
          for (int k = 0; k < 5; ++k) {
            double p = ps[k];
            go[3 * k] = gr[3 * k] * p;
            go[3 * k + 1] = gr[3 * k + 1] * p;
            go[3 * k + 2] = gr[3 * k + 2] * p;
          }
        } else if (lim) {
          double hk = kfac * m.hcell[c];
          double e3 = hk * hk * hk;
          double psi[5] = {1, 1, 1, 1, 1};
          for (int h = h0; h < h1; ++h) {
            const double* dx = hdx + 3 * h;
            for (int k = 0; k < 5; ++k) {
              double d2 = gr[3 * k] * dx[0] + gr[3 * k + 1] * dx[1] + gr[3 * k + 2] * dx[2];
              double e2 = e3 * r2[k];
              double p;
              if (d2 > 1e-14 * std::sqrt(r2[k])) p = venkat(mx[k], d2, e2);
              else if (d2 < -1e-14 * std::sqrt(r2[k])) p = venkat(mn[k], d2, e2);
              else p = 1.0;
              psi[k] = std::min(psi[k], p);
            }
          }
          for (int k = 0; k < 5; ++k) {
            double p = std::max(0.0, psi[k]);
            ps[k] = p;
            go[3 * k] = gr[3 * k] * p;
            go[3 * k + 1] = gr[3 * k + 1] * p;
            go[3 * k + 2] = gr[3 * k + 2] * p;
          }
        } else {
          for (int k = 0; k < 15; ++k) go[k] = gr[k];
        }
      }
    }
    // interior faces
#pragma omp for schedule(static)
    for (int f = 0; f < nfi; ++f) {
      const int L = m.fL[f], R = m.fR[f];
      const double* nb = &m.fn[3 * f];
      double ni[3];
      rotate(fr, nb, ni);
      double vn = fr.vb[0] * nb[0] + fr.vb[1] * nb[1] + fr.vb[2] * nb[2] + fr.om * m.fSg[f];
      nIp[3 * f] = ni[0]; nIp[3 * f + 1] = ni[1]; nIp[3 * f + 2] = ni[2];
      vnp[f] = vn;
      double WL[5], WR[5];
      const double* wl = Wp + 5 * L;
      const double* wr = Wp + 5 * R;
      if (second) {
        const double* gl = Gp + 15 * L;
        const double* gr = Gp + 15 * R;
        const double* dl = &m.fdxL[3 * f];
        const double* dr = &m.fdxR[3 * f];
        for (int k = 0; k < 5; ++k) {
          WL[k] = wl[k] + gl[3 * k] * dl[0] + gl[3 * k + 1] * dl[1] + gl[3 * k + 2] * dl[2];
          WR[k] = wr[k] + gr[3 * k] * dr[0] + gr[3 * k + 1] * dr[1] + gr[3 * k + 2] * dr[2];
        }
        if (!(WL[0] > 0 && WL[4] > 0)) for (int k = 0; k < 5; ++k) WL[k] = wl[k];
        if (!(WR[0] > 0 && WR[4] > 0)) for (int k = 0; k < 5; ++k) WR[k] = wr[k];
      } else {
        for (int k = 0; k < 5; ++k) { WL[k] = wl[k]; WR[k] = wr[k]; }
      }
      double F[5], lam;
      if (use_roe) roe(WL, WR, ni, vn, g, F, lam);
      else hllc(WL, WR, ni, vn, g, F, lam);
      const double A = m.fA[f];
      double* fo = Fp + 5 * f;
      for (int k = 0; k < 5; ++k) fo[k] = F[k] * A;
      Lp[f] = lam * A;
    }
    // boundary faces
#pragma omp for schedule(static)
    for (int f = nfi; f < nf; ++f) {
      const int b = f - nfi, L = m.fL[f], bt = m.btype[b];
      const double* nb = &m.fn[3 * f];
      double ni[3];
      rotate(fr, nb, ni);
      double vn = fr.vb[0] * nb[0] + fr.vb[1] * nb[1] + fr.vb[2] * nb[2] + fr.om * m.fSg[f];
      nIp[3 * f] = ni[0]; nIp[3 * f + 1] = ni[1]; nIp[3 * f + 2] = ni[2];
      vnp[f] = vn;
      double WL[5], WR[5];
      const double* wl = Wp + 5 * L;
      if (second) {
        const double* gl = Gp + 15 * L;
        const double* dl = &m.fdxL[3 * f];
        for (int k = 0; k < 5; ++k) WL[k] = wl[k] + gl[3 * k] * dl[0] + gl[3 * k + 1] * dl[1] + gl[3 * k + 2] * dl[2];
        if (!(WL[0] > 0 && WL[4] > 0)) for (int k = 0; k < 5; ++k) WL[k] = wl[k];
      } else {
        for (int k = 0; k < 5; ++k) WL[k] = wl[k];
      }
      if (bt == BC_WALL || bt == BC_SYMMETRY) {
        double qr = WL[1] * ni[0] + WL[2] * ni[1] + WL[3] * ni[2] - vn;
        WR[0] = WL[0];
        WR[1] = WL[1] - 2 * qr * ni[0];
        WR[2] = WL[2] - 2 * qr * ni[1];
        WR[3] = WL[3] - 2 * qr * ni[2];
        WR[4] = WL[4];
      } else if (bt == BC_OUTFLOW) {
        for (int k = 0; k < 5; ++k) WR[k] = WL[k];
      } else {  // characteristic far field
        farfield_state(WL, ni, vn, WR);
      }
      double F[5], lam;
      if (use_roe) roe(WL, WR, ni, vn, g, F, lam);
      else hllc(WL, WR, ni, vn, g, F, lam);
      const double A = m.fA[f];
      double* fo = Fp + 5 * f;
      for (int k = 0; k < 5; ++k) fo[k] = F[k] * A;
      Lp[f] = lam * A;
      bp[b] = F[1] * ni[0] + F[2] * ni[1] + F[3] * ni[2];  // face pressure (wall: u_rel.n = 0)
    }
    // gather
#pragma omp for schedule(static)
    for (int c = 0; c < n; ++c) {
      double r0 = 0, r1 = 0, r2_ = 0, r3 = 0, r4 = 0, ds = 0, dw = 0;
      for (int h = hs[c]; h < hs[c + 1]; ++h) {
        int f = hface[h], j = hnb[h];
        const double* fo = Fp + 5 * f;
        if (j >= 0 && j < c) {
          r0 -= fo[0]; r1 -= fo[1]; r2_ -= fo[2]; r3 -= fo[3]; r4 -= fo[4];
        } else {
          r0 += fo[0]; r1 += fo[1]; r2_ += fo[2]; r3 += fo[3]; r4 += fo[4];
        }
        if (f < nfi || !wallf_[f - nfi]) ds += Lp[f];
        else dw += Lp[f];
      }
      double* r = Rp + 5 * c;
      r[0] = r0; r[1] = r1; r[2] = r2_; r[3] = r3; r[4] = r4;
      Dp[c] = ds;
      Dap[c] = ds + dw;
    }
    // wall / symmetry faces: their flux depends on U_c through the pressure only; their
    // implicit contribution is the normal-momentum block 2 lambda A n n^T (not a scalar).
#pragma omp for schedule(static)
    for (int k = 0; k < (int)wlist.size(); ++k) {
      int c = wlist[k];
      double M[6] = {0, 0, 0, 0, 0, 0};
      for (int h = hs[c]; h < hs[c + 1]; ++h) {
        int f = hface[h];
        if (f < nfi || !wallf_[f - nfi]) continue;
        const double* ni = nIp + 3 * f;
        double l2 = 2.0 * Lp[f];
        M[0] += l2 * ni[0] * ni[0]; M[1] += l2 * ni[0] * ni[1]; M[2] += l2 * ni[0] * ni[2];
        M[3] += l2 * ni[1] * ni[1]; M[4] += l2 * ni[1] * ni[2]; M[5] += l2 * ni[2] * ni[2];
      }
      for (int q = 0; q < 6; ++q) Dn[6 * k + q] = M[q];
    }
  }
}

void Solver::prepare_wall_diag(const double* D, double fac) {
#pragma omp parallel for schedule(static)
  for (int k = 0; k < (int)wlist.size(); ++k) {
    int c = wlist[k];
    const double* n = &Dn[6 * k];
    double a = D[c] + fac * n[0], b = fac * n[1], cc = fac * n[2], d = D[c] + fac * n[3], e = fac * n[4],
           f = D[c] + fac * n[5];
    double i00 = d * f - e * e, i01 = cc * e - b * f, i02 = b * e - cc * d;
    double i11 = a * f - cc * cc, i12 = b * cc - a * e, i22 = a * d - b * b;
    double inv = 1.0 / (a * i00 + b * i01 + cc * i02);
    double* o = &Minv[6 * k];
    o[0] = i00 * inv; o[1] = i01 * inv; o[2] = i02 * inv; o[3] = i11 * inv; o[4] = i12 * inv; o[5] = i22 * inv;
  }
}

void Solver::lusgs(const double* rhs, const double* D, double* dU) {
  const int ncol = (int)m.colour_start.size() - 1;
  const int* hs = m.hf_start.data();
  const int* hnb = m.hf_nb.data();
  const int* hface = m.hf_face.data();
  const double* Wp = W.data();
  const double* nIp = nI.data();
  const double* vnp = vnf.data();
  const double* Lp = lamA.data();
  const double* Ap = m.fA.data();
  const double gg = g;
  const int* wcell_ = wcell.data();
  (void)wcell_;
#pragma omp parallel
  {
    for (int col = 0; col < ncol; ++col) {
#pragma omp for schedule(dynamic, 1)
      for (int bk = m.colour_start[col]; bk < m.colour_start[col + 1]; ++bk) {
        for (int c = m.block_start[bk]; c < m.block_start[bk + 1]; ++c) {
          double r[5];
          for (int k = 0; k < 5; ++k) r[k] = rhs[5 * c + k];
          for (int h = hs[c]; h < hs[c + 1]; ++h) {
            int j = hnb[h];
            if (j < 0 || j > c) continue;
            int f = hface[h];
            // outward normal of c is -n_f (c is the right cell of f since j < c)
            double n[3] = {-nIp[3 * f], -nIp[3 * f + 1], -nIp[3 * f + 2]};
            double dF[5];
            jac_vec(Wp + 5 * j, n, -vnp[f], gg, dU + 5 * j, dF);
            double A = Ap[f], la = Lp[f];
            for (int k = 0; k < 5; ++k) r[k] -= 0.5 * (A * dF[k] - la * dU[5 * j + k]);
          }
          double id = 1.0 / D[c];
          int wk = wcell[c];
          if (wk < 0) {
            for (int k = 0; k < 5; ++k) dU[5 * c + k] = r[k] * id;
          } else {
            const double* o = &Minv[6 * wk];
            dU[5 * c] = r[0] * id;
            dU[5 * c + 1] = o[0] * r[1] + o[1] * r[2] + o[2] * r[3];
            dU[5 * c + 2] = o[1] * r[1] + o[3] * r[2] + o[4] * r[3];
            dU[5 * c + 3] = o[2] * r[1] + o[4] * r[2] + o[5] * r[3];
            dU[5 * c + 4] = r[4] * id;
          }
        }
      }
    }
    for (int col = ncol - 1; col >= 0; --col) {
#pragma omp for schedule(dynamic, 1)
      for (int bk = m.colour_start[col]; bk < m.colour_start[col + 1]; ++bk) {
        for (int c = m.block_start[bk + 1] - 1; c >= m.block_start[bk]; --c) {
          double r[5] = {0, 0, 0, 0, 0};
          for (int h = hs[c]; h < hs[c + 1]; ++h) {
            int j = hnb[h];
            if (j <= c) continue;  // also skips boundary (-1)
            int f = hface[h];
            const double* n = nIp + 3 * f;  // c is the left cell
            double dF[5];
            jac_vec(Wp + 5 * j, n, vnp[f], gg, dU + 5 * j, dF);
            double A = Ap[f], la = Lp[f];
            for (int k = 0; k < 5; ++k) r[k] += 0.5 * (A * dF[k] - la * dU[5 * j + k]);
          }
          double id = 1.0 / D[c];
          int wk = wcell[c];
          if (wk < 0) {
            for (int k = 0; k < 5; ++k) dU[5 * c + k] -= r[k] * id;
          } else {
            const double* o = &Minv[6 * wk];
            dU[5 * c] -= r[0] * id;
            dU[5 * c + 1] -= o[0] * r[1] + o[1] * r[2] + o[2] * r[3];
            dU[5 * c + 2] -= o[1] * r[1] + o[3] * r[2] + o[4] * r[3];
            dU[5 * c + 3] -= o[2] * r[1] + o[4] * r[2] + o[5] * r[3];
            dU[5 * c + 4] -= r[4] * id;
          }
        }
      }
    }
  }
}

// Additional symmetric Gauss-Seidel sweeps on (D + O) dU = rhs after lusgs() (which is the first
// sweep from dU = 0): every cell uses the latest dU of all its neighbours. Same colouring as lusgs,
// so the result is independent of the thread count.
void Solver::sgs_sweeps(const double* rhs, const double* D, double* dU, int nsweep) {
  const int ncol = (int)m.colour_start.size() - 1;
  const int* hs = m.hf_start.data();
  const int* hnb = m.hf_nb.data();
  const int* hface = m.hf_face.data();
  const double* Wp = W.data();
  const double* nIp = nI.data();
  const double* vnp = vnf.data();
  const double* Lp = lamA.data();
  const double* Ap = m.fA.data();
  const double gg = g;
  auto relax = [&](int c) {
    double r[5];
    for (int k = 0; k < 5; ++k) r[k] = rhs[5 * c + k];
    for (int h = hs[c]; h < hs[c + 1]; ++h) {
      int j = hnb[h];
      if (j < 0) continue;
      int f = hface[h];
      double sg = j < c ? -1.0 : 1.0;  // outward normal of c
      double n[3] = {sg * nIp[3 * f], sg * nIp[3 * f + 1], sg * nIp[3 * f + 2]};
      double dF[5];
      jac_vec(Wp + 5 * j, n, sg * vnp[f], gg, dU + 5 * j, dF);
      double A = Ap[f], la = Lp[f];
      for (int k = 0; k < 5; ++k) r[k] -= 0.5 * (A * dF[k] - la * dU[5 * j + k]);
    }
    double id = 1.0 / D[c];
    int wk = wcell[c];
    if (wk < 0) {
      for (int k = 0; k < 5; ++k) dU[5 * c + k] = r[k] * id;
    } else {
      const double* o = &Minv[6 * wk];
      dU[5 * c] = r[0] * id;
      dU[5 * c + 1] = o[0] * r[1] + o[1] * r[2] + o[2] * r[3];
      dU[5 * c + 2] = o[1] * r[1] + o[3] * r[2] + o[4] * r[3];
      dU[5 * c + 3] = o[2] * r[1] + o[4] * r[2] + o[5] * r[3];
      dU[5 * c + 4] = r[4] * id;
    }
  };
#pragma omp parallel
  for (int sw = 0; sw < nsweep; ++sw) {
    for (int col = 0; col < ncol; ++col) {
#pragma omp for schedule(dynamic, 1)
      for (int bk = m.colour_start[col]; bk < m.colour_start[col + 1]; ++bk)
        for (int c = m.block_start[bk]; c < m.block_start[bk + 1]; ++c) relax(c);
    }
    for (int col = ncol - 1; col >= 0; --col) {
#pragma omp for schedule(dynamic, 1)
      for (int bk = m.colour_start[col]; bk < m.colour_start[col + 1]; ++bk)
        for (int c = m.block_start[bk + 1] - 1; c >= m.block_start[bk]; --c) relax(c);
    }
  }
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

double Solver::norm_rho(const double* R) const {
  const int n = m.ncell;
  const int nb = (n + NB - 1) / NB;
  double* bs = const_cast<double*>(blocksum.data());
#pragma omp parallel for schedule(static)
  for (int b = 0; b < nb; ++b) {
    double s = 0;
    int e = std::min(n, (b + 1) * NB);
    if (norm_kind == 1) {
      for (int c = b * NB; c < e; ++c) {
        double x = R[5 * c];
        s += x * x;
      }
    } else {
      for (int c = b * NB; c < e; ++c) {
        double x = R[5 * c] / m.vol[c];
        s += x * x;
      }
    }
    bs[b] = s;
  }
  double s = 0;
  for (int b = 0; b < nb; ++b) s += bs[b];
  if (norm_kind == 1) return std::sqrt(s / n) / mean_vol;
  return std::sqrt(s / n);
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
  Coeffs co;
  double qs = qinf * cfg.ref_area;
  double sf = cfg.symmetry_factor;
  if (!(qs > 0)) qs = 1.0;
  for (int k = 0; k < 3; ++k) {
    co.c[k] = sf * F[k] / qs;
    co.c[3 + k] = sf * M[k] / (qs * cfg.ref_length);
  }
  if (sf > 1.5) {
    // symmetric half model (symmetry plane y = 0, symmetry_factor 2): the full body has no side
    // force and no rolling or yawing moment
    co.c[1] = 0.0;
    co.c[3] = 0.0;
    co.c[5] = 0.0;
  }
  return co;
}
