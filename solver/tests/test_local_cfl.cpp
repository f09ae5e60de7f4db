// The steady start's local pseudo-time CFL rule (driver.hpp local_cfl_after_update): a damped
// update cuts the cell's CFL, undamped ones regrow it (the ramp caps it, steady.cpp).
#include "driver.hpp"
#include "harness.hpp"

FOSC_TEST(a_damped_update_halves_the_local_cfl_down_to_the_floor_and_undamped_ones_regrow_it) {
  Config c{};
  c.cfl_floor = 0.5;
  c.cfl_growth = 1.1;
  double cfl = 100.0;
  cfl = local_cfl_after_update(true, cfl, c);
  FOSC_CHECK(cfl == 50.0, "one damped update halves the CFL");
  for (int i = 0; i < 20; ++i) cfl = local_cfl_after_update(true, cfl, c);
  FOSC_CHECK(cfl == 0.5, "repeated damping stops at cfl_floor");
  int back = 0;
  while (cfl < 100.0 && back < 1000) {
    cfl = local_cfl_after_update(false, cfl, c);
    ++back;
  }
  // 0.5 * 1.1^n >= 100: n = ceil(ln 200 / ln 1.1) = 56
  FOSC_CHECK(back == 56, "undamped updates regrow it by cfl_growth per update");
}
