// "Stop on what matters": the steady start ends when the residual criterion is met OR the forces
// and moments have settled, whichever comes first; a start that does neither is reported as
// unsteady. Settled: over the last `window` iterations (window + 1 values) the spread max - min of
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
