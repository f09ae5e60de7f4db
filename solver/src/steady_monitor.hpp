// "Stop on what matters": the steady start ends when the residual criterion is met OR the forces
// and moments have settled, whichever comes first; a start that does neither is reported as
// unsteady. The inner iterations of a physical step use the same test (inner_force_tol, over
// inner_force_window iterations: unsteady.cpp). Settled: over the last `window` iterations (window + 1 values) the spread max - min of
// CN and of Cm is at most tol * scale, scale = max(|CA|, |CN|, |Cm|) of the latest iteration (at
// alpha 0 CN and Cm are ~0, so their own magnitude is no scale; the axial force is never small
// for a body in supersonic flow). Only second-order iterations count (the window restarts when
// the first-order start ends or the limiter is frozen: both change the converged forces).
#pragma once
#include <algorithm>
#include <cmath>
#include <deque>
#include <string>

struct SteadyMonitor {
  double tol = 1e-5;
  int window = 20;
  std::deque<double> cn, cm;
  double last_spread = NAN;  // max relative spread of CN, Cm over the window (NaN until full)

  void restart() { cn.clear(); cm.clear(); last_spread = NAN; }
  // returns true once settled
  bool add(double CA, double CN, double Cm) {
    cn.push_back(CN);
    cm.push_back(Cm);
    while ((int)cn.size() > window + 1) { cn.pop_front(); cm.pop_front(); }
    if (window <= 0 || (int)cn.size() < window + 1) return false;
    const double scale = std::max({std::fabs(CA), std::fabs(CN), std::fabs(Cm), 1e-300});
    auto spread = [](const std::deque<double>& q) {
      auto mm = std::minmax_element(q.begin(), q.end());
      return *mm.second - *mm.first;
    };
    last_spread = std::max(spread(cn), spread(cm)) / scale;
    return last_spread <= tol;
  }
};

// steady_solver = newton: the LU-SGS residual has stalled. rwin holds the residuals of the last
// `keep` (= steady_stall_window + 1) second-order iterations; stalled when the lower of the last
// two fell by less than `drop` (a fraction) from the lower of the first two. Two, not one: the
// limiter chatter is a 2-cycle (ANF medium: 0.10726 / 0.10764 every other iteration).
template <class Seq>
bool residual_stalled(const Seq& rwin, int keep, double drop) {
  if (drop <= 0 || keep < 2 || (int)rwin.size() < keep) return false;
  const size_t n = rwin.size();
  const double first = std::min(rwin[n - keep], rwin[n - keep + 1]), last = std::min(rwin[n - 1], rwin[n - 2]);
  return last > (1.0 - drop) * first;
}

// The give-up test (steady_giveup_window): a second-order start whose residual has made no new low
// (below (1 - drop) x the lowest so far) for `window` iterations is not going to converge; run on
// to steady_max_iter it only costs time. ANF coarse alpha 35, Newton start: 2.3e-4 of the first at
// iteration 226, then 2.2e-4 to 2.8e-4 with Cm alternating in its fifth digit up to 800
// (docs/solver.md "Give up on a stalled start").
struct ProgressWatch {
  double best = INFINITY;  // lowest second-order residual so far
  int best_iter = 0;       // the iteration that set it (by more than `drop`)
  // this iteration's residual; returns the iterations since the last new low
  int add(int it, double res, double drop) {
    if (best_iter == 0 || res < (1.0 - drop) * best) {
      best = res;
      best_iter = it;
    }
    return it - best_iter;
  }
};

// The Newton stage's pseudo-time restart (steady_newton_restarts). A limiter-frozen Newton stage
// whose residual has made no new low for `window` (steady_stall_window) iterations sits in a
// pseudo-time limit cycle at its SER CFL: ANF medium alpha 20, CA alternating 0.999 / 1.001 at
// CFL 1000 from iteration 277, given up at 527; resumed from its checkpoint (local CFL from
// cfl_min, SER from the residual there) the same start settled 75 iterations later
// (docs/solver.md "Restart a stalled Newton stage"). A restart does that within the run. The local
// CFL then needs `regrow` iterations to reach cfl_max again; the next restart and the settled test
// wait for it (at CFL 5 the forces hardly move in a window: a restart without the wait "settled"
// 20 iterations later with CA 0.9972 against 1.0013).
struct NewtonRestart {
  int max_restarts = 0, window = 50, regrow = 0;
  int done = 0;           // restarts so far
  int last = -1000000;    // the iteration of the last one
  // best_iter: the iteration of the last new low (ProgressWatch)
  bool due(int it, int best_iter) const {
    return done < max_restarts && it - std::max(best_iter, last + regrow) >= window;
  }
  void restart(int it) {
    ++done;
    last = it;
  }
  // may this iteration's forces count towards the settled test?
  bool settling(int it) const { return it >= last + regrow; }
};

// iterations for the local CFL to grow from cfl_min to cfl_max by cfl_growth per iteration
inline int cfl_regrow_iters(double cfl_min, double cfl_max, double growth) {
  if (!(growth > 1) || !(cfl_max > cfl_min)) return 0;
  return (int)std::ceil(std::log(cfl_max / cfl_min) / std::log(growth));
}
