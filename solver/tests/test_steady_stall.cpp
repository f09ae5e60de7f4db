// The stall test of the steady start (steady_monitor.hpp residual_stalled), which switches the
// LU-SGS start to Newton-GMRES (steady_solver = newton) when the limiter chatter stops it.
#include <algorithm>
#include <deque>

#include "harness.hpp"
#include "steady_monitor.hpp"

FOSC_TEST(stall_test_fires_on_a_two_cycle_and_not_on_a_slow_geometric_fall) {
  const int keep = 51;  // steady_stall_window 50
  // the 2-cycle of the ANF medium start: 0.10726 / 0.10764 every other iteration
  std::deque<double> chatter;
  for (int i = 0; i < keep; ++i) chatter.push_back(i % 2 ? 0.10764 : 0.10726);
  FOSC_CHECK(residual_stalled(chatter, keep, 0.1), "a 2-cycle without a trend is a stall");
  // ANF coarse end game, ratio 0.985 per iteration: 0.985^50 = 0.47, a 53 % fall, not a stall
  std::deque<double> slow;
  double r = 1.0;
  for (int i = 0; i < keep; ++i, r *= 0.985) slow.push_back(r);
  FOSC_CHECK(!residual_stalled(slow, keep, 0.1), "a 53 % fall over the window is no stall");
  FOSC_CHECK(residual_stalled(slow, keep, 0.6), "... but it is below a 60 % demand");
  // a 2-cycle on a fall of 20 % over the window: the lower values count, so no stall at 10 %
  std::deque<double> falling;
  for (int i = 0; i < keep; ++i) falling.push_back((1.0 - 0.2 * i / (keep - 1)) * (i % 2 ? 1.05 : 1.0));
  FOSC_CHECK(!residual_stalled(falling, keep, 0.1), "a 2-cycle on a 20 % fall is no stall at 10 %");
  // too few values, or the test switched off
  std::deque<double> shortw(chatter.begin(), chatter.begin() + keep - 1);
  FOSC_CHECK(!residual_stalled(shortw, keep, 0.1), "no verdict before the window is full");
  FOSC_CHECK(!residual_stalled(chatter, keep, 0.0), "steady_stall_drop = 0 switches the test off");
}

// The give-up test (ProgressWatch, steady_giveup_window): iterations since the last new low, a new
// low being below (1 - drop) of the lowest so far, so that an oscillation about a plateau (the
// unsteady lee side) never counts as progress and a slow steady fall does.
FOSC_TEST(give_up_watch_counts_iterations_since_a_new_low_by_the_drop) {
  ProgressWatch w;
  FOSC_CHECK(w.add(100, 1.0, 0.1) == 0, "the first second-order residual is the first low");
  // a plateau oscillating by +-5 % is no progress at drop 0.1
  int since = 0;
  for (int it = 101; it <= 250; ++it) since = w.add(it, (it % 2 ? 0.96 : 1.04), 0.1);
  FOSC_CHECK(since == 150 && w.best_iter == 100, "150 iterations on a +-5 % plateau: no new low since 100");
  // a fall by 0.99 per iteration makes a 10 % low every 11 iterations
  ProgressWatch slow;
  double r = 1.0;
  int worst = 0;
  for (int it = 1; it <= 300; ++it, r *= 0.99) worst = std::max(worst, slow.add(it, r, 0.1));
  FOSC_CHECK(worst <= 11, "a 1 % fall per iteration never waits more than 11 iterations for a new low");
  // below the lowest, but by less than the drop: not a new low
  ProgressWatch near;
  near.add(1, 1.0, 0.1);
  FOSC_CHECK(near.add(2, 0.95, 0.1) == 1 && near.best == 1.0, "5 % below the lowest is no new low at 10 %");
}

// The Newton stage's restart (NewtonRestart, steady_newton_restarts): due once the residual made no
// new low for the window; a second restart waits for the local CFL's regrowth as well, and the
// settled test sits out that regrowth.
FOSC_TEST(newton_restart_waits_for_the_window_and_the_regrowth) {
  NewtonRestart r;
  r.max_restarts = 2;
  r.window = 50;
  r.regrow = cfl_regrow_iters(5.0, 100.0, 1.1);
  FOSC_CHECK(r.regrow == 32, "5 -> 100 by 1.1 per iteration takes 32 iterations");
  FOSC_CHECK(r.settling(1), "before any restart every iteration counts");
  FOSC_CHECK(!r.due(326, 277) && r.due(327, 277), "the first restart: 50 iterations after the last new low");
  r.restart(327);
  FOSC_CHECK(!r.settling(358) && r.settling(359), "the settled test waits 32 iterations of regrowth");
  FOSC_CHECK(!r.due(408, 277) && r.due(409, 277), "the next: 50 iterations after the regrowth, not after the low");
  FOSC_CHECK(!r.due(409, 380), "a new low after the restart defers it");
  r.restart(409);
  FOSC_CHECK(!r.due(10000, 277), "no more than max_restarts");
  NewtonRestart off;
  FOSC_CHECK(!off.due(10000, 0), "steady_newton_restarts = 0: never");
  FOSC_CHECK(cfl_regrow_iters(5.0, 100.0, 1.0) == 0, "a local CFL that does not regrow has no wait");
}
