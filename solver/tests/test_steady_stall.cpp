// The stall test of the steady start (steady_monitor.hpp residual_stalled), which switches the
// LU-SGS start to Newton-GMRES (steady_solver = newton) when the limiter chatter stops it.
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
