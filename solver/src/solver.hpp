#pragma once
#include "fosc.hpp"
#include "viscous.hpp"

struct Frame {
  double th = 0, c = 1, s = 0, om = 0;
  double d[3] = {0, 0, 0}, vp[3] = {0, 0, 0}, vb[3] = {0, 0, 0};
};
Frame make_frame(double th, double om, const double* d, const double* v);

// inertial unit normal R(theta) n_body of a face
inline void inertial_normal(const Frame& fr, const double* nb, double* ni) {
  ni[0] = nb[0] * fr.c + nb[2] * fr.s;
  ni[1] = nb[1];
  ni[2] = -nb[0] * fr.s + nb[2] * fr.c;
}
// normal grid speed of a face, vn = (R^T v_pivot) . n_body + theta_dot S_f / A_f (Sg = S_f / A_f,
// Mesh::fSg): exact for rigid motion, so sum_f vn A = 0 over every closed cell (GCL)
inline double face_grid_speed(const Frame& fr, const double* nb, double Sg) {
  return fr.vb[0] * nb[0] + fr.vb[1] * nb[1] + fr.vb[2] * nb[2] + fr.om * Sg;
}

struct Coeffs {
  double c[6] = {0, 0, 0, 0, 0, 0};   // CA CY CN Cl Cm Cn (totals)
  double cv[6] = {0, 0, 0, 0, 0, 0};  // their viscous (wall shear) parts; 0 for model = euler
};

class Solver {
 public:
  Solver(const Mesh& m, const Config& cfg);
  // residual R(U) (outflow positive) at the given frame; fills Res, Dsum (sum lambda A), W, wall pressure
  void residual(const double* U, const Frame& fr, int order);
  // LU-SGS: solves (diag D + offdiag) dU = rhs; D per cell (scalar)
  void lusgs(const double* rhs, const double* D, double* dU);
  void sgs_sweeps(const double* rhs, const double* D, double* dU, int nsweep);  // extra sweeps after lusgs
  // per cell, the off-diagonal sum of the neighbours on the side the next pass does not relax first
  // (lusgs.cpp): after a backward pass those with j > c, after a forward pass j < c. Valid for the
  // dU array sgs_sums_of, as the last lusgs / sgs_sweeps left it, with the W, lamA of that call.
  std::vector<double> sgs_other;
  const double* sgs_sums_of = nullptr;
  // the kept sums are stale: residual() calls it (new W, lamA, normals), and so must whoever
  // changes W or lamA otherwise (the Krylov preconditioners that swap in the base state's)
  void forget_sgs_sums() { sgs_sums_of = nullptr; }
  // interior neighbours of cell c: j < c at [sw_start[c], sw_mid[c]), j > c at [sw_mid[c], sw_start[c + 1])
  std::vector<int> sw_start, sw_mid, sw_nb, sw_face;
  void prepare_wall_diag(const double* D, double fac);  // call before lusgs
  // U += dU with positivity safeguard; returns number of cells where the update was damped
  int update(double* U, const double* dU);
  // per cell dU *= min(1, c rho/|drho|, c p/|dp|) (dp linearised; after SU2's under-relaxation);
  // factor[c] (if given) the factor applied. Returns the number of cells cut. c <= 0: nothing.
  long cap_change(const double* U, double* dU, double c, double* factor = nullptr) const;
  double norm_rho(const double* R) const;  // sqrt(mean R_rho^2) / mean V (the one convergence norm)
  Coeffs forces() const;                    // from the last residual evaluation
  void set_uniform(double* U) const;

  const Mesh& m;
  Config cfg;
  double g;
  double Winf[5], Uinf[5], qinf;
  void farfield_state(const double* WL, const double* ni, double vn, double* WR) const;
  // limiter: Psi (5 per cell) is recomputed by every residual unless limiter_frozen
  bool limiter_frozen = false;
  std::vector<double> Psi, Wb;  // limiter values; first-order boundary states (5 per boundary face)
  std::vector<char> damp;    // per cell: last update was damped
  std::vector<double> Dall;  // sum lambda A over all faces incl. walls: the pseudo-time step V/dtau = Dall/CFL
  std::vector<double> W, G, Res, Dsum, flux, lamA, nI, vnf, bp;
  std::vector<double> ref2;  // limiter reference scales^2 per variable
  std::vector<double> blocksum;
  double mean_vol = 1;
  std::vector<char> wallf;      // per boundary face: wall or symmetry
  std::vector<int> wcell, wlist; // wall cells: index into Dn/Minv, list
  std::vector<double> Dn, Minv;  // normal-momentum block (6 per wall cell) and inverse of D I + fac Dn

  // viscous terms (model != euler; viscous_residual.cpp), added by residual() after the Euler part
  bool viscous = false;
  fosc::viscous::Gas gas;
  std::vector<double> Vc, Vg, Vb;   // per cell: body-frame velocity and T (4); their LS gradients (12); boundary values (4 per boundary face)
  std::vector<double> fluxv, lamv;  // per face: viscous flux F_v A (inertial, 5); viscous spectral radius x A
  std::vector<double> tauw, yplus;  // per boundary face (walls): traction of the fluid on the body per area (body axes); y+
  std::vector<double> mut;          // eddy viscosity per cell (SA; 0 for laminar)
  std::vector<double> wdist;        // wall-normal distance of a wall face's cell centre from the face plane (per boundary face)
  void viscous_residual(const Frame& fr);

  // Spalart-Allmaras, SA-neg (model = sa; sa_residual.cpp), segregated: nu_tilde per cell
  bool turbulent = false;
  double nu_inf = 0;                         // free-stream kinematic viscosity; far field nu_tilde = 3 nu_inf
  std::vector<double> nut, nut_n, nut_nm1;  // nu_tilde now, at time levels n and n-1 (dual time)
  std::vector<double> dwall;                // exact wall distance of each cell centre (body frame, once per mesh)
  std::vector<double> sa_res, sa_diag, sa_dn, sa_off;  // SA residual, implicit diagonal, update; off-diagonal per half-face
  void sa_setup();
  // the SA residual and its implicit operator from the last residual() evaluation
  void sa_residual();
  // one implicit update of nu_tilde: pt = V/dtau per cell; dt > 0: dual time with BDF (a0, a1, a2).
  // Returns the RMS of the SA right-hand side over the mean cell volume.
  double sa_update(const double* pt, double dt, double a0, double a1, double a2);
  // RMS of the SA residual of the last sa_residual() over the mean cell volume (steady: the
  // norm sa_update returns; the SA part of the steady convergence test)
  double sa_norm() const;
  // body-frame velocity of the point x (body coordinates) of the rigidly moving body
  void body_velocity(const Frame& fr, const double* x, double* v) const {
    const double rx = x[0] - cfg.moment[0], rz = x[2] - cfg.moment[2];
    v[0] = fr.vb[0] + fr.om * rz;
    v[1] = fr.vb[1];
    v[2] = fr.vb[2] - fr.om * rx;
  }
};
