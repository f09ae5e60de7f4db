// Slope limiters of the second-order reconstruction: per cell and primitive variable a factor
// psi in [0, 1] that scales the (least-squares or Green-Gauss) gradient. Used by Solver::residual;
// the unit tests (solver/tests/test_limiter.cpp) call the same functions on synthetic stencils.
//
// `venkatakrishnan` (Venkatakrishnan 1993): psi = min(1, min over faces of phi(d1, d2)), d2 the
// unlimited extrapolated difference to the face, d1 the largest (d2 > 0) or smallest (d2 < 0)
// neighbour difference of the stencil. Its face function phi is smooth, but the stencil max/min,
// the sign switch and the min over faces are not: a Jacobian by finite differences (the LFD, J v of
// Newton-GMRES) sees one side of each switch, a finite oscillation both (docs/lfd.md, alpha 10).
//
// `venkatakrishnan_differentiable`: the same face function with every switch replaced by a
// smooth one of comparable width, so the residual is twice continuously differentiable in the
// state wherever the flux is:
//  - stencil extremes: a chained pairwise soft max (min) with smoothing width s = eps / 2 (eps
//    Venkatakrishnan's own threshold: differences below it count as noise), including the cell
//    itself (difference 0). It is the exact max except where neighbours come within s of each
//    other, and lies above it by 3/16 s per such near-tie, by s at most (the chain saturates):
//    the allowed range widens by that; the soft max is >= 0 (the soft min <= 0), so phi > 0.
//    A soft max from below (never wider than the hard range) was tried: on the ANF coarse at
//    alpha 10 its LFD solve stalled at 3e-3 (600 GMRES iterations; this one: 192 to 1e-5), the
//    reason not found (docs/lfd.md "A differentiable limiter").
//  - the sign of d2: phi(max, d2) and phi(min, d2) blended by a C2 step over |d2| < eps / 4, where
//    both are positive and within ~0.5 of 1 (the limiter is inactive at differences below eps).
//  - the cap at 1 and the min over faces: psi = S(1 - |P(1 - phi_f)|_4), P a C2 positive part of
//    the deficit (exactly 0 when phi_f >= 1, so unlimited cells keep psi = 1 exactly, as with the
//    hard min: no loss of accuracy in smooth flow), |.|_4 the 4-norm over the faces (the max
//    deficit when one face limits, at most 4^(1/4) of it when several do: never less limiting than
//    the min, so no new overshoots from it), S a C2 positive part keeping psi >= 0.
// A product of the face limiters was the other candidate: smooth and bounded too, but it
// compounds every face's small deficit (Venkatakrishnan's phi is ~0.9 in smooth flow at y = 1.5).
#pragma once
#include <algorithm>
#include <cmath>

#include "numerics.hpp"

