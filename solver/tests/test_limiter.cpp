// Slope limiters (limiter.hpp) on synthetic one-variable stencils: the differentiable
// Venkatakrishnan limiter is smooth where Venkatakrishnan's has kinks (two neighbours tied for the
// stencil max and two faces tied for the min at the same point), and both keep the limited face
// values inside the neighbours' range up to their smoothing.
#include <algorithm>

#include "harness.hpp"
#include "limiter.hpp"

using namespace fosc;

namespace {

struct Stencil {
  std::vector<double> d;   // neighbour differences phi_j - phi_c
  std::vector<double> d2;  // unlimited extrapolated differences to the faces
  double eps2;
};

// the solver's composition in residual.cpp: hard extremes (including 0), min over faces, cap 1
double psi_venkatakrishnan(const Stencil& s) {
  double mn = 0, mx = 0;
  for (double d : s.d) mn = std::min(mn, d), mx = std::max(mx, d);
  double psi = 1.0;
  for (double d2 : s.d2) psi = std::min(psi, venkatakrishnan_face(mn, mx, d2, s.eps2, 1e-14));
  return std::max(0.0, psi);
}

double psi_differentiable(const Stencil& s) {
  smooth_limiter::Differentiable L(s.eps2);
  smooth_limiter::SoftMax up(L.extreme_width()), down(L.extreme_width());
  for (double d : s.d) up.add(d), down.add(-d);
  L.faces_begin(up.value(), -down.value());
  for (double d2 : s.d2) L.face(d2);
  return L.psi();
}

// at t = 0 neighbours 0 and 1 tie for the max (1.0) and faces 0 and 1 for the min of phi
// (d2 = 0.8, y = 1.25: phi ~ 0.84, the limiter active); the other members stay clear of ties
Stencil tied(double t) {
  Stencil s;
  s.d = {1.0 + t, 1.0 - t, 0.3, -0.2, 0.5 + 0.3 * t, -0.6, 0.1};
  s.d2 = {0.8 + t, 0.8 - 0.5 * t, -0.3, 0.2};
  s.eps2 = 0.1 * 0.1;
  return s;
}

template <class F>
double face_value(F psi, double t) {  // the limited reconstruction at face 0 (minus the cell value)
  Stencil s = tied(t);
  return psi(s) * s.d2[0];
}

}  // namespace

FOSC_TEST(differentiable_limiter_central_differences_converge_at_second_order) {
  // central differences D(h) of the face value through the double tie: errors |D(h) - D(h/2)|
  // fall 4x per halving (second order) for the differentiable limiter. Venkatakrishnan's has a
  // kink there: its one-sided slopes differ by a finite amount however small the step.
  double dc[5], hs[5];
  for (int i = 0; i < 5; ++i) {
    double h = 4e-3 / std::pow(2.0, i);
    hs[i] = h;
    dc[i] = (face_value(psi_differentiable, h) - face_value(psi_differentiable, -h)) / (2 * h);
  }
  for (int i = 0; i + 2 < 5; ++i) {
    double r = std::fabs(dc[i] - dc[i + 1]) / std::fabs(dc[i + 1] - dc[i + 2]);
    std::printf("        differentiable: h %.1e  D %.10f  error ratio %.3f\n", hs[i], dc[i], r);
    FOSC_CHECK(r > 3.5 && r < 4.5, "error ratio per halving " << r << " (second order: 4)");
  }
  for (double h : {1e-4, 1e-5}) {
    double f0v = face_value(psi_venkatakrishnan, 0.0), f0d = face_value(psi_differentiable, 0.0);
    double gap_v = (face_value(psi_venkatakrishnan, h) - f0v) / h - (f0v - face_value(psi_venkatakrishnan, -h)) / h;
    double gap_d = (face_value(psi_differentiable, h) - f0d) / h - (f0d - face_value(psi_differentiable, -h)) / h;
    std::printf("        h %.0e: one-sided slope gap venkatakrishnan %.4f, differentiable %.2e\n", h, gap_v, gap_d);
    FOSC_CHECK(std::fabs(gap_v) > 0.02, "Venkatakrishnan's kink is not at the tie (gap " << gap_v << ")");
    FOSC_CHECK_LE(std::fabs(gap_d), 30 * h, "one-sided slope gap of the differentiable limiter");
  }
}

