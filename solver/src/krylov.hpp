// Newton-Krylov linear solver for the pseudo-time (steady) and dual-time (inner) iterations:
// restarted GMRES(m), right-preconditioned by one symmetric LU-SGS sweep, Jacobian-vector
// products by finite differences of the residual. Deterministic: all dot products sum fixed
// 1024-cell blocks serially in block order (independent of the thread count).
#pragma once
#include <vector>

#include "solver.hpp"

class Krylov {
 public:
  explicit Krylov(Solver& s);
  // One Newton step at the state U. Requires: the last S.residual() call was at (U, fr, order)
  // (the "base" evaluation). Solves
  //   (diag(pt) + dR/dU) dU = rhs,   pt[c] = V/dtau + a0 V/dt (filled by the caller)
  // to the relative tolerance cfg.gmres_tol (weighted 2-norm) within cfg.gmres_max_iter
  // iterations (0: gmres_restart), right-preconditioned by S.lusgs(., D) with the caller's
  // LU-SGS diagonal D (S.prepare_wall_diag already called for it).
  // Afterwards S.W, S.Res, S.bp ... hold a perturbed evaluation: forces and surface output must
  // come from a new base evaluation (as in the driver loops). Returns the GMRES iterations.
  int solve(const double* U, const Frame& fr, int order, const double* rhs, const double* D, double* dU);
  // switched evolution relaxation: cfl_base * r_ref / r, clipped to [cfl_base, cfg.gmres_cfl_max]
  double ser_cfl(double cfl_base, double r_ref, double r) const;
  std::vector<double> pt;  // per-cell diagonal of the operator (caller)

  long n_res = 0;    // residual evaluations for J v (and first-order bases)
  long n_iter = 0;   // GMRES iterations
  long n_solves = 0;
  double last_rel = 0;  // relative linear residual reached by the last solve

 private:
  double dot(const double* a, const double* b) const;
  void precond(const double* v, double* z);
  void matvec(const double* z, double* w);  // w = A z
  Solver& S;
  const Mesh& m;
  int n5;
  double wgt[5];
  std::vector<double> V, H, cs, sn, gv, y, R0, W0, L0, Up, z, w, blk;
  const double* Dp = nullptr;
  const double* Ub = nullptr;
  const Frame* frp = nullptr;
  int jv_order = 2, cur_order = 2;
  double urms = 0;
  bool dbg = false, par = true;
};
