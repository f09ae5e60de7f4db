// fosc-solver: cell-centred finite-volume compressible Euler / Navier-Stokes / SA-RANS solver for rigid-body forced motion.
#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

// FOSC_VERSION: the package version of pyproject.toml, passed in by CMake
#ifndef FOSC_VERSION
#error "FOSC_VERSION must be defined by the build (CMakeLists.txt reads it from pyproject.toml)"
#endif

// Error carrying the process exit code (2 bad input, 3 diverged, 4 I/O).
struct FoscError : std::runtime_error {
  int code;
  FoscError(int c, const std::string& m) : std::runtime_error(m), code(c) {}
};

enum BcType { BC_WALL = 0, BC_SYMMETRY = 1, BC_FARFIELD = 2, BC_OUTFLOW = 3 };

// The solver's configuration, one member per config key (docs/solver.md "Config keys"). No
// defaults on this side: read_config() requires every key, and fosc renders them all from
// BundledSettings (solver_adapters/bundled.py, the one source of the tunable keys' defaults).
// The unit tests build theirs explicitly (solver/tests/harness.cpp fixture_config()); the bench
// reads a rendered one.
struct Config {
  // case: mesh, boundary conditions, flow, reference values (facts of the case, not tunables)
  std::string mesh;
  std::map<std::string, std::string> bc;  // marker -> kind
  double gamma, gas_constant;
  double rho_inf, p_inf, u_inf, v_inf, w_inf;
  double ref_length, ref_area, moment[3], symmetry_factor;
  int threads;  // 0 = OpenMP default
  int unsteady;
  std::string motion_file;
  double dt;    // physical time step (unsteady)
  int n_steps;
  int restart, checkpoint_every;
  double checkpoint_seconds;  // also a checkpoint once this much wall time passed since the last (0 = off)
  std::string history_file;
  std::string initial_solution;  // empty: start from the free stream
  int model;                       // flow model: 0 euler, 1 laminar (Navier-Stokes), 2 sa (Spalart-Allmaras, SA-neg)
  // discretisation
  int order;
  int limiter;                     // limiter.hpp LimiterKind: 0 none, 1 venkatakrishnan, 2 venkatakrishnan_differentiable
  double venkat_k;
  std::string flux;                // hllc or roe
  int gradient;                    // 0 least squares, 1 green_gauss
  int ls_stencil;                  // least-squares stencil: 1 vertex neighbours, 2 face neighbours + theirs
  // steady (pseudo-time) phase
  int steady_max_iter;
  double steady_tol, cfl_min, cfl_max;
  int cfl_ramp_iters;
  double cfl_floor, cfl_growth;    // local CFL: lower bound after damping, regrowth factor
  int first_order_iters;           // order 1 for at most this many iterations (0 = off)
  double first_order_drop;         // ... or until the residual dropped by this factor
  double limiter_freeze;           // freeze the limiter once res <= limiter_freeze * res0 (0 = never)
  double steady_force_tol;         // forces settled: spread of CN, Cm over the window <= tol * max(|CA|,|CN|,|Cm|) (0 = off)
  int steady_force_window;         // ... over this many iterations
  double start_force_tol;          // steady_force_tol of a time-accurate case's start with a transient cycle (0 = off)
  int limiter_freeze_iter;         // freeze the limiter at this iteration (0 = never)
  int steady_solver;               // 0 LU-SGS throughout, 1 LU-SGS start then Newton-GMRES (steady.cpp)
  double newton_switch_drop;       // steady_solver newton: switch once res <= drop * res0 (second order)
  int steady_stall_window;         // ... or once the residual stalls: over this many second-order iterations
  double steady_stall_drop;        // ... it fell by less than this fraction (0 = no stall test)
  int steady_giveup_window;        // unsteady once the residual made no new low (by steady_stall_drop) for this many iterations (0 = off)
  int steady_newton_max_failures;  // Newton stage: give up as unsteady after this many failed linear solves (0 = never)
  int steady_newton_restarts;      // Newton stage: restart the pseudo-time on a stall at most this many times (0 = never)
  double newton_cfl_start;         // steady Newton: SER pseudo-time CFL cfl_start * res_switch / res ...
  double newton_cfl_max;           // ... at most this (gmres_cfl_max is the dual-time Newton's)
  // dual time
  int inner_max_iter;
  double inner_tol, cfl_inner;
  double inner_max_change;         // inner iterations: update cut per cell to this relative change of rho and p (0 = off)
  double inner_tol_transient;      // inner_tol of the first inner_transient_steps steps (0 = inner_tol)
  int inner_transient_steps;       // ... the steps of the transient cycles the fit drops
  double inner_force_tol;          // a step also ends once CN, Cm settled: spread <= tol * max(|CA|,|CN|,|Cm|) (0 = off)
  int inner_force_window;          // ... over this many inner iterations (with the limiter frozen)
  int limiter_freeze_inner;        // freeze after this many inner iterations of a step (0 = never)
  int extrapolate;                 // initial guess of a physical step: 1 = linear extrapolation
  // implicit update
  double entropy_floor;            // p >= entropy_floor * p_inf (rho / rho_inf)^gamma (0 = off)
  double lusgs_omega;              // LU-SGS diagonal over-relaxation (D = omega/2 sum lambda A + V/dtau)
  int lusgs_sweeps;                // symmetric Gauss-Seidel sweeps per pseudo-time iteration
  int linear_solver;               // 0 LU-SGS iterations, 1 Newton-GMRES (krylov.cpp)
  int gmres_preconditioner;        // 0 block ILU(0) of diag + J1 (implicit.hpp), 1 LU-SGS sweeps
  int ilu_single;                  // 1: ILU factors stored as float
  int jacobian_lag;                // J1 re-assembled every this many Newton steps (and at each new physical step)
  double newton_max_change;        // Newton step cut per cell to this relative change of rho and p (0 = off)
  int gmres_restart, gmres_max_iter;  // max_iter 0 = gmres_restart (one cycle)
  double gmres_tol, gmres_cfl_max;
  int gmres_jv_order;              // residual used for the finite-difference J v (1 or 2)
  int gmres_precond_sweeps;        // symmetric Gauss-Seidel sweeps of the LU-SGS preconditioner
  // linearised frequency domain (lfd.cpp), after the steady phase of a steady run
  int lfd;                         // 1: one linear solve per mode of lfd_file about the steady state
  std::string lfd_file;            // the modes' frame amplitudes (fosc.lfd.lfd_modes_table)
  int lfd_require_steady;          // 1: skip the solves unless the steady phase converged
  int lfd_write_field;             // 1: write lfd_<mode>.bin (complex state amplitude, mesh order)
  int lfd_restart, lfd_max_iter;   // GMRES(m) restart length, iterations per mode at most
  int lfd_augment;                 // of the lfd_restart directions, previous corrections (LGMRES)
  int lfd_deflate;                 // > 0: GMRES-DR, harmonic Ritz vectors kept at a restart (instead of LGMRES)
  double lfd_tol;                  // relative GMRES residual of each mode
  double lfd_cfl;                  // pseudo-time term of the LU-SGS preconditioner
  int lfd_precond_sweeps;          // symmetric LU-SGS sweeps of the preconditioner
  int lfd_limiter;                 // 0 frozen at the steady state, 1 linearised (recomputed in every evaluation)
  int lfd_preconditioner;          // 0 LU-SGS sweeps, 1 block ILU(0) of the first-order Jacobian (implicit.hpp)
};
// Reads and checks a config file; a missing, repeated or unknown key is exit 2.
Config read_config(const std::string& path);
// The range checks of read_config (exit 2 naming the key).
void check_config(const Config& c);

