// LU-SGS (Jameson-Yoon / Luo; Rusanov splitting of the first-order Jacobian): the forward and
// backward sweep of lusgs(), further symmetric sweeps, and the wall cells' 3x3 blocks.
#include <omp.h>

#include "numerics.hpp"
#include "colour_sweep.hpp"
#include "solver.hpp"

using namespace fosc;

void Solver::prepare_wall_diag(const double* D, double fac) {
#pragma omp parallel for schedule(static)
  for (int k = 0; k < (int)wlist.size(); ++k) {
    int c = wlist[k];
    const double* n = &Dn[6 * k];
    double a = D[c] + fac * n[0], b = fac * n[1], cc = fac * n[2], d = D[c] + fac * n[3], e = fac * n[4],
           f = D[c] + fac * n[5];
    double i00 = d * f - e * e, i01 = cc * e - b * f, i02 = b * e - cc * d;
    double i11 = a * f - cc * cc, i12 = b * cc - a * e, i22 = a * d - b * b;
    double inv = 1.0 / (a * i00 + b * i01 + cc * i02);
    double* o = &Minv[6 * k];
    o[0] = i00 * inv; o[1] = i01 * inv; o[2] = i02 * inv; o[3] = i11 * inv; o[4] = i12 * inv; o[5] = i22 * inv;
  }
}

namespace {
// The one D^-1 solve of the sweeps, x = D_c^-1 r: the scalar diagonal, or at a wall cell (wcell >=
// 0, Minv its 3x3 block inverse) the normal-momentum block for the momenta. Subtract: dU_c -= x
// (backward sweep of lusgs), else dU_c = x. The two forms are written out with dU indexed as in
// the loops: a version through a row pointer compiled to other FMA contractions (last-bit
// changes of every result), and results must stay bit-for-bit.
template <bool Subtract>
inline void diag_solve(const double* r, const double* D, const int* wcell, const double* Minv, int c, double* dU) {
  double id = 1.0 / D[c];
  int wk = wcell[c];
  if (wk < 0) {
    if constexpr (Subtract) for (int k = 0; k < 5; ++k) dU[5 * c + k] -= r[k] * id;
    else for (int k = 0; k < 5; ++k) dU[5 * c + k] = r[k] * id;
  } else if constexpr (Subtract) {
    const double* o = &Minv[6 * wk];
    dU[5 * c] -= r[0] * id;
    dU[5 * c + 1] -= o[0] * r[1] + o[1] * r[2] + o[2] * r[3];
    dU[5 * c + 2] -= o[1] * r[1] + o[3] * r[2] + o[4] * r[3];
    dU[5 * c + 3] -= o[2] * r[1] + o[4] * r[2] + o[5] * r[3];
    dU[5 * c + 4] -= r[4] * id;
  } else {
    const double* o = &Minv[6 * wk];
    dU[5 * c] = r[0] * id;
    dU[5 * c + 1] = o[0] * r[1] + o[1] * r[2] + o[2] * r[3];
    dU[5 * c + 2] = o[1] * r[1] + o[3] * r[2] + o[4] * r[3];
    dU[5 * c + 3] = o[2] * r[1] + o[4] * r[2] + o[5] * r[3];
    dU[5 * c + 4] = r[4] * id;
  }
}

// The off-diagonal block of the Rusanov-split first-order Jacobian applied to a neighbour's dU:
// 0.5 (A_f J(W_j; n) dU_j - lambda_f A_f dU_j), n the outward normal of the relaxed cell c (sg = -1
// when c is the right cell of face f, i.e. j < c). Added to s (or subtracted: the forward pass of
// lusgs() takes it off the right-hand side directly); the one place the term is written, in the
// two forms the sweeps had, so that results stay bit-for-bit.
struct OffDiagonal {
  const double *W, *nI, *vn, *lamA, *A;
  double g;
  template <bool Subtract>
  void add(int j, int f, double sg, const double* dU, double* s) const {
    double n[3] = {sg * nI[3 * f], sg * nI[3 * f + 1], sg * nI[3 * f + 2]};
    double dF[5];
    jac_vec(W + 5 * j, n, sg * vn[f], g, dU + 5 * j, dF);
    double a = A[f], la = lamA[f];
    if constexpr (Subtract) for (int k = 0; k < 5; ++k) s[k] -= 0.5 * (a * dF[k] - la * dU[5 * j + k]);
    else for (int k = 0; k < 5; ++k) s[k] += 0.5 * (a * dF[k] - la * dU[5 * j + k]);
  }
};
}

