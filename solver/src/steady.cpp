// Steady (pseudo-time) phase: CFL ramp with a local CFL per cell, first-order start, limiter
// freezing, one history row and PROGRESS/STEADY line per iteration.
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <deque>
#include <fstream>
#include <sstream>

#include "driver.hpp"
#include "krylov.hpp"
#include "steady_monitor.hpp"

namespace {

// A restart replays the kept rows of the steady history into the force monitor, so that it
// stops at the same iteration as the uninterrupted run (the rows are written with 17 digits).
// The stall window (stall_from > 0) and the give-up watch (from watch_from) are replayed too.
void replay_history(const std::string& path, int keep_step, SteadyMonitor& mon, int stall_from, int stall_keep,
                    std::deque<double>& rwin, int watch_from, ProgressWatch& watch, double stall_drop) {
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return;  // header: step,time,inner_iters,res_initial,res_final,CA,CY,CN,Cl,Cm,Cn
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    double v[11];
    int k = 0;
    while (k < 11 && std::getline(ss, cell, ',')) v[k++] = std::strtod(cell.c_str(), nullptr);
    if (k == 11 && v[0] <= keep_step) {
      mon.add(v[5], v[7], v[9]);
      if (stall_keep > 0 && stall_from > 0 && v[0] >= stall_from) {
        rwin.push_back(v[4]);
        while ((int)rwin.size() > stall_keep) rwin.pop_front();
      }
      if (watch_from > 0 && v[0] >= watch_from) watch.add((int)v[0], v[4], stall_drop);
    }
  }
}

// steady.json: how the steady phase ended, for the adapter (written atomically)
void write_steady_status(const SteadyResult& r, double res_drop, double sa_drop, const SteadyMonitor& mon,
                         const Config& cfg, const char* ended) {
  const std::string path = "steady.json", tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f) throw FoscError(4, "cannot write '" + tmp + "'");
  char spread[32] = "null";
  if (std::isfinite(mon.last_spread)) std::snprintf(spread, sizeof spread, "%.6e", mon.last_spread);
  char sa[64] = "";  // model = sa only (an Euler or laminar steady.json is as before)
  if (std::isfinite(sa_drop)) std::snprintf(sa, sizeof sa, "  \"sa_residual_drop\": %.6e,\n", sa_drop);
  std::fprintf(f,
               "{\n  \"status\": \"%s\",\n  \"ended\": \"%s\",\n  \"iterations\": %d,\n  \"residual_drop\": %.6e,\n"
               "%s  \"steady_tol\": %.6e,\n"
               "  \"force_spread\": %s,\n  \"steady_force_tol\": %.6e,\n  \"steady_force_window\": %d\n}\n",
               r.status.c_str(), ended, r.iterations, res_drop, sa, cfg.steady_tol,
               spread, mon.tol,
               cfg.steady_force_window);
  bool ok = std::fclose(f) == 0;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) throw FoscError(4, "cannot write '" + path + "'");
}

}  // namespace