struct Mesh {
  int ncell = 0, nface = 0, nbface = 0;  // interior faces 0..nface-1, boundary nface..nface+nbface-1
  std::vector<double> vol, xc, eps_h;     // eps_h = (K h / L)^3 (set by solver)
  std::vector<double> hcell;
  std::vector<int> orig;                  // internal cell -> mesh element index
  // cell -> half-face CSR (interior neighbours and boundary faces, in face order)
  std::vector<int> hf_start, hf_nb, hf_face;
  std::vector<double> hf_w, hf_dx;        // Green-Gauss weight (3), face centroid - cell centroid (3)
  std::vector<int> st_start, st_nb;       // least-squares stencil: vertex neighbours (CSR, sorted)
  std::vector<float> st_w;                // its weights 1/|dx|^2, rounded to float (ls_inv uses the same)
  std::vector<double> ls_inv;             // inverse weighted LS normal matrix (xx xy xz yy yz zz) per cell
  // faces
  std::vector<int> fL, fR;
  std::vector<double> fn, fA, fSg, fdxL, fdxR, fxc;
  // boundary faces (index b = f - nface)
  std::vector<int> bmarker, belem, btype;
  std::vector<double> bxyz;               // its 4 nodes (12; a triangle's third node repeated), body frame
  std::vector<std::string> marker_names;
  std::vector<int> marker_nelem;
  // LU-SGS blocks: cells [block_start[k], block_start[k+1]); colour c = blocks [colour_start[c], colour_start[c+1])
  std::vector<int> block_start, colour_start;
  double total_volume = 0;
};

// Least-squares weight 1/|dx|^2 of a stencil point at offset dx (0 for a coincident point, which
// carries no gradient information)
inline double ls_weight(const double* dx) {
  double r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
  return r2 > 0 ? 1.0 / r2 : 0.0;
}

// Reads the SU2 mesh and builds everything geometric. pivot: for the rigid-rotation grid flux.
Mesh build_mesh(const std::string& path, const double pivot[3], const double* flow_dir = nullptr, int stencil_kind = 1);
void set_marker_bcs(Mesh& m, const Config& cfg);
void set_gradient_weights(Mesh& m, int method);  // 0 least squares, 1 Green-Gauss
// Reconstruction amplification of the gradient weights (docs/solver.md): per cell the max over
// its faces of sum_j |w_j . dx_f|; its max and mean over the cells.
struct Amplification {
  double max = 0, mean = 0;
};
Amplification reconstruction_amplification(const Mesh& m, int method);


int run_solver(const Config& cfg);
int run_bench(const std::string& input, int n, int threads);