FOSC_TEST(soft_max_step_is_the_soft_abs_average_and_exact_outside_its_band) {
  // the step as the solver evaluates it (max + s/16 t^3 (4 - t)) is the defining form
  // (m + d + s soft_abs((d - m) / s)) / 2 to round-off, symmetric, and bit for bit max(m, d)
  // once the two are s apart
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  double worst = 0;
  int outside = 0;
  for (int i = 0; i < 100000; ++i) {
    double s = std::pow(10.0, u(rng)), m = u(rng) * s, d = u(rng) * s;
    double v = smooth_limiter::soft_max_step(m, d, 1.0 / s, s / 16.0);
    double ref = 0.5 * (m + d + s * smooth_limiter::soft_abs((d - m) / s));
    worst = std::max(worst, std::fabs(v - ref) / s);
    FOSC_CHECK(v == smooth_limiter::soft_max_step(d, m, 1.0 / s, s / 16.0), "not symmetric at m " << m << ", d " << d);
    if (std::fabs(d - m) >= s) {
      ++outside;
      FOSC_CHECK(v == std::max(m, d), "not the exact max outside the band: " << v - std::max(m, d));
    }
  }
  std::printf("        max |step - defining form| / s: %.2e (%d of 100000 outside the band)\n", worst, outside);
  FOSC_CHECK_LE(worst, 1e-14, "step against its defining form, relative to s");
  FOSC_CHECK(outside > 10000 && outside < 90000, "the samples do not cover both sides of the band");
}

FOSC_TEST(limited_face_values_stay_in_the_neighbour_range_up_to_the_smoothing) {
  // random stencils, some with a jump (a shock across the stencil): the face value psi d2 lies in
  // [min_j d_j, max_j d_j] widened by C eps, C = 0.36 (Venkatakrishnan's own allowance at an
  // extremum, eps / (2 sqrt 2)) + s / eps (the soft extremes lie at most s beyond the hard ones;
  // measured worst over these stencils: 0.227 and 0.244). Unlimited (psi = 1) reconstructions
  // break the bound on the same stencils, so the check can fail.
  const double C = 0.36 + smooth_limiter::extreme_scale;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int unlimited_out = 0;
  double worst_v = 0, worst_d = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    Stencil s;
    int m = 4 + trial % 27, nf = 4 + trial % 3;
    double jump = trial % 3 == 0 ? 5.0 : 0.0;
    for (int j = 0; j < m; ++j) s.d.push_back(u(rng) + (j % 2 ? jump : 0.0));
    for (int f = 0; f < nf; ++f) s.d2.push_back(1.5 * u(rng) + (f % 2 ? jump : -0.5 * jump));
    double eps = std::pow(10.0, -3.0 + 3.0 * (0.5 + 0.5 * u(rng)));
    s.eps2 = eps * eps;
    double mn = 0, mx = 0;
    for (double d : s.d) mn = std::min(mn, d), mx = std::max(mx, d);
    double pv = psi_venkatakrishnan(s), pd = psi_differentiable(s);
    FOSC_CHECK(pd >= 0 && pd <= 1, "psi " << pd << " outside [0, 1]");
    for (double d2 : s.d2) {
      auto excess = [&](double v) { return std::max(v - mx, mn - v) / eps; };
      worst_v = std::max(worst_v, excess(pv * d2));
      worst_d = std::max(worst_d, excess(pd * d2));
      unlimited_out += excess(d2) > C;
    }
  }
  std::printf("        worst excess / eps: venkatakrishnan %.3f, differentiable %.3f; unlimited faces out: %d\n",
              worst_v, worst_d, unlimited_out);
  FOSC_CHECK_LE(worst_v, 0.36, "Venkatakrishnan face value beyond the range, in eps");
  FOSC_CHECK_LE(worst_d, C, "differentiable face value beyond the range, in eps");
  FOSC_CHECK(unlimited_out > 100, "the stencils do not exercise the limiter");
}

FOSC_TEST(differentiable_limiter_leaves_unlimited_cells_unlimited) {
  // well-resolved smooth data (differences >> eps, every face at y = d1 / d2 >= 2.5): both
  // limiters give exactly 1, so the smoothing costs no accuracy where no limiting is needed
  Stencil s;
  s.d = {1.0, -0.9, 0.7, -0.8, 0.4};
  s.d2 = {0.4, -0.35, 0.2, -0.1};
  s.eps2 = 1e-6;
  FOSC_CHECK(psi_venkatakrishnan(s) == 1.0, "venkatakrishnan psi " << psi_venkatakrishnan(s));
  FOSC_CHECK(psi_differentiable(s) == 1.0, "differentiable psi " << psi_differentiable(s));
}
