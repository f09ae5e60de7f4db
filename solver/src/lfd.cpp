// Linearised frequency domain: see lfd.hpp and docs/lfd.md. The steady state, the right-hand
// sides, the 2x2-block operator and the force amplitudes are one operator whose pieces share the
// same finite-difference steps; GMRES and the J v are those of Newton-GMRES (linalg/, krylov.hpp).
#include "lfd.hpp"

#include <memory>

#include "implicit.hpp"
#include "io.hpp"
#include "krylov.hpp"
#include "linalg/gmres.hpp"
#include "linalg/gmres_dr.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace {

// Central-difference step of the frame and force linearisation, as an angle [rad]: the motion
// p_hat is scaled so that its equivalent angle is this; truncation ~ step^2, round-off ~ 1e-16/step.
const double FRAME_STEP = 1e-4;

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The linearised operator about (U0, frame 0).
struct Linear {
  Solver& S;
  const Mesh& m;
  const Config& cfg;
  int n, n5;
  StateDot sd;  // the inner product of Newton-GMRES (krylov.hpp), over both halves as 2n cells
  FdJacobian jac;
  Frame fr0;
  std::vector<double> U0, R0, W0, L0, D;
  double sym[2] = {0, 0};
  std::unique_ptr<FirstOrderJacobian> J1;
  long n_res = 0;

  Linear(Solver& s, const std::vector<double>& u0) : S(s), m(s.m), cfg(s.cfg), sd(s.cfg), jac(s, sd), U0(u0) {
    n = m.ncell;
    n5 = 5 * n;
    const double d0[3] = {0, 0, 0};
    fr0 = make_frame(0.0, 0.0, d0, d0);
    D.resize(n);
    // frozen (lfd_limiter = frozen): J, dR/dp and the forces with the limiter values the steady
    // state was converged with (R(U0) = 0 holds for those); linearised: every evaluation
    // recomputes them, so the finite differences include d psi / dU
    if (cfg.lfd_limiter == 1) S.limiter_frozen = false;
    base();
    S.limiter_frozen = cfg.lfd_limiter == 0;
    R0 = S.Res;
    W0 = S.W;
    L0 = S.lamA;
    // LU-SGS diagonal of the preconditioner: the first-order (Rusanov-split) Jacobian plus a
    // pseudo-time term at CFL lfd_cfl (large: the preconditioner approximates J itself)
    for (int c = 0; c < n; ++c) D[c] = 0.5 * cfg.lusgs_omega * S.Dsum[c] + S.Dall[c] / cfg.lfd_cfl;
    S.prepare_wall_diag(D.data(), 0.5 * cfg.lusgs_omega);
    if (cfg.lfd_preconditioner == 1) {
      // block ILU(0) of J1 + V/dtau (the s V coupling left out: a real preconditioner of both halves)
      J1.reset(new FirstOrderJacobian(S, cfg.ilu_single != 0));
      J1->assemble(U0.data(), fr0);
      std::vector<double> shift(n);
      for (int c = 0; c < n; ++c) shift[c] = S.Dall[c] / cfg.lfd_cfl;
      J1->factor(shift.data());
    }
    jac.set_base(U0.data(), R0.data(), fr0, cfg.order);
  }

  // base evaluation: restores W, lamA, the face normals and grid speeds of frame 0 in S
  void base() {
    S.residual(U0.data(), fr0, cfg.order);
    ++n_res;
  }

  // J z by a forward difference of the full second-order residual
  void jv(const double* z, double* out) {
    jac.apply(z, out);
    ++n_res;
  }

  // [J + sr V, -si V; si V, J + sr V] x, s = sr + i si the symbol of d/dt (i w for the exact one)
  void matvec(const double* x, double* y) {
    jv(x, y);
    jv(x + n5, y + n5);
    const double sr = sym[0], si = sym[1];
#pragma omp parallel for schedule(static)
    for (int c = 0; c < n; ++c) {
      const double vr = sr * m.vol[c], vi = si * m.vol[c];
      for (int k = 0; k < 5; ++k) {
        const int i = 5 * c + k;
        const double xr = x[i], xi = x[n5 + i];
        y[i] += vr * xr - vi * xi;
        y[n5 + i] += vr * xi + vi * xr;
      }
    }
  }

  // block-diagonal preconditioner: LU-SGS sweeps (first-order J) on each half
  void precond(const double* x, double* y) {
    if (J1) {
      J1->apply(x, y);
      J1->apply(x + n5, y + n5);
      return;
    }
    std::swap(S.W, W0);
    std::swap(S.lamA, L0);
    for (int h = 0; h < 2; ++h) {
      S.lusgs(x + h * n5, D.data(), y + h * n5);
      if (cfg.lfd_precond_sweeps > 1) S.sgs_sweeps(x + h * n5, D.data(), y + h * n5, cfg.lfd_precond_sweeps - 1);
    }
    std::swap(S.W, W0);
    std::swap(S.lamA, L0);
    S.forget_sgs_sums();  // the sums were of W0, L0
  }

