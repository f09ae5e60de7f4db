// The implicit update dU of the steady and the dual-time inner iterations (see driver.hpp).
#include <omp.h>

#include <algorithm>

#include "driver.hpp"
#include "krylov.hpp"

PseudoTimeUpdate::PseudoTimeUpdate(Solver& s) : S(s), D(s.m.ncell) {
  if (S.cfg.linear_solver == 1) K.reset(new Krylov(S));
}

PseudoTimeUpdate::~PseudoTimeUpdate() = default;

void PseudoTimeUpdate::new_step() {
  if (K) K->invalidate_jacobian();
}

void PseudoTimeUpdate::start_steady_newton(double r_switch) {
  res_switch = r_switch;
  if (K) return;  // linear_solver = gmres: Newton from the first iteration already
  Ks.reset(new Krylov(S));
}

void PseudoTimeUpdate::end_steady_newton() { Ks.reset(); }

void PseudoTimeUpdate::lusgs_solve(const double* rhs, double hom, double* dU) {
  S.prepare_wall_diag(D.data(), hom);
  S.lusgs(rhs, D.data(), dU);
  if (S.cfg.lusgs_sweeps > 1) S.sgs_sweeps(rhs, D.data(), dU, S.cfg.lusgs_sweeps - 1);
}

// A Newton step whose linear solve ended above this relative residual is replaced by LU-SGS
static const double kNewtonFailRel = 0.9;

int PseudoTimeUpdate::steady(const double* U, const Frame& fr, int order, const std::vector<double>& cflc,
                             double res0, double res, const double* rhs, double* dU) {
  const int n = S.m.ncell;
  const double hom = 0.5 * S.cfg.lusgs_omega;
  double* Dp = D.data();
  if (Ks) {
    // Newton stage after the LU-SGS start: SER from the residual at the switch, scaled per cell
    // by the local CFL's cut (cflc / cfl_max < 1 where updates were damped)
    Krylov* k = Ks.get();
    const double cs = k->ser_cfl(S.cfg.newton_cfl_start, res_switch, res, S.cfg.newton_cfl_max);
    const double icm = 1.0 / S.cfg.cfl_max;
#pragma omp parallel for schedule(static)
    for (int c = 0; c < n; ++c) {
      k->pt[c] = S.Dall[c] / (cs * std::min(1.0, cflc[c] * icm));
      Dp[c] = hom * S.Dsum[c] + k->pt[c];
    }
    S.prepare_wall_diag(Dp, hom);
    k->solve(U, fr, order, rhs, Dp, dU);
    if (k->last_rel <= kNewtonFailRel) return 1;
    // GMRES made (almost) no progress: measured on ANF coarse with gmres_max_iter 10, the
    // stagnating steps were ~0 and the forces then "settled" on a wrong state. Take this
    // iteration's update from LU-SGS (at the base evaluation again: the solve left a perturbed
    // one in S) and restart the SER from newton_cfl_start.
    S.residual(U, fr, order);
    ++k->n_res;
#pragma omp parallel for schedule(static)
    for (int c = 0; c < n; ++c) Dp[c] = hom * S.Dsum[c] + S.Dall[c] / cflc[c];
    lusgs_solve(rhs, hom, dU);
    // the Newton step's cut too: ANF coarse alpha 45 blew up (residual 0.24 -> 4e17) in the first
    // uncut LU-SGS replacement, the limiter frozen at a chattering state
    k->under_relax(U, dU);
    res_switch = res;
    return 2;
  }
  if (K) {
    // Newton-GMRES: pseudo-time CFL = local CFL x res0/res (SER), at most gmres_cfl_max
#pragma omp parallel for schedule(static)
    for (int c = 0; c < n; ++c) {
      K->pt[c] = S.Dall[c] / K->ser_cfl(cflc[c], res0, res);
      Dp[c] = hom * S.Dsum[c] + K->pt[c];
    }
    S.prepare_wall_diag(Dp, hom);
    K->solve(U, fr, order, rhs, Dp, dU);
    return 1;
  }
#pragma omp parallel for schedule(static)
  for (int c = 0; c < n; ++c) Dp[c] = hom * S.Dsum[c] + S.Dall[c] / cflc[c];
  lusgs_solve(rhs, hom, dU);
  return 0;
}

void PseudoTimeUpdate::inner(const double* U, const Frame& fr, int order, double dt, double a0, double r0, double r,
                             const double* rhs, double* dU) {
  const int n = S.m.ncell;
  const Mesh& mesh = S.m;
  double* Dp = D.data();
  if (K) {
    // Newton-GMRES: pseudo-time CFL = cfl_inner x r0/r (SER), at most gmres_cfl_max
    const double cf = K->ser_cfl(S.cfg.cfl_inner, r0, r);
#pragma omp parallel for schedule(static)
    for (int c = 0; c < n; ++c) {
      K->pt[c] = S.Dall[c] / cf + a0 * mesh.vol[c] / dt;
      Dp[c] = 0.5 * S.cfg.lusgs_omega * S.Dsum[c] + K->pt[c];
    }
    S.prepare_wall_diag(Dp, 0.5 * S.cfg.lusgs_omega);
    K->solve(U, fr, order, rhs, Dp, dU);
    return;
  }
#pragma omp parallel for schedule(static)
  for (int c = 0; c < n; ++c) {
    double v = mesh.vol[c] / dt;
    Dp[c] = 0.5 * S.cfg.lusgs_omega * S.Dsum[c] + S.Dall[c] / S.cfg.cfl_inner + a0 * v;
  }
  lusgs_solve(rhs, 0.5 * S.cfg.lusgs_omega, dU);
}
