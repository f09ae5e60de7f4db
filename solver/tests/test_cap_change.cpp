// Solver::cap_change: the per-cell cut of an update to a relative change of density and pressure
// (the inner iterations' inner_max_change, the Newton step's newton_max_change).
#include <cmath>
#include <vector>

#include "harness.hpp"
#include "solver.hpp"

FOSC_TEST(an_update_is_cut_to_the_relative_change_cap_and_updates_within_it_are_untouched) {
  unit::Case c = unit::box_case(2, 0.0);
  Solver S{c.mesh, c.cfg};
  const int n = c.mesh.ncell;
  const double g = S.g;
  std::vector<double> U(5 * (size_t)n), dU(5 * (size_t)n), f(n);
  auto prim = [&](int i, double rho, double u, double p) {
    const double w[5] = {rho, u, 0.3 * u, 0.0, p};
    unit::conservative(w, g, U.data() + 5 * i);
  };
  auto pressure = [&](const double* q) { return (g - 1.0) * (q[4] - 0.5 * (q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) / q[0]); };
  for (int i = 0; i < n; ++i) {
    prim(i, 1.0 + 0.01 * i, 300.0, 1e5);
    for (int k = 0; k < 5; ++k) dU[5 * i + k] = 0.0;
  }
  // cell 0: density down by 90 % (momentum and energy with it): cut to 50 %
  for (int k = 0; k < 5; ++k) dU[k] = -0.9 * U[k];
  // cell 1: pressure up 4x at fixed density and momentum: the energy increment cut to a 50 % rise
  const double p1 = pressure(U.data() + 5);
  dU[5 + 4] = 3.0 * p1 / (g - 1.0);
  // cell 2: a 10 % change: untouched
  for (int k = 0; k < 5; ++k) dU[10 + k] = 0.1 * U[10 + k];
  const std::vector<double> dU0 = dU;
  const long cut = S.cap_change(U.data(), dU.data(), 0.5, f.data());
  FOSC_CHECKF(cut == 2, "%ld cells cut, 2 expected", cut);
  FOSC_CHECKF(std::fabs(dU[0] / U[0] + 0.5) < 1e-12, "cell 0: density change %.6f of rho, -0.5 expected", dU[0] / U[0]);
  FOSC_CHECKF(std::fabs(f[0] - 0.5 / 0.9) < 1e-12, "cell 0: factor %.6f", f[0]);
  std::vector<double> u1(U.begin() + 5, U.begin() + 10);
  for (int k = 0; k < 5; ++k) u1[k] += dU[5 + k];
  // the pressure change is linearised; at fixed density and momentum it is exact
  FOSC_CHECKF(std::fabs(pressure(u1.data()) / p1 - 1.5) < 1e-9, "cell 1: pressure ratio %.6f, 1.5 expected", pressure(u1.data()) / p1);
  for (int k = 0; k < 5; ++k)
    FOSC_CHECKF(dU[10 + k] == dU0[10 + k] && f[2] == 1.0, "cell 2: within the cap, component %d changed", k);
  // c = 0: off
  std::vector<double> d2 = dU0;
  FOSC_CHECKF(S.cap_change(U.data(), d2.data(), 0.0) == 0 && d2 == dU0, "c = 0 must leave the update alone");
}