SteadyResult steady_phase(Solver& S, PseudoTimeUpdate& upd, const Frame& fr0, const std::string& hist_path,
                          const Checkpoint* restart, std::vector<double>& U) {
  const Config& cfg = S.cfg;
  const int n = S.m.ncell;
  std::vector<double> dU(5 * (size_t)n), rhs(5 * (size_t)n);
  History hist;
  hist.viscous = S.viscous;
  int it0 = restart ? restart->step : 0;
  hist.open(hist_path, restart != nullptr, it0);
  double res0 = restart ? restart->res0 : 0;
  int it = it0;
  bool converged = false, settled = false;
  double res = 0, tstart = now();
  int newton_failed = 0;  // Newton steps replaced by LU-SGS this run (for the log)
  SteadyMonitor mon;
  CheckpointClock ck_clock(cfg.checkpoint_every, cfg.checkpoint_seconds);
  // the loosened start of a case with a transient cycle (ANF coarse 16 x 2: settled at 1e-3 after
  // 213 instead of 407 iterations, derivatives within 0.002 %)
  mon.tol = start_loosened(cfg) ? cfg.start_force_tol : cfg.steady_force_tol;
  mon.window = cfg.steady_force_window;
  // steady_solver = newton (with linear_solver = lusgs; gmres takes Newton steps throughout):
  // LU-SGS until the second-order residual has dropped by newton_switch_drop or stalled, then
  // the limiter frozen and Newton-GMRES. The stage goes into the checkpoint.
  const bool newton_cfg = cfg.steady_solver == 1 && cfg.linear_solver == 0;
  // LU-SGS start (steady_solver = lusgs, linear_solver = lusgs): a second-order residual that
  // stalls before limiter_freeze is reached freezes the limiter there. The stall is the limiter's
  // chatter; frozen, LU-SGS goes on converging. ANF medium alpha 0: stalled at 2e-2 of the first
  // from ~175 and ran to steady_max_iter (800, unsteady); frozen at the stall (208) the forces
  // settled at 298 (docs/solver.md "Steady start")
  const bool stall_freeze = !newton_cfg && cfg.linear_solver == 0 && cfg.order == 2 && cfg.limiter;
  SteadyStage st;
  const int stall_keep = cfg.steady_stall_window + 1;
  std::deque<double> rwin;  // residuals of the last stall_keep second-order iterations (LU-SGS stage)
  if (restart && restart->has_stage) {
    st.newton = restart->newton != 0;
    st.second_iter = restart->second_iter;
    st.res_switch = restart->res_switch;
    st.newton_failed = restart->newton_failed;
  }
  const bool stall_watch = (newton_cfg && !st.newton) || (stall_freeze && !(restart && restart->frozen));
  if (restart && restart->frozen) {
    S.Psi = restart->Psi;
    S.limiter_frozen = true;
  }
  if (newton_cfg && st.newton) upd.start_steady_newton(st.res_switch);
  // local CFL: follows the ramp, cut in a cell whose update had to be damped (positivity),
  // then regrown (local_cfl_after_update)
  std::vector<double> cflc(n, cfg.cfl_min);
  if (restart && restart->cflc.size() == (size_t)n) cflc = restart->cflc;
  // (order = 1: the scheme's own order from the start, so the settled-forces stop applies to it;
  // it never did before: first-order runs ran to steady_max_iter with their forces long settled)
  bool second_started = cfg.order == 1 || cfg.first_order_iters <= 0 || (restart && restart->second);
  if (second_started && st.second_iter == 0) st.second_iter = it0 + 1;  // no first-order start (or an older checkpoint)
  // give up (steady_giveup_window): no new low of the second-order residual for that many iterations
  ProgressWatch watch;
  bool gave_up = false, newton_gave_up = false;  // steady_giveup_window / steady_newton_max_failures
  // the Newton stage's pseudo-time restart on a stall (steady_monitor.hpp NewtonRestart); the
  // local CFL is reset only where it regrows (cfl_growth > 1)
  NewtonRestart restarter;
  restarter.max_restarts = newton_cfg ? cfg.steady_newton_restarts : 0;
  restarter.window = cfg.steady_stall_window;
  restarter.regrow = cfl_regrow_iters(cfg.cfl_min, cfg.cfl_max, cfg.cfl_growth);
  if (restart)
    replay_history(hist_path, it0, mon, stall_watch ? st.second_iter : 0, stall_keep, rwin, second_started ? st.second_iter : 0,
                   watch, cfg.steady_stall_drop);
  std::vector<double> sa_pt(S.turbulent ? n : 0);
  // model = sa: the SA residual (of the same evaluation as res) and its first value; converged
  // needs both res and res_sa down by steady_tol
  double res_sa = 0, res_sa0 = restart ? restart->sa_res0 : 0;
  bool mean_converged_said = false;
  if (S.turbulent && restart) {
    if (restart->nut.size() != (size_t)n) throw FoscError(2, "restart: the checkpoint has no nu_tilde (not a model = sa run)");
    S.nut = restart->nut;
  }
  // the stall test (Newton switch, LU-SGS limiter freeze): this second-order residual into the
  // window, then whether the residual has stalled over it
  auto stalled_with = [&](double r) {
    rwin.push_back(r);
    while ((int)rwin.size() > stall_keep) rwin.pop_front();
    return residual_stalled(rwin, stall_keep, cfg.steady_stall_drop);
  };
  auto freeze_limiter = [&](int i, const char* why) {
    S.limiter_frozen = true;
    std::printf("iteration %d: limiter frozen (%s %.3e of the first)\n", i, why, res / res0);
  };
  for (it = it0 + 1; it <= cfg.steady_max_iter; ++it) {
    double x = cfg.cfl_ramp_iters > 0 ? std::min(1.0, (it - 1) / (double)cfg.cfl_ramp_iters) : 1.0;
    double cfl = cfg.cfl_min * std::pow(cfg.cfl_max / cfg.cfl_min, x);
    // first-order start: order 1 until the residual dropped by first_order_drop or for
    // first_order_iters iterations; the reference residual res0 is re-taken at the switch
    const int ord = (cfg.order == 2 && !second_started) ? 1 : cfg.order;
    S.residual(U.data(), fr0, ord);
    res = S.norm_rho(S.Res.data());
    if (it == 1) res0 = res;
    if (ord == 1 && cfg.order == 2 && (it >= cfg.first_order_iters || res <= cfg.first_order_drop * res0)) {
      second_started = true;
      st.second_iter = it;
      S.residual(U.data(), fr0, 2);
      res = S.norm_rho(S.Res.data());
      std::printf("iteration %d: second order from here\n", it);
    }
    // freeze the limiter (values of this evaluation) once the residual has dropped by
    // limiter_freeze or after limiter_freeze_iter iterations: removes the limiter chatter
    // (second order only: a first-order evaluation computes no limiter values to freeze)
    if (cfg.order == 2 && second_started && cfg.limiter && !S.limiter_frozen &&
        ((cfg.limiter_freeze > 0 && res <= cfg.limiter_freeze * res0) ||
         (cfg.limiter_freeze_iter > 0 && it >= cfg.limiter_freeze_iter)))
      freeze_limiter(it, "residual");
    if (stall_freeze && second_started && !S.limiter_frozen && stalled_with(res))
      freeze_limiter(it, "residual stalled over steady_stall_window,");
    if (newton_cfg && !st.newton && second_started) {
      const bool stalled = stalled_with(res);
      const bool dropped = cfg.newton_switch_drop > 0 && res <= cfg.newton_switch_drop * res0;
      const bool stall = !dropped && stalled;
      if (dropped || stall) {
        // Newton's J v freezes the limiter at each base state anyway; a limiter that still
        // changes between Newton steps is the chatter that stalls LU-SGS
        if (cfg.order == 2 && cfg.limiter && !S.limiter_frozen) freeze_limiter(it, "residual");
        st.newton = true;
        st.res_switch = res;
        upd.start_steady_newton(res);
        std::printf("iteration %d: Newton-GMRES from here (%s, residual %.3e of the first)\n", it,
                    dropped ? "residual dropped by newton_switch_drop" : "residual stalled over steady_stall_window",
                    res / res0);
      }
    }
    if (S.turbulent) {  // from this evaluation, before the update overwrites it
      S.sa_residual();
      res_sa = S.sa_norm();
      if (it == 1 || res_sa0 <= 0) res_sa0 = res_sa;  // res_sa0 <= 0: a checkpoint older than this key
    }
    Coeffs co = S.forces();
    hist.row(it, 0.0, 1, res, res, co);
    if (!cfg.unsteady) std::printf("PROGRESS %d %d %.6e\n", it, cfg.steady_max_iter, res);
    else std::printf("STEADY %d %d %.6e\n", it, cfg.steady_max_iter, res);
    std::fflush(stdout);
    if (diverged(res, res0)) throw FoscError(3, "diverged in the steady phase at iteration " + std::to_string(it));
    if (res <= cfg.steady_tol * res0) {
      if (!S.turbulent || res_sa <= cfg.steady_tol * res_sa0) { converged = true; break; }
      if (!mean_converged_said)
        std::printf("iteration %d: mean flow converged, SA residual %.3e of its first: continuing\n", it,
                    res_sa0 > 0 ? res_sa / res_sa0 : 0.0);
      mean_converged_said = true;
    }
    // iterations since the last new low of the second-order residual (restart and give-up tests)
    const int since_low = (second_started && cfg.steady_stall_drop > 0) ? watch.add(it, res, cfg.steady_stall_drop) : 0;
    if (newton_cfg && st.newton && restarter.due(it, watch.best_iter)) {
      restarter.restart(it);
      st.res_switch = res;
      upd.start_steady_newton(res);
      if (cfg.cfl_growth > 1) std::fill(cflc.begin(), cflc.end(), cfg.cfl_min);
      std::printf("iteration %d: no new residual low since iteration %d: pseudo-time restarted (SER from this residual, "
                  "local CFL from cfl_min; restart %d of steady_newton_restarts %d)\n",
                  it, watch.best_iter, restarter.done, restarter.max_restarts);
    }
    // forces settled (second order only: the first-order rows in the window keep it open after the
    // switch); after a restart, only once the local CFL is back at cfl_max
    if (!restarter.settling(it)) mon.restart();
    else if (mon.add(co.c[0], co.c[2], co.c[4]) && second_started && cfg.steady_force_tol > 0) { settled = true; break; }
    if (cfg.steady_giveup_window > 0 && since_low >= cfg.steady_giveup_window) {
      std::printf("iteration %d: no new residual low (by steady_stall_drop) since iteration %d: giving up (steady_giveup_window)\n",
                  it, watch.best_iter);
      gave_up = true;
      break;
    }
#pragma omp parallel for schedule(static)
    for (int c = 0; c < n; ++c) {
      cflc[c] = std::min(cfl, cflc[c]);
      for (int k = 0; k < 5; ++k) rhs[5 * c + k] = -S.Res[5 * c + k];
    }
    const int how = upd.steady(U.data(), fr0, second_started ? cfg.order : 1, cflc, res0, res, rhs.data(), dU.data());
    if (how == 2) {
      st.res_switch = upd.newton_res_switch();
      ++newton_failed;
      ++st.newton_failed;
      std::printf("iteration %d: Newton step failed (GMRES residual %.3e of its right-hand side): LU-SGS update, SER restarted\n",
                  it, upd.krylov()->last_rel);
      // a Newton stage whose linear solves keep failing finds no steady state: on the ANF medium
      // (Euler, LFD starts) the starts that converged or settled had at most 4 failed solves, those
      // that ended unsteady or diverged 14-133, after 250-550 dear Newton iterations
      if (cfg.steady_newton_max_failures > 0 && st.newton_failed >= cfg.steady_newton_max_failures) {
        std::printf("iteration %d: %d Newton steps failed: giving up (steady_newton_max_failures)\n", it,
                    st.newton_failed);
        newton_gave_up = true;
        break;
      }
    }
    int damped = S.update(U.data(), dU.data());
    if (damped > 0) std::printf("iteration %d: update damped in %d cells\n", it, damped);
    if (S.turbulent) {
      // nu_tilde with the mean flow's local pseudo-time step
#pragma omp parallel for schedule(static)
      for (int c = 0; c < n; ++c) sa_pt[c] = S.Dall[c] / cflc[c];
      const double sa_rhs = S.sa_update(sa_pt.data(), 0.0, 0.0, 0.0, 0.0);
      if (it == it0 + 1 || it % 100 == 0)
        std::printf("iteration %d: SA residual %.3e (%.3e of the first)\n", it, sa_rhs, sa_rhs / res_sa0);
    }
#pragma omp parallel for schedule(static)
    for (int c = 0; c < n; ++c)
      cflc[c] = local_cfl_after_update(S.damp[c], cflc[c], cfg);
    if (ck_clock.due(it, cfg.steady_max_iter)) {
      write_checkpoint("checkpoint.bin", n, steady_checkpoint(S, it, res0, U, &cflc, second_started, res_sa0, &st));
      ck_clock.written();
    }
  }
  if (it > cfg.steady_max_iter) it = cfg.steady_max_iter;
  double el = now() - tstart;
  SteadyResult r;
  r.status = converged ? "converged" : settled ? "settled" : "unsteady";
  std::printf("steady phase: %d iterations, %s, %.2f s (%.3g cell-iterations/s)\n", it,
              converged ? (S.turbulent ? "converged (residual criterion: mean flow and SA)" : "converged (residual criterion)")
              : settled ? "forces settled (CN, Cm spread over the window below steady_force_tol)"
              : gave_up ? "UNSTEADY: neither converged nor settled, the residual stalled (steady_giveup_window)"
              : newton_gave_up ? "UNSTEADY: neither converged nor settled, the Newton steps kept failing (steady_newton_max_failures)"
                        : "UNSTEADY: neither converged nor settled by steady_max_iter",
              el, el > 0 ? (double)(it - it0) * n / el : 0.0);
  const double sa_drop = S.turbulent && res_sa0 > 0 ? res_sa / res_sa0 : NAN;
  if (it > it0)
    std::printf("steady status: %s after %d iterations (residual %.3e of the first, SA residual %.3e, force spread %.3e)\n",
                r.status.c_str(), it, res0 > 0 ? res / res0 : 0.0, sa_drop, mon.last_spread);
  if (Krylov* K = upd.krylov()) {
    std::printf("krylov (steady): %ld GMRES iterations in %ld solves (%d replaced by LU-SGS), %ld residual evaluations in total\n",
                K->n_iter, K->n_solves, newton_failed, K->n_res + (it - it0));
    K->n_iter = K->n_res = K->n_solves = 0;
  }
  upd.end_steady_newton();
  hist.close();
  r.iterations = it;
  r.res0 = res0;
  r.sa_res0 = res_sa0;
  // ended: which criterion stopped the start (residual | forces | stalled: the give-up test |
  // newton_failed: steady_newton_max_failures | max_iter)
  write_steady_status(r, res0 > 0 ? res / res0 : 0.0, sa_drop, mon, cfg,
                      converged ? "residual" : settled ? "forces" : gave_up ? "stalled"
                      : newton_gave_up ? "newton_failed" : "max_iter");
  return r;
}
