// The second-order face state (numerics.hpp reconstruct_face): the linear reconstruction where
// it keeps density and pressure above 10 % of the cell's, else the increment scaled to 10 %; a
// continuous function of the gradient (the former fallback to the cell value jumped, and the
// inner iterations at high alpha flipped between two states across the jump).
#include <cmath>

#include "harness.hpp"
#include "numerics.hpp"

using namespace fosc;

namespace {
// one cell, gradient along x only: increment d[k] = g[k] * dx
void face(const double* w, const double* g, double dx, double* W) {
  double gw[15] = {0}, x[3] = {dx, 0, 0};
  for (int k = 0; k < 5; ++k) gw[3 * k] = g[k];
  reconstruct_face(w, gw, x, W);
}
}  // namespace

FOSC_TEST(face_state_is_linear_where_positive_and_scaled_to_ten_percent_otherwise) {
  const double w[5] = {1.0, 100.0, 0.0, 0.0, 1.0e5};
  // a mild gradient: the linear value exactly
  const double g1[5] = {-10.0, 50.0, 0.0, 0.0, -2.0e5};
  double W[5];
  face(w, g1, 0.01, W);
  FOSC_CHECK(W[0] == 1.0 - 0.1 && W[1] == 100.0 + 0.5 && W[4] == 1.0e5 - 2.0e3, "linear where rho, p stay above 10 %");
  // pressure would drop to -100 % of the cell's: the whole increment scaled so that p = 0.1 p_c
  const double g2[5] = {-10.0, 50.0, 0.0, 0.0, -2.0e7};
  face(w, g2, 0.01, W);
  const double th = 0.9e5 / 2.0e5;
  FOSC_CHECK(std::fabs(W[4] - 1.0e4) < 1e-9 && std::fabs(W[0] - (1.0 - 0.1 * th)) < 1e-15 &&
                 std::fabs(W[1] - (100.0 + 0.5 * th)) < 1e-12,
             "one factor for all five variables, the pressure at 10 %");
  // the density limit too, the stricter of the two wins
  const double g3[5] = {-300.0, 0.0, 0.0, 0.0, -1.0e7};
  face(w, g3, 0.01, W);
  FOSC_CHECK(std::fabs(W[0] - 0.1) < 1e-15 && W[4] > 0.1e5, "density at 10 % where it is the stricter limit");
}

FOSC_TEST(face_state_is_continuous_across_the_positivity_limit) {
  const double w[5] = {1.0, 100.0, 0.0, 0.0, 1.0e5};
  // the pressure increment crosses -0.9 p_c at dx = 0.0045 (gradient -2e7): no jump there
  const double g[5] = {-10.0, 50.0, 0.0, 0.0, -2.0e7};
  double a[5], b[5];
  face(w, g, 0.0045 * (1 - 1e-9), a);
  face(w, g, 0.0045 * (1 + 1e-9), b);
  double jump = 0;
  for (int k = 0; k < 5; ++k) jump = std::fmax(jump, std::fabs(a[k] - b[k]) / (std::fabs(w[k]) + 1.0));
  FOSC_CHECK(jump < 1e-6, "the face state changes by O(1e-9) across the limit, not by the increment");
  // and never below 10 % however steep the gradient
  for (double s = 1; s < 1e6; s *= 10) {
    const double gs[5] = {-10.0 * s, 50.0, 0.0, 0.0, -2.0e5 * s};
    face(w, gs, 0.01, a);
    FOSC_CHECK(a[0] >= 0.1 - 1e-15 && a[4] >= 1.0e4 - 1e-9, "rho and p at least 10 % of the cell's");
  }
}