  Frame frame(const LfdMode& md, int part, double s) const {
    double d0[3] = {0, 0, 0}, v[3];
    for (int k = 0; k < 3; ++k) v[k] = s * md.v[k][part];
    return make_frame(s * md.th[part], s * md.thd[part], d0, v);
  }
};

std::string fmt(double x) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

}  // namespace

std::vector<LfdMode> read_lfd_modes(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FoscError(4, "cannot open the lfd file '" + path + "' (config key 'lfd_file')");
  std::string line;
  if (!std::getline(in, line)) throw FoscError(2, "lfd file '" + path + "' is empty");
  const std::vector<std::string> cols = csv_columns(line);
  const std::vector<std::string> need = {"mode", "omega", "theta_re", "theta_im", "theta_dot_re", "theta_dot_im",
                                         "vx_re", "vx_im", "vy_re", "vy_im", "vz_re", "vz_im"};
  const std::vector<int> ix = csv_require(cols, need, "lfd file '" + path + "'");
  int is[2] = {-1, -1};  // optional symbol of d/dt
  for (size_t j = 0; j < cols.size(); ++j) {
    if (cols[j] == "s_re") is[0] = (int)j;
    if (cols[j] == "s_im") is[1] = (int)j;
  }
  std::vector<LfdMode> out;
  long lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) f.push_back(c);
    if (f.size() != cols.size())
      throw FoscError(2, "lfd file '" + path + "' line " + std::to_string(lineno) + ": wrong number of columns");
    auto num = [&](int k) {
      char* end = nullptr;
      double x = std::strtod(f[ix[k]].c_str(), &end);
      if (end == f[ix[k]].c_str() || !std::isfinite(x))
        throw FoscError(2, "lfd file '" + path + "' line " + std::to_string(lineno) + ": bad number in '" + need[k] + "'");
      return x;
    };
    LfdMode md;
    md.name = f[ix[0]];
    md.omega = num(1);
    md.th[0] = num(2); md.th[1] = num(3);
    md.thd[0] = num(4); md.thd[1] = num(5);
    for (int d = 0; d < 3; ++d) { md.v[d][0] = num(6 + 2 * d); md.v[d][1] = num(7 + 2 * d); }
    md.s[1] = md.omega;
    if (is[0] >= 0 && is[1] >= 0) {
      for (int p = 0; p < 2; ++p) {
        char* end = nullptr;
        md.s[p] = std::strtod(f[is[p]].c_str(), &end);
        if (end == f[is[p]].c_str() || !std::isfinite(md.s[p]))
          throw FoscError(2, "lfd file '" + path + "' line " + std::to_string(lineno) + ": bad number in 's_re'/'s_im'");
      }
    }
    if (!(md.omega > 0)) throw FoscError(2, "lfd file '" + path + "' line " + std::to_string(lineno) + ": omega must be > 0");
    out.push_back(md);
  }
  if (out.empty()) throw FoscError(2, "lfd file '" + path + "' has no modes");
  return out;
}

