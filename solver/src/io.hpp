// Files of a case directory: history.csv, checkpoint.bin, solution.bin, surface.csv, motion.csv
// (formats: docs/solver.md "Run behaviour and files"). Every whole-file output is written to
// <path>.tmp and renamed, so a killed run never leaves a half-written file.
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "fosc.hpp"

class Solver;
struct Coeffs;

// history.csv: one row per physical step (steady: per iteration), flushed each row.
struct History {
  FILE* f = nullptr;
  std::string path;
  bool viscous = false;  // model != euler: the *_visc columns after the totals (docs/solver.md)
  // truncate_after: keep the header and the rows with step <= keep_step of an existing file
  // (restart), else start a new file.
  void open(const std::string& p, bool truncate_after, long keep_step);
  void row(long step, double t, int inner, double r0, double r1, const Coeffs& c);
  void close();
  ~History() { close(); }
};

// "<history stem>_steady.csv": the steady start of a time-accurate run.
std::string steady_history_name(const std::string& history_file);

// checkpoint.bin: everything a restart needs to continue bit for bit.
struct Checkpoint {
  int32_t phase = 0;  // 0 steady, 1 unsteady
  int32_t step = 0;   // steady: iterations done; unsteady: time level n of Un
  int32_t has_prev = 0;
  double res_ref = 0, res0 = 0;
  std::vector<double> Un, Unm1;
  int32_t frozen = 0;       // steady phase: limiter frozen (then Psi follows)
  std::vector<double> Psi;  // frozen limiter values (5 per cell)
  std::vector<double> cflc; // steady phase: local CFL per cell
  int32_t second = 1;       // steady phase: second order started (first-order start done)
  std::vector<double> nut, nutm1;  // model = sa: nu_tilde (steady; unsteady: level n) and level n-1
  double sa_res0 = 0;              // model = sa, steady phase: the SA residual of the first iteration (0: none kept)
  // steady phase of steady_solver = newton (trailer absent otherwise and in older checkpoints)
  int32_t has_stage = 0;
  int32_t newton = 0;              // 1: the Newton-GMRES stage has started
  int32_t second_iter = 0;         // iteration of the first second-order evaluation (stall window)
  double res_switch = 0;           // residual at the switch to Newton (its SER reference)
  int32_t newton_failed = 0;       // Newton steps replaced by LU-SGS so far (has_stage 2; 1: older, none)
};

// The steady phase's stage for the checkpoint (steady_solver = newton)
struct SteadyStage {
  bool newton = false;
  int second_iter = 0;
  double res_switch = 0;
  int newton_failed = 0;  // Newton steps whose linear solve failed (steady_newton_max_failures)
};

// The one place a checkpoint is assembled from the solver state. Steady phase: U after iteration
// `it`, the limiter values if frozen, the local CFL (nullptr: none) and the first-order-start flag.
Checkpoint steady_checkpoint(const Solver& S, int it, double res0, const std::vector<double>& U,
                             const std::vector<double>* cflc, bool second_started, double sa_res0 = 0,
                             const SteadyStage* stage = nullptr);
// Time-accurate phase: the two time levels after step `step`.
Checkpoint unsteady_checkpoint(int step, double res_ref, const std::vector<double>& Un, const std::vector<double>& Unm1);

void write_checkpoint(const std::string& path, int64_t ncell, const Checkpoint& ck);
Checkpoint read_checkpoint(const std::string& path, int64_t ncell);

// solution.bin: int64 n then n x (rho, u, v, w, p) in mesh element order; with nut (model = sa)
// a trailer follows: the 8 bytes NUTILDE1, then n x nu_tilde (mesh element order). read_solution
// fills nut (if given) from that trailer and returns whether the file had one.
void write_solution(const std::string& path, const Mesh& m, const std::vector<double>& U, double g,
                    const std::vector<double>* nut = nullptr);
bool read_solution(const std::string& path, const Mesh& m, std::vector<double>& U, double g,
                   std::vector<double>* nut = nullptr);

// motion.csv (docs/design.md "Motion table"): one row per time level
struct MotionTable {
  std::vector<double> t, th, thd, d[3], v[3];
  int rows() const { return (int)t.size(); }
};
MotionTable read_motion(const std::string& path);

// Header line of a comma-separated input table (motion.csv, the LFD mode file): the trimmed
// column names, and the index of each required name (FoscError 2 "<what>: missing column 'x'").
std::vector<std::string> csv_columns(const std::string& header);
std::vector<int> csv_require(const std::vector<std::string>& cols, const std::vector<std::string>& need,
                             const std::string& what);

// surface.csv: Cp per wall element, from the last residual evaluation of S
void write_surface(const std::string& path, const Solver& s);
