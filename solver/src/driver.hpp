// The run of a case, by job: run.cpp (setup, initial state, outputs) calls steady.cpp (the
// pseudo-time phase) and unsteady.cpp (BDF2 dual time); both get their implicit update dU from
// PseudoTimeUpdate (pseudo_time.cpp), the one place where the linear solve is chosen.
#pragma once
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "io.hpp"
#include "solver.hpp"

class Krylov;

// The implicit update of one pseudo-time iteration. Requires that the last S.residual() call was
// at (U, fr, order); fills dU from rhs = -R* (steady: -R; dual time: -(R + V/dt BDF terms)).
// LU-SGS (lusgs_sweeps symmetric sweeps) or Newton-GMRES (linear_solver = gmres, krylov.cpp).
// A new implicit method plugs in here: steady() and inner() are its only callers' view.
class PseudoTimeUpdate {
 public:
  explicit PseudoTimeUpdate(Solver& S);
  ~PseudoTimeUpdate();
  // steady phase: local CFL per cell; res0, res: first and current residual (SER of GMRES).
  // Returns 0: an LU-SGS update, 1: a Newton step, 2: a Newton step whose linear solve failed,
  // replaced by LU-SGS (the steady Newton stage's SER then restarts: newton_res_switch() = res)
  int steady(const double* U, const Frame& fr, int order, const std::vector<double>& cflc, double res0, double res,
              const double* rhs, double* dU);
  // dual-time inner iteration: a0 = BDF coefficient of U^{n+1}, dt the physical step; r0, r:
  // first and current inner residual of the step
  void inner(const double* U, const Frame& fr, int order, double dt, double a0, double r0, double r, const double* rhs,
             double* dU);
  // a new physical step: the Newton solver re-assembles its first-order Jacobian
  void new_step();
  // steady_solver = newton: from now on steady() takes Newton-GMRES steps (linear_solver lusgs
  // keeps LU-SGS for the dual-time inner iterations), pseudo-time CFL = newton_cfl_start x
  // res_switch / res (SER), at most newton_cfl_max, times the local CFL's cut cflc / cfl_max per cell
  void start_steady_newton(double res_switch);
  bool steady_newton() const { return (bool)Ks; }
  double newton_res_switch() const { return res_switch; }
  // end of the steady phase: the steady Newton solver's memory (J1, ILU, Krylov basis) is freed
  void end_steady_newton();
  // the steady phase's Newton solver (nullptr for LU-SGS; its counters go to the log)
  Krylov* krylov() const { return Ks ? Ks.get() : K.get(); }

 private:
  // (D + O) dU = rhs by LU-SGS with the wall blocks prepared for the Jacobian factor hom
  void lusgs_solve(const double* rhs, double hom, double* dU);
  Solver& S;
  std::unique_ptr<Krylov> K;
  std::unique_ptr<Krylov> Ks;  // Newton stage of the steady phase (steady_solver = newton, linear_solver = lusgs)
  double res_switch = 0;
  std::vector<double> D;  // LU-SGS diagonal per cell
};

struct SteadyResult {
  int iterations = 0;  // iterations done in total (incl. those before a restart)
  double res0 = 0;     // residual of the first iteration (or of the restart's checkpoint)
  double sa_res0 = 0;  // model = sa: the SA residual of the first iteration
  std::string status;  // converged (residual criterion: mean flow and, model = sa, SA) | settled (forces) | unsteady (neither; steady.json)
};

// Steady (pseudo-time) phase at frame fr (an unsteady run: motion row 0, grid velocities
// included). U: start state, updated in place. restart: checkpoint of an interrupted steady
// phase, or nullptr. Writes the history hist_path and checkpoint.bin every checkpoint_every
// iterations and at the last.
SteadyResult steady_phase(Solver& S, PseudoTimeUpdate& upd, const Frame& fr, const std::string& hist_path,
                          const Checkpoint* restart, std::vector<double>& U);

// Time-accurate phase (BDF2, first step BDF1; dual time), steps from restart->step (restart:
// checkpoint of an interrupted time-accurate phase) or from 0 with U^0 = Un, to n_steps. Writes
// history_file and checkpoint.bin; Un is the final state, S holds an evaluation at it.
void time_accurate_phase(Solver& S, PseudoTimeUpdate& upd, const MotionTable& mt, double dt, const Checkpoint* restart,
                         std::vector<double>& Un);

inline Frame frame_at(const MotionTable& mt, int n) {
  double d[3] = {mt.d[0][n], mt.d[1][n], mt.d[2][n]}, v[3] = {mt.v[0][n], mt.v[1][n], mt.v[2][n]};
  return make_frame(mt.th[n], mt.thd[n], d, v);
}

// A time-accurate case whose fit drops a transient cycle (inner_transient_steps > 0): that cycle
// absorbs what the steady start leaves, so the start stops at the looser start_force_tol. The one
// test of it: the steady phase's force tolerance and the dual time's "U^0 is a loose state"
// (no extrapolation from it) both follow it.
inline bool start_loosened(const Config& c) {
  return c.unsteady && c.inner_transient_steps > 0 && c.start_force_tol > c.steady_force_tol && c.steady_force_tol > 0;
}

// The steady start's local CFL of a cell after an update: halved (not below cfl_floor) where the
// update had to be damped to keep the state physical, else regrown by cfl_growth (the ramp caps it)
inline double local_cfl_after_update(bool damped, double cfl, const Config& c) {
  return damped ? std::max(c.cfl_floor, 0.5 * cfl) : cfl * c.cfl_growth;
}

// diverged: not finite or grown by 1e8 over the reference residual of the phase
inline bool diverged(double r, double ref) { return !std::isfinite(r) || (ref > 0 && r > 1e8 * ref); }

inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// When a phase writes checkpoint.bin: every checkpoint_every steps (steady: iterations), at its
// last one, and once checkpoint_seconds of wall time have passed since the last checkpoint, so that
// an interrupted long run (a RANS step of the medium mesh takes minutes) loses at most about that
// much. What a checkpoint holds does not depend on when it is written: a restart from any step is
// bit-for-bit.
class CheckpointClock {
 public:
  CheckpointClock(int every, double seconds) : every_(every), seconds_(seconds), last_(now()) {}
  bool due(int step, int last_step) const {
    return step % every_ == 0 || step == last_step || (seconds_ > 0 && now() - last_ >= seconds_);
  }
  void written() { last_ = now(); }

 private:
  int every_;
  double seconds_, last_;
};
