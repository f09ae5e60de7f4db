// Time-accurate phase: BDF2 (first step BDF1) dual time stepping on the motion table.
#include <omp.h>

#include <algorithm>
#include <numeric>
#include <cstdio>

#include "driver.hpp"
#include "krylov.hpp"
#include "steady_monitor.hpp"

void time_accurate_phase(Solver& S, PseudoTimeUpdate& upd, const MotionTable& mt, double dt, const Checkpoint* restart,
                         std::vector<double>& Un) {
  const Config& cfg = S.cfg;
  const Mesh& mesh = S.m;
  const int n = mesh.ncell;
  std::vector<double> U(5 * (size_t)n), Unm1, dU(5 * (size_t)n), rhs(5 * (size_t)n);
  int nstart = 0;
  bool has_prev = false;
  double res_ref = 0;
  if (restart) {
    nstart = restart->step;
    Un = restart->Un;
    has_prev = restart->has_prev != 0;
    if (has_prev) Unm1 = restart->Unm1;
    res_ref = restart->res_ref;
  }
  // cell updates the positivity safeguard had to damp (solver.log). Their pseudo-time CFL is not
  // cut here as the steady start cuts it: tried (2026-12-24), it changed the trajectory without
  // making ANF medium pitch 75 pass step 27, and it made plunge 65 diverge at step 79, which
  // passes without it from the same checkpoint (docs/solver.md)
  long damped_updates = 0;
  // cell updates capped to inner_max_change of rho and p: where the cross flow expands round a
  // square fin edge to near vacuum (ANF medium pitch 75), uncapped LU-SGS updates took the density
  // down by up to 50x per inner iteration, and the step diverged (docs/solver.md)
  long capped_updates = 0;
  U = Un;
  std::vector<double> sa_pt(S.turbulent ? n : 0);
  if (S.turbulent) {
    if (restart) {
      if (restart->nut.size() != (size_t)n) throw FoscError(2, "restart: the checkpoint has no nu_tilde (not a model = sa run)");
      S.nut_n = restart->nut;
      S.nut_nm1 = has_prev ? restart->nutm1 : restart->nut;
    } else {
      S.nut_n = S.nut;  // the steady start's
      S.nut_nm1 = S.nut;
    }
    S.nut = S.nut_n;
  }
  History hist;
  hist.viscous = S.viscous;
  hist.open(cfg.history_file, restart != nullptr, nstart);
  if (!has_prev) Unm1 = Un;
  double tstart = now();
  // how the steps ended: on the residual, on the forces (inner_force_tol), at inner_max_iter
  int ended_res = 0, ended_forces = 0, ended_cap = 0;
  std::vector<int> inner_counts;
  // "Stop on what matters", per step: the step's inner iterations also end once CN and Cm have
  // settled (the steady start's test over a short window). Where one cell holds the residual up
  // the moment has long converged: ANF medium alpha 30, pitching, 50 steps per cycle: the steps
  // of the last cycle stop at the cap of 50 with the residual at 1.1-1.2e-3 of the first (55 % of
  // it in one wake cell) while Cm moved by 1e-6 per iteration from iteration ~25 (docs/solver.md
  // "Inner iterations stop on the forces"). Counted only with the step's limiter frozen: the
  // freeze changes the state the iterations converge to.
  CheckpointClock ck_clock(cfg.checkpoint_every, cfg.checkpoint_seconds);
  SteadyMonitor inner_mon;
  inner_mon.tol = cfg.inner_force_tol;
  inner_mon.window = cfg.inner_force_window;
  // step s stopped at inner_tol_transient: the transient cycles, which the fit drops, but their
  // last quarter cycle; s = 0 is the steady start, loose when start_force_tol loosened it
  auto loose = [&](int s) {
    if (s <= 0) return start_loosened(cfg);
    return cfg.inner_tol_transient > 0 && cfg.inner_transient_steps > 0 && s <= cfg.inner_transient_steps;
  };
  for (int step = nstart + 1; step <= cfg.n_steps; ++step) {
    Frame fr = frame_at(mt, step);
    upd.new_step();
    const bool bdf2 = has_prev;
    const double a0 = bdf2 ? 1.5 : 1.0, a1 = bdf2 ? 2.0 : 1.0, a2 = bdf2 ? 0.5 : 0.0;
    // the limiter as in the step's first inner iteration (-1: the steady phase's, frozen all run)
    S.limiter_frozen = cfg.limiter_freeze_inner < 0 && S.limiter_frozen;
    // r_n: the step's residual at U^n, what a start from U^n begins with. inner_tol is relative to
    // it whatever the start, so it asks the same of the step's solution (the better start just gets
    // there sooner): relative to the extrapolated start's own, smaller first residual it would ask
    // for more the better the extrapolation (ANF coarse alpha 20, 50 steps per cycle: +20 % inner
    // iterations). One residual evaluation per step.
    // the unsteady residual of the step at W, -(R(W) + V (a0 W - a1 U^n + a2 U^(n-1)) / dt), into
    // rhs (the inner update's right-hand side); returns its norm
    auto step_residual = [&](const std::vector<double>& W) {
      S.residual(W.data(), fr, cfg.order);
#pragma omp parallel for schedule(static)
      for (int c = 0; c < n; ++c) {
        double v = mesh.vol[c] / dt;
        for (int q = 0; q < 5; ++q) {
          int i = 5 * c + q;
          rhs[i] = -(S.Res[i] + v * (a0 * W[i] - a1 * Un[i] + a2 * Unm1[i]));
        }
      }
      return S.norm_rho(rhs.data());
    };
    // extrapolate only from two steps converged to inner_tol: 2 U^n - U^(n-1) triples the error
    // the transient's loose steps (inner_tol_transient) leave, and their few inner iterations do not
    // take it out again (ANF medium, flap alpha 20: over 17 loose extrapolated steps the step
    // residual grew tenfold, a hundredfold in the nose-tip cells, and the run diverged at step 18;
    // from U^n it did not). U^0 of such a run is the loosened steady start (start_force_tol).
    const bool extrapolated = bdf2 && cfg.extrapolate && !loose(step - 2);
    const double r_n = extrapolated ? step_residual(Un) : 0.0;
    // initial guess
    if (extrapolated) {
#pragma omp parallel for schedule(static)
      for (size_t i = 0; i < U.size(); ++i) U[i] = 2.0 * Un[i] - Unm1[i];
      // keep the guess physical
      for (int c = 0; c < n; ++c) {
        const double* u = &U[5 * c];
        double p = (cfg.gamma - 1) * (u[4] - 0.5 * (u[1] * u[1] + u[2] * u[2] + u[3] * u[3]) / u[0]);
        if (!(u[0] > 0 && p > 0))
          for (int k = 0; k < 5; ++k) U[5 * c + k] = Un[5 * c + k];
      }
    } else {
      U = Un;
    }
    double r0 = 0, r = 0;
    int k = 0;
    inner_mon.restart();
    bool settled = false;
    for (;; ++k) {
      // limiter: recomputed in the first limiter_freeze_inner inner iterations of the step, then frozen
      // -1: the limiter frozen by the steady phase stays for the whole run (the operator LFD linearises)
      S.limiter_frozen = (cfg.limiter_freeze_inner < 0 && S.limiter_frozen) ||
                         (cfg.limiter_freeze_inner > 0 && k >= cfg.limiter_freeze_inner);
      r = step_residual(U);
      if (S.turbulent) S.sa_residual();
      if (k == 0) {
        r0 = r;
        if (res_ref == 0) res_ref = r > 0 ? r : 1e-300;
      }
      if (diverged(r, res_ref)) {
        hist.row(step, mt.t[step], k, r0, r, S.forces());
        throw FoscError(3, "diverged at time step " + std::to_string(step) + " (inner iteration " + std::to_string(k) + ")");
      }
      // the transient cycles (dropped by the fit) only have to bring the flow onto the periodic
      // state: a looser inner tolerance there (inner_tol_transient) costs no accuracy of the fit
      const double tol = loose(step) ? cfg.inner_tol_transient : cfg.inner_tol;
      if (cfg.inner_force_tol > 0 && (cfg.limiter_freeze_inner <= 0 || k >= cfg.limiter_freeze_inner)) {
        const Coeffs co = S.forces();
        settled = inner_mon.add(co.c[0], co.c[2], co.c[4]);
      }
      // the larger of the two: where the extrapolation is worse than U^n, no more than from U^n
      const bool converged = k > 0 && r <= tol * std::max(r0, r_n);
      if (converged || settled || k >= cfg.inner_max_iter) {
        if (converged) ++ended_res;
        else if (settled) ++ended_forces;
        else ++ended_cap;
        break;
      }
      upd.inner(U.data(), fr, cfg.order, dt, a0, r0, r, rhs.data(), dU.data());
      capped_updates += S.cap_change(U.data(), dU.data(), cfg.inner_max_change);
      damped_updates += S.update(U.data(), dU.data());
      if (S.turbulent) {
#pragma omp parallel for schedule(static)
        for (int c = 0; c < n; ++c) sa_pt[c] = S.Dall[c] / cfg.cfl_inner;
        S.sa_update(sa_pt.data(), dt, a0, a1, a2);
      }
    }
    inner_counts.push_back(k);
    hist.row(step, mt.t[step], k, r0, r, S.forces());
    std::printf("PROGRESS %d %d %.6e\n", step, cfg.n_steps, r);
    std::fflush(stdout);
    Unm1.swap(Un);
    Un = U;
    if (S.turbulent) {
      S.nut_nm1.swap(S.nut_n);
      S.nut_n = S.nut;
    }
    has_prev = true;
    if (ck_clock.due(step, cfg.n_steps)) {
      Checkpoint ck = unsteady_checkpoint(step, res_ref, Un, Unm1);
      if (S.turbulent) {
        ck.nut = S.nut_n;
        ck.nutm1 = S.nut_nm1;
      }
      write_checkpoint("checkpoint.bin", n, ck);
      ck_clock.written();
    }
  }
  double el = now() - tstart;
  int nst = cfg.n_steps - nstart;
  const long total_inner = std::accumulate(inner_counts.begin(), inner_counts.end(), 0L);
  std::printf("time-accurate phase: %d steps, %.2f inner iterations per step, %.2f s\n", nst,
              nst > 0 ? (double)total_inner / nst : 0.0, el);
  if (nst > 0) {
    std::nth_element(inner_counts.begin(), inner_counts.begin() + nst / 2, inner_counts.end());
    std::printf("inner iterations: median %d; %d steps ended on the residual (inner_tol), %d on the forces "
                "(inner_force_tol), %d at inner_max_iter\n",
                inner_counts[nst / 2], ended_res, ended_forces, ended_cap);
    std::printf("inner iterations: %ld damped cell updates, %ld capped to inner_max_change\n", damped_updates,
                capped_updates);
  }
  Krylov* K = upd.krylov();
  if (K && nst > 0)
    std::printf("krylov (time-accurate): %.2f GMRES iterations and %.2f residual evaluations per step\n",
                (double)K->n_iter / nst, (double)(K->n_res + total_inner + nst) / nst);
  if (nstart == cfg.n_steps) {
    // nothing to do after a restart at the end: evaluate the final state for the surface output
    S.residual(Un.data(), frame_at(mt, cfg.n_steps), cfg.order);
  }
  hist.close();
}