int run_lfd(Solver& S, const std::vector<double>& U0, const std::string& steady_status, int steady_iters) {
  const Config& cfg = S.cfg;
  std::vector<LfdMode> modes = read_lfd_modes(cfg.lfd_file);
  const double t0 = now();
  Linear L(S, U0);
  const Coeffs c0 = S.forces();
  const int n = L.n, n5 = L.n5, N = 2 * n5;
  const double V2 = cfg.u_inf * cfg.u_inf + cfg.v_inf * cfg.v_inf + cfg.w_inf * cfg.w_inf, Vinf = std::sqrt(V2);
  // settled (forces and moments steady, residual not yet at steady_tol) is a steady state too
  const bool skip = cfg.lfd_require_steady && steady_status != "converged" && steady_status != "settled";
  std::printf("lfd: %zu mode(s), steady state %s after %d iterations%s, setup %.2f s\n", modes.size(),
              steady_status.c_str(), steady_iters, skip ? ": linear solves skipped (lfd_require_steady = 1)" : "",
              now() - t0);
  std::fflush(stdout);

  std::string tmp = "lfd_result.csv.tmp";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f) throw FoscError(4, "cannot write '" + tmp + "'");
  std::fputs("mode,omega,status,steady_status,steady_iters,gmres_iters,residual_evals,linear_residual,seconds,"
             "CA0,CN0,Cm0,CA_re,CA_im,CN_re,CN_im,Cm_re,Cm_im\n", f);
  const auto dot = [&](const double* a, const double* b) { return L.sd(a, b, 2 * n); };
  const auto A = [&](const double* x, double* y) { L.matvec(x, y); };
  const auto M = [&](const double* x, double* y) { L.precond(x, y); };
  // lfd_deflate > 0: GMRES-DR (deflated restarts); else LGMRES with lfd_augment corrections
  fosc::linalg::FGMRES gm;
  fosc::linalg::GmresDR gdr;
  const bool deflated = cfg.lfd_deflate > 0;
  if (deflated) {
    gdr.resize(N, cfg.lfd_restart, cfg.lfd_deflate);
    gdr.set_verify(true);
  } else {
    gm.resize(N, cfg.lfd_restart, false, cfg.lfd_augment);  // a fixed preconditioner: the basis only
    // each mode after the first starts with the LGMRES corrections the one before kept: the same
    // operator (up to the symbol), so its slow components are those of the next solve too
    // (ANF medium alpha 0, lfd_tol 1e-4: plunge 187 GMRES iterations after the pitch, 209 alone)
    gm.set_recycle(true);
    // "solved" must mean the true residual: the recurrence agrees with it to 3 digits with the
    // default preconditioner, but not in general (5x apart with a coarse-grid correction, docs/lfd.md)
    gm.set_verify(true);
  }
  std::vector<double> b(N), x(N), r(N), Rp(n5), Up(n5);
  for (size_t im = 0; im < modes.size(); ++im) {
    const LfdMode& md = modes[im];
    const double tm = now();
    const long res0 = L.n_res;
    L.sym[0] = md.s[0];
    L.sym[1] = md.s[1];
    // equivalent angle of the motion: scales the central-difference steps
    double aeq = 0;
    for (int p = 0; p < 2; ++p) {
      aeq = std::max(aeq, std::fabs(md.th[p]));
      aeq = std::max(aeq, std::fabs(md.thd[p]) * cfg.ref_length / (2 * Vinf));
      for (int d = 0; d < 3; ++d) aeq = std::max(aeq, std::fabs(md.v[d][p]) / Vinf);
    }
    if (skip || !(aeq > 0)) {
      std::fprintf(f, "%s,%s,%s,%s,%d,0,0,nan,0,%s,%s,%s,nan,nan,nan,nan,nan,nan\n", md.name.c_str(),
                   fmt(md.omega).c_str(), skip ? "skipped" : "no_motion", steady_status.c_str(), steady_iters,
                   fmt(c0.c[0]).c_str(), fmt(c0.c[2]).c_str(), fmt(c0.c[4]).c_str());
      continue;
    }
    const double s = FRAME_STEP / aeq;
    // b = dR/dp p_hat (real and imaginary parts), central differences in the frame parameters
    for (int part = 0; part < 2; ++part) {
      S.residual(U0.data(), L.frame(md, part, s), cfg.order);
      Rp = S.Res;
      S.residual(U0.data(), L.frame(md, part, -s), cfg.order);
      L.n_res += 2;
      const double i2s = 0.5 / s;
      for (int i = 0; i < n5; ++i) b[part * n5 + i] = -(Rp[i] - S.Res[i]) * i2s;  // right-hand side -b
    }
    L.base();  // the preconditioner reads the face normals and grid speeds of frame 0
    std::fill(x.begin(), x.end(), 0.0);
    // the residual history: every 10th iteration (recurrence) and the true residual at each restart
    const auto log_residual = [&](int it, double rr, bool restart) {
      if (restart || it % 10 == 0) {
        std::printf("LFD %s %d %.3e%s\n", md.name.c_str(), it, rr, restart ? " restart (true residual)" : "");
        std::fflush(stdout);
      }
    };
    const fosc::linalg::GmresResult gr =
        deflated ? gdr.solve(A, M, dot, b.data(), x.data(), cfg.lfd_tol, cfg.lfd_max_iter, log_residual)
                 : gm.solve(A, M, dot, b.data(), x.data(), cfg.lfd_tol, cfg.lfd_max_iter, log_residual);
    const int its = gr.iterations;
    if (deflated)
      std::printf("lfd %s: GMRES-DR(%d, %d), %d deflated restarts\n", md.name.c_str(), cfg.lfd_restart, cfg.lfd_deflate,
                  gdr.deflated_restarts());
    // the true linear residual |A x - b| / |b| (not the recurrence): the verified GMRES ends on it
    const double lin_res = gr.rel_residual;
    if (std::getenv("FOSC_LFD_CHECK")) {
      // the finite-difference J v at the solution: the true residual with other steps (a smooth
      // operator changes only by the truncation ~ step and the round-off ~ 1e-16 / step), and
      // additivity J (Ur + Ui) = J Ur + J Ui (the limiter's switches break it)
      const double st0 = L.jac.step, bb = dot(b.data(), b.data());
      for (double fct : {1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3}) {
        L.jac.step = st0 * fct;
        L.matvec(x.data(), r.data());
        for (int i = 0; i < N; ++i) r[i] -= b[i];
        std::printf("lfd check %s: step x %g: true residual %.3e\n", md.name.c_str(), fct, std::sqrt(dot(r.data(), r.data()) / bb));
      }
      L.jac.step = st0;
      std::vector<double> sum(n5), ja(n5), jb(n5), jab(n5);
      for (int i = 0; i < n5; ++i) sum[i] = x[i] + x[n5 + i];
      L.jv(x.data(), ja.data());
      L.jv(x.data() + n5, jb.data());
      L.jv(sum.data(), jab.data());
      double num = 0, den = 0;
      for (int i = 0; i < n5; ++i) r[i] = jab[i] - ja[i] - jb[i];
      num = L.sd(r.data(), r.data(), n);
      den = L.sd(jab.data(), jab.data(), n);
      std::printf("lfd check %s: |J(Ur+Ui) - J Ur - J Ui| / |J(Ur+Ui)| = %.3e\n", md.name.c_str(), std::sqrt(num / den));
      L.base();
    }
    // force amplitudes: C_hat = dC/dU U_hat + dC/dp p_hat, one central difference along (U_hat, p_hat)
    double ch[2][3];
    for (int part = 0; part < 2; ++part) {
      Coeffs cc[2];
      for (int sg = 0; sg < 2; ++sg) {
        const double ss = sg == 0 ? s : -s;
        for (int i = 0; i < n5; ++i) Up[i] = U0[i] + ss * x[part * n5 + i];
        S.residual(Up.data(), L.frame(md, part, ss), cfg.order);
        cc[sg] = S.forces();
      }
      L.n_res += 2;
      ch[part][0] = (cc[0].c[0] - cc[1].c[0]) * 0.5 / s;
      ch[part][1] = (cc[0].c[2] - cc[1].c[2]) * 0.5 / s;
      ch[part][2] = (cc[0].c[4] - cc[1].c[4]) * 0.5 / s;
    }
    L.base();
    // solved: the true residual reached lfd_tol (the verified GMRES stops on it; the
    // finite-difference J v is good to ~1e-6 of |b| on the ANF coarse, FOSC_LFD_CHECK, docs/lfd.md)
    const bool solved = lin_res <= cfg.lfd_tol;
    const double el = now() - tm;
    std::printf("lfd %s: %d GMRES iterations, %ld residual evaluations, linear residual %.3e, %.2f s, "
                "Cm_hat %.8g %+.8gi\n", md.name.c_str(), its, L.n_res - res0, lin_res, el, ch[0][2], ch[1][2]);
    std::fflush(stdout);
    std::fprintf(f, "%s,%s,%s,%s,%d,%d,%ld,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s\n", md.name.c_str(), fmt(md.omega).c_str(),
                 solved ? "solved" : "not_solved", steady_status.c_str(), steady_iters, its, L.n_res - res0,
                 fmt(lin_res).c_str(), fmt(el).c_str(), fmt(c0.c[0]).c_str(), fmt(c0.c[2]).c_str(),
                 fmt(c0.c[4]).c_str(), fmt(ch[0][0]).c_str(), fmt(ch[1][0]).c_str(), fmt(ch[0][1]).c_str(),
                 fmt(ch[1][1]).c_str(), fmt(ch[0][2]).c_str(), fmt(ch[1][2]).c_str());
    std::fflush(f);
    if (cfg.lfd_write_field) {
      // the complex state amplitude (internal cell order is not the mesh order: write in mesh order)
      std::string path = "lfd_" + md.name + ".bin", t2 = path + ".tmp";
      FILE* g = std::fopen(t2.c_str(), "wb");
      if (!g) throw FoscError(4, "cannot write '" + t2 + "'");
      int64_t nn = n;
      std::vector<double> o((size_t)10 * n);
      for (int c = 0; c < n; ++c)
        for (int k = 0; k < 5; ++k) {
          o[10 * (size_t)S.m.orig[c] + k] = x[5 * c + k];
          o[10 * (size_t)S.m.orig[c] + 5 + k] = x[n5 + 5 * c + k];
        }
      bool ok = std::fwrite(&nn, 8, 1, g) == 1 && std::fwrite(o.data(), 8, o.size(), g) == o.size();
      ok = (std::fclose(g) == 0) && ok;
      if (!ok || std::rename(t2.c_str(), path.c_str()) != 0) throw FoscError(4, "cannot write '" + path + "'");
    }
  }
  bool ok = std::fclose(f) == 0;
  if (!ok || std::rename(tmp.c_str(), "lfd_result.csv") != 0) throw FoscError(4, "cannot write 'lfd_result.csv'");
  std::printf("lfd: done, %ld residual evaluations, %.2f s\n", L.n_res, now() - t0);
  return 0;
}
