// The local pseudo-time CFL rule (driver.hpp local_cfl_after_update) that the steady start and the
// dual-time inner iterations share: a damped update cuts the cell's CFL, undamped ones regrow it.
#include "driver.hpp"
#include "harness.hpp"

FOSC_TEST(a_damped_update_halves_the_local_cfl_down_to_the_floor_and_undamped_ones_regrow_it_to_the_cap) {
  Config c{};
  c.cfl_floor = 0.5;
  c.cfl_growth = 1.1;
  const double cap = 100.0;  // cfl_inner of the ANF specs
  double cfl = cap;
  cfl = local_cfl_after_update(true, cfl, c, cap);
  FOSC_CHECK(cfl == 50.0, "one damped update halves the CFL");
  for (int i = 0; i < 20; ++i) cfl = local_cfl_after_update(true, cfl, c, cap);
  FOSC_CHECK(cfl == 0.5, "repeated damping stops at cfl_floor");
  int back = 0;
  while (cfl < cap && back < 1000) {
    cfl = local_cfl_after_update(false, cfl, c, cap);
    ++back;
  }
  // 0.5 * 1.1^n >= 100: n = ceil(ln 200 / ln 1.1) = 56
  FOSC_CHECK(back == 56 && cfl == cap, "undamped updates regrow it by cfl_growth to the cap, not beyond");
  FOSC_CHECK(local_cfl_after_update(false, cap, c, cap) == cap, "an undamped cell at the cap stays there");
  FOSC_CHECK(local_cfl_after_update(false, 40.0, c, HUGE_VAL) == 40.0 * 1.1,
             "without a cap (the steady start, whose ramp caps it) it just grows");
}
