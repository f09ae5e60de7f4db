// Linearised frequency domain (LFD): small harmonic rigid motion about the converged steady
// state, one complex linear solve per mode. See docs/lfd.md.
//
// Semi-discrete system (as the time domain): V dU/dt + R(U, p(t)) = 0, p = frame parameters of
// solver.hpp (theta, theta_dot, pivot velocity v; the pivot displacement d does not enter R).
// With U = U0 + Re(U_hat e^{iwt}), p = p0 + Re(p_hat e^{iwt}), p0 = 0:
//   (s V + J) U_hat = -R_p p_hat,   s = i w (or BDF2's symbol),   J = dR/dU (U0, p0), second
// order, the limiter linearised (lfd_limiter = linearised) or frozen at the steady state's values,
// solved as the real 2x2-block system [J + sr V, -si V; si V, J + sr V] [Ur; Ui] = -[br; bi] by
// GMRES-DR (deflated restarts, lfd_deflate; or LGMRES, lfd_augment), right-preconditioned on each half by LU-SGS sweeps or the block ILU(0) of the
// first-order Jacobian (lfd_preconditioner). The C++ side knows no motion formulas:
// the complex amplitudes p_hat per mode come from the lfd file (written from fosc/motion.py).
#pragma once
#include <string>
#include <vector>

#include "solver.hpp"

struct LfdMode {
  std::string name;
  double omega = 0;
  double th[2] = {0, 0}, thd[2] = {0, 0}, v[3][2] = {{0, 0}, {0, 0}, {0, 0}};  // (re, im)
  // symbol of d/dt acting on e^{iwt}: i w (default), or that of the time-domain scheme (BDF2:
  // (3 - 4 z^-1 + z^-2) / (2 dt), z = e^{i w dt}) to reproduce a time-accurate run exactly
  double s[2] = {0, 0};
};

// lfd file: header `mode,omega,theta_re,theta_im,theta_dot_re,theta_dot_im,vx_re,vx_im,vy_re,
// vy_im,vz_re,vz_im` (any column order, extra columns ignored), optional `s_re,s_im`, one row per mode.
std::vector<LfdMode> read_lfd_modes(const std::string& path);

// Runs the LFD solves about U0 (the steady state at the zero frame; S as left by the steady
// phase) and writes lfd_result.csv (one row per mode). steady_status: that of the steady phase
// (converged | settled | unsteady, steady.json). Returns the exit code.
int run_lfd(Solver& S, const std::vector<double>& U0, const std::string& steady_status, int steady_iters);