namespace fosc {

// limiter key of the config: 0 none, 1 venkatakrishnan, 2 venkatakrishnan_differentiable
enum LimiterKind { LIMITER_NONE = 0, LIMITER_VENKATAKRISHNAN = 1, LIMITER_VENKAT_DIFFERENTIABLE = 2 };

// Venkatakrishnan's face function with the hard extremes; |d2| <= tiny counts as no extrapolation
inline double venkatakrishnan_face(double mn, double mx, double d2, double eps2, double tiny) {
  if (d2 > tiny) return venkat(mx, d2, eps2);
  if (d2 < -tiny) return venkat(mn, d2, eps2);
  return 1.0;
}

namespace smooth_limiter {

// Venkatakrishnan's phi(d1, d2) without the division by d2 (defined at d2 = 0, where it is 1);
// the denominator is (d1 + d2/2)^2 + 7/4 d2^2 + eps2 > 0
inline double venkat_phi(double d1, double d2, double eps2) {
  return (d1 * d1 + eps2 + 2.0 * d1 * d2) / (d1 * d1 + 2.0 * d2 * d2 + d1 * d2 + eps2);
}

constexpr double extreme_scale = 0.5;   // soft max/min smoothing width / eps
constexpr double sign_band = 0.5;       // the max/min blend spans |d2| < sign_band eps / 2
constexpr double deficit_width = 0.05;  // P and S are exact beyond this width

// C2 positive part: 0 for x <= 0, x for x >= w, w q(x / w) between, q = 6t^3 - 8t^4 + 3t^5
// (q, q', q'' match both ends); 0 <= result <= max(x, 0)
inline double positive_part(double x, double w) {
  if (x <= 0) return 0.0;
  if (x >= w) return x;
  double t = x / w;
  return w * t * t * t * (6.0 + t * (-8.0 + 3.0 * t));
}

// C2 step from 0 (t <= -1/2) to 1 (t >= 1/2): the quintic smoothstep
inline double step(double t) {
  if (t <= -0.5) return 0.0;
  if (t >= 0.5) return 1.0;
  double u = t + 0.5;
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

// C2 soft |u| with compact smoothing: |u| for |u| >= 1, 3/8 + 3/4 u^2 - 1/8 u^4 inside (value,
// slope and curvature match at |u| = 1; convex, so >= |u|, by at most 3/8 at u = 0)
inline double soft_abs(double u) {
  double a = std::fabs(u);
  if (a >= 1.0) return a;
  double u2 = u * u;
  return 0.375 + u2 * (0.75 - 0.125 * u2);
}

// running soft max of {0, d_1, ...}: m <- (m + d + s soft_abs((d - m) / s)) / 2, the exact max
// unless d is within s of the running value. Chained in stencil order (so the result is
// deterministic and C2 in the d's); no transcendental per neighbour (the least-squares stencil
// has ~67 cells on the ANF meshes: a log-sum-exp made the residual several times dearer).
// It lies above the true max by 3/16 s per near-tie, by s at most: a member at or below the max D
// keeps m <= D + s, since soft_abs <= 1 inside the band.
// one step of it: the running value m and the next member d (is = 1 / s); branch-free, so the
// per-cell loop vectorises over the 5 variables
inline double soft_max_step(double m, double d, double s, double is) {
  double u = (d - m) * is, a = std::fabs(u), u2 = u * u;
  double q = a >= 1.0 ? a : 0.375 + u2 * (0.75 - 0.125 * u2);
  return 0.5 * (m + d + s * q);
}

struct SoftMax {
  double s, is, m = 0.0;  // the member 0 (the cell itself)
  explicit SoftMax(double scale) : s(scale), is(1.0 / scale) {}
  void add(double d) { m = soft_max_step(m, d, s, is); }
  double value() const { return m; }
};

// the limiter of one variable of one cell: neighbour differences first, then the face differences
struct Differentiable {
  double eps, eps2;
  SoftMax up, down;  // down: the max of the negated differences
  double norm4 = 0.0, dmax = 0.0, dmin = 0.0;
  explicit Differentiable(double e2) : eps(std::sqrt(e2)), eps2(e2), up(extreme_scale * eps), down(extreme_scale * eps) {}
  void neighbour(double d) {
    up.add(d);
    down.add(-d);
  }
  void faces_begin() { faces_begin(up.value(), -down.value()); }
  // the soft extremes computed elsewhere (residual.cpp: soft_max_step over the stencil)
  void faces_begin(double soft_max, double soft_min) {
    dmax = soft_max;
    dmin = soft_min;
  }
  // d2: the unlimited extrapolated difference to one face
  void face(double d2) {
    double w = step(d2 / (sign_band * eps));
    double phi;
    if (w >= 1.0) phi = venkat_phi(dmax, d2, eps2);
    else if (w <= 0.0) phi = venkat_phi(dmin, d2, eps2);
    else phi = w * venkat_phi(dmax, d2, eps2) + (1.0 - w) * venkat_phi(dmin, d2, eps2);
    double x = positive_part(1.0 - phi, deficit_width);
    double x2 = x * x;
    norm4 += x2 * x2;
  }
  double psi() const { return positive_part(1.0 - std::sqrt(std::sqrt(norm4)), deficit_width); }
};

}  // namespace smooth_limiter

}  // namespace fosc