void Solver::lusgs(const double* rhs, const double* D, double* dU) {
  const int ncol = (int)m.colour_start.size() - 1;
  const int* s0 = sw_start.data();
  const int* sm = sw_mid.data();
  const int* snb = sw_nb.data();
  const int* sf = sw_face.data();
  const OffDiagonal off{W.data(), nI.data(), vnf.data(), lamA.data(), m.fA.data(), g};
  double* up = sgs_other.data();
#pragma omp parallel
  {
    for (int col = 0; col < ncol; ++col) {
#pragma omp for schedule(dynamic, 1)
      for (int bk = m.colour_start[col]; bk < m.colour_start[col + 1]; ++bk) {
        for (int c = m.block_start[bk]; c < m.block_start[bk + 1]; ++c) {
          double r[5];
          for (int k = 0; k < 5; ++k) r[k] = rhs[5 * c + k];
          for (int q = s0[c]; q < sm[c]; ++q) off.add<true>(snb[q], sf[q], -1.0, dU, r);  // j < c
          diag_solve<false>(r, D, wcell.data(), Minv.data(), c, dU);
        }
      }
    }
    for (int col = ncol - 1; col >= 0; --col) {
#pragma omp for schedule(dynamic, 1)
      for (int bk = m.colour_start[col]; bk < m.colour_start[col + 1]; ++bk) {
        for (int c = m.block_start[bk + 1] - 1; c >= m.block_start[bk]; --c) {
          double r[5] = {0, 0, 0, 0, 0};
          for (int q = sm[c]; q < s0[c + 1]; ++q) off.add<false>(snb[q], sf[q], 1.0, dU, r);  // j > c
          for (int k = 0; k < 5; ++k) up[5 * c + k] = r[k];  // for the first forward pass of sgs_sweeps
          diag_solve<true>(r, D, wcell.data(), Minv.data(), c, dU);
        }
      }
    }
  }
  sgs_sums_of = dU;
}

// Additional symmetric Gauss-Seidel sweeps on (D + O) dU = rhs after lusgs() (which is the first
// sweep from dU = 0): every cell uses the latest dU of all its neighbours. Same colouring as lusgs,
// so the result is independent of the thread count.
// Each relaxation computes only half of its off-diagonal sum. In the forward pass the neighbours
// j > c still have the values of the backward pass before, in which c was relaxed after them: the
// sum over them is the one that relaxation computed (kept in sgs_other). Likewise the backward pass
// reuses the forward pass's sum over j < c. The same Gauss-Seidel iteration (equal up to the
// rounding of the split sum), at about half the flux-Jacobian products: with the default 4 sweeps
// the sweeps were as costly as the residual evaluation of an inner iteration (ANF medium, perf).
void Solver::sgs_sweeps(const double* rhs, const double* D, double* dU, int nsweep) {
  const OffDiagonal off{W.data(), nI.data(), vnf.data(), lamA.data(), m.fA.data(), g};
  // the other side's sums come from the lusgs() (or sgs_sweeps) just before on the same dU; they
  // depend on dU and on the state of the last residual evaluation only, not on rhs or D. Otherwise
  // the first forward pass computes them itself.
  const bool have_upper = sgs_sums_of == dU;
  double* other = sgs_other.data();
  // neighbours j of c with lower (j < c) or higher index
  const int* s0 = sw_start.data();
  const int* sm = sw_mid.data();
  const int* snb = sw_nb.data();
  const int* sf = sw_face.data();
  auto side_sum = [&](int c, bool lower, double* s) {
    for (int k = 0; k < 5; ++k) s[k] = 0.0;
    const double sg = lower ? -1.0 : 1.0;
    for (int q = lower ? s0[c] : sm[c], q1 = lower ? sm[c] : s0[c + 1]; q < q1; ++q)
      off.add<false>(snb[q], sf[q], sg, dU, s);
  };
  // no sums kept from before: the j > c side of the first forward pass, from the dU it starts
  // from (those neighbours are relaxed after c in that pass)
  if (!have_upper) {
#pragma omp parallel for schedule(static)
    for (int c = 0; c < m.ncell; ++c) side_sum(c, false, other + 5 * c);
  }
  auto relax = [&](int c, bool forward) {
    double own[5], r[5];
    side_sum(c, forward, own);  // forward: the neighbours just relaxed (j < c); backward: j > c
    double* o = other + 5 * c;
    for (int k = 0; k < 5; ++k) {
      r[k] = rhs[5 * c + k] - (own[k] + o[k]);
      o[k] = own[k];  // the next pass (the other direction) reuses this side
    }
    diag_solve<false>(r, D, wcell.data(), Minv.data(), c, dU);
  };
  symmetric_colour_sweeps(m, nsweep, relax);
  sgs_sums_of = dU;
}
