// Solver::residual: primitive states, boundary states, gradients and limiter, face fluxes
// (interior, boundary), the gather per cell and the wall normal-momentum blocks. One pass of
// OpenMP loops; every loop writes per-face or per-cell results, so it is thread-count independent.
#include <omp.h>

#include <type_traits>

#include "flux_jacobian.hpp"
#include "limiter.hpp"
#include "numerics.hpp"
#include "solver.hpp"

using namespace fosc;

// Characteristic far-field ghost state (Riemann invariants; supersonic in/out) for interior state WL.
void Solver::farfield_state(const double* WL, const double* ni, double vn, double* WR) const {
  // flux_jacobian.hpp: the same function gives its Jacobian; viscous flow: pressure outlet
  farfield_ghost(WL, ni, vn, Winf, g, WR, viscous);
}

void Solver::residual(const double* U, const Frame& fr, int order) {
  forget_sgs_sums();  // new W, lambda A, normals
  const int n = m.ncell, nfi = m.nface, nf = m.nface + m.nbface, nbf = m.nbface;
  const double gm1 = g - 1.0;
  const bool second = order == 2;
  const bool lim = cfg.limiter != LIMITER_NONE;
  const bool lim_smooth = cfg.limiter == LIMITER_VENKAT_DIFFERENTIABLE;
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
  // face f at this frame: inertial normal and grid speed (kept for the implicit sweeps)
  auto face_motion = [&](int f, double* ni, double& vn) {
    const double* nb = &m.fn[3 * f];
    inertial_normal(fr, nb, ni);
    vn = face_grid_speed(fr, nb, m.fSg[f]);
    nIp[3 * f] = ni[0]; nIp[3 * f + 1] = ni[1]; nIp[3 * f + 2] = ni[2];
    vnp[f] = vn;
  };
  // Riemann flux F (per unit area, returned) of face f; stores F A and lambda A
  auto face_flux = [&](int f, const double* WL, const double* WR, const double* ni, double vn, double* F) {
    double lam;
    if (use_roe) roe(WL, WR, ni, vn, g, F, lam);
    else hllc(WL, WR, ni, vn, g, F, lam);
    const double A = m.fA[f];
    double* fo = Fp + 5 * f;
    for (int k = 0; k < 5; ++k) fo[k] = F[k] * A;
    Lp[f] = lam * A;
  };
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
        inertial_normal(fr, nb, ni);
        const double vn = face_grid_speed(fr, nb, m.fSg[f]);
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
        // differentiable limiter: soft extremes (limiter.hpp) in the same pass as mn/mx
        const bool soft = lim_smooth && !frozen;
        const double hk = kfac * m.hcell[c], e3 = hk * hk * hk;
        double up[5] = {0, 0, 0, 0, 0}, dn[5] = {0, 0, 0, 0, 0}, sw[5] = {1, 1, 1, 1, 1}, isw[5] = {1, 1, 1, 1, 1};
        if (soft)
          for (int k = 0; k < 5; ++k) {
            sw[k] = smooth_limiter::extreme_scale * std::sqrt(e3 * r2[k]);
            isw[k] = 1.0 / sw[k];
          }
        if (use_ls) {
          // weighted least squares: g = Minv sum_j (dx_j / |dx_j|^2) (phi_j - phi_c)
          const double* xi = xcp + 3 * c;
          // sums by direction, each a run over the 5 variables: lets the compiler use SIMD across them
          double sx0[5] = {0, 0, 0, 0, 0}, sx1[5] = {0, 0, 0, 0, 0}, sx2[5] = {0, 0, 0, 0, 0};
          // soft_c: std::true_type for the differentiable limiter's soft extremes. A compile-time
          // switch: a run-time test inside the simd loop kept it from vectorising (the default
          // Venkatakrishnan residual was 27 % slower, ANF coarse, fosc-solver --bench)
          auto acc = [&](auto soft_c, const double* wj, double dx0, double dx1, double dx2, double iw) {
            dx0 *= iw; dx1 *= iw; dx2 *= iw;
#pragma omp simd
            for (int k = 0; k < 5; ++k) {
              double d = wj[k] - wi[k];
              sx0[k] += dx0 * d;
              sx1[k] += dx1 * d;
              sx2[k] += dx2 * d;
              mn[k] = std::min(mn[k], d);
              mx[k] = std::max(mx[k], d);
              if constexpr (decltype(soft_c)::value) {
                up[k] = smooth_limiter::soft_max_step(up[k], d, sw[k], isw[k]);
                dn[k] = smooth_limiter::soft_max_step(dn[k], -d, sw[k], isw[k]);
              }
            }
          };
          auto stencil = [&](auto soft_c) {
            for (int q = sts[c]; q < sts[c + 1]; ++q) {
              int j = stn[q];
              const double* xj = xcp + 3 * j;
              acc(soft_c, Wp + 5 * j, xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2], (double)stw[q]);
            }
            for (int h = h0; h < h1; ++h)
              if (hnb[h] < 0) {
                const double* dx = hdx + 3 * h;
                acc(soft_c, Wbp + 5 * (hface[h] - nfi), dx[0], dx[1], dx[2], ls_weight(dx));
              }
          };
          if (soft) stencil(std::true_type{});
          else stencil(std::false_type{});
          const double* o = lsi + 6 * c;
          for (int k = 0; k < 5; ++k) {
            gr[3 * k] = o[0] * sx0[k] + o[1] * sx1[k] + o[2] * sx2[k];
            gr[3 * k + 1] = o[1] * sx0[k] + o[3] * sx1[k] + o[4] * sx2[k];
            gr[3 * k + 2] = o[2] * sx0[k] + o[4] * sx1[k] + o[5] * sx2[k];
          }
        } else {
          auto faces = [&](auto soft_c) {  // soft_c as above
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
                if constexpr (decltype(soft_c)::value) {
                  up[k] = smooth_limiter::soft_max_step(up[k], d, sw[k], isw[k]);
                  dn[k] = smooth_limiter::soft_max_step(dn[k], -d, sw[k], isw[k]);
                }
              }
            }
          };
          if (soft) faces(std::true_type{});
          else faces(std::false_type{});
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
          double psi[5] = {1, 1, 1, 1, 1};
          if (lim_smooth) {
            // limiter.hpp: the soft extremes (above), then the faces
            smooth_limiter::Differentiable sl[5] = {
                smooth_limiter::Differentiable(e3 * r2[0]), smooth_limiter::Differentiable(e3 * r2[1]),
                smooth_limiter::Differentiable(e3 * r2[2]), smooth_limiter::Differentiable(e3 * r2[3]),
                smooth_limiter::Differentiable(e3 * r2[4])};
            for (int k = 0; k < 5; ++k) sl[k].faces_begin(up[k], -dn[k]);
            for (int h = h0; h < h1; ++h) {
              const double* dx = hdx + 3 * h;
              for (int k = 0; k < 5; ++k) sl[k].face(gr[3 * k] * dx[0] + gr[3 * k + 1] * dx[1] + gr[3 * k + 2] * dx[2]);
            }
            for (int k = 0; k < 5; ++k) psi[k] = sl[k].psi();
          } else {
            for (int h = h0; h < h1; ++h) {
              const double* dx = hdx + 3 * h;
              for (int k = 0; k < 5; ++k) {
                double d2 = gr[3 * k] * dx[0] + gr[3 * k + 1] * dx[1] + gr[3 * k + 2] * dx[2];
                double p = venkatakrishnan_face(mn[k], mx[k], d2, e3 * r2[k], 1e-14 * std::sqrt(r2[k]));
                psi[k] = std::min(psi[k], p);
              }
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
      double ni[3], vn;
      face_motion(f, ni, vn);
      double WL[5], WR[5];
      const double* wl = Wp + 5 * L;
      const double* wr = Wp + 5 * R;
      if (second) {
        reconstruct_face(wl, Gp + 15 * L, &m.fdxL[3 * f], WL);
        reconstruct_face(wr, Gp + 15 * R, &m.fdxR[3 * f], WR);
      } else {
        for (int k = 0; k < 5; ++k) { WL[k] = wl[k]; WR[k] = wr[k]; }
      }
      double F[5];
      face_flux(f, WL, WR, ni, vn, F);
    }
    // boundary faces
#pragma omp for schedule(static)
    for (int f = nfi; f < nf; ++f) {
      const int b = f - nfi, L = m.fL[f], bt = m.btype[b];
      double ni[3], vn;
      face_motion(f, ni, vn);
      double WL[5], WR[5];
      const double* wl = Wp + 5 * L;
      if (second) {
        reconstruct_face(wl, Gp + 15 * L, &m.fdxL[3 * f], WL);
      } else {
        for (int k = 0; k < 5; ++k) WL[k] = wl[k];
      }
      if (bt == BC_WALL || bt == BC_SYMMETRY) {
        mirror_ghost(WL, ni, vn, WR);
      } else if (bt == BC_OUTFLOW) {
        for (int k = 0; k < 5; ++k) WR[k] = WL[k];
      } else {  // characteristic far field
        farfield_state(WL, ni, vn, WR);
      }
      double F[5];
      face_flux(f, WL, WR, ni, vn, F);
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
  if (viscous) viscous_residual(fr);
}
