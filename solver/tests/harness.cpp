// The test runner and the tiny meshes of the unit tests.
#include "harness.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>

namespace unit {

std::string temp_dir() {
  char tmpl[] = "/tmp/fosc-unit-XXXXXX";
  const char* d = mkdtemp(tmpl);
  if (!d) throw Failure{"cannot create a temporary directory"};
  return d;
}

std::string write_box_su2(const std::string& dir, int nx, int ny, int nz, double jitter, unsigned seed) {
  const double L[3] = {1.0, 0.8, 0.6};
  const int n[3] = {nx, ny, nz};
  auto id = [&](int i, int j, int k) { return (k * (ny + 1) + j) * (nx + 1) + i; };
  std::vector<std::array<double, 3>> x((nx + 1) * (ny + 1) * (nz + 1));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        int ijk[3] = {i, j, k};
        auto& p = x[id(i, j, k)];
        for (int d = 0; d < 3; ++d) {
          double h = L[d] / n[d];
          p[d] = ijk[d] * h;
          if (ijk[d] > 0 && ijk[d] < n[d]) p[d] += jitter * h * u(rng);
        }
      }
  // Kuhn split: the 6 monotone paths 000 -> 111 of each box; conforming between boxes
  const int perm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  std::vector<std::array<int, 4>> tets;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        for (auto& p : perm) {
          int c[3] = {0, 0, 0};
          std::array<int, 4> t;
          t[0] = id(i, j, k);
          for (int s = 0; s < 3; ++s) {
            c[p[s]] = 1;
            t[s + 1] = id(i + c[0], j + c[1], k + c[2]);
          }
          // positive orientation
          const auto &a = x[t[0]], &b = x[t[1]], &cc = x[t[2]], &d = x[t[3]];
          double e1[3], e2[3], e3[3];
          for (int q = 0; q < 3; ++q) { e1[q] = b[q] - a[q]; e2[q] = cc[q] - a[q]; e3[q] = d[q] - a[q]; }
          double det = e1[0] * (e2[1] * e3[2] - e2[2] * e3[1]) - e1[1] * (e2[0] * e3[2] - e2[2] * e3[0]) +
                       e1[2] * (e2[0] * e3[1] - e2[1] * e3[0]);
          if (det < 0) std::swap(t[2], t[3]);
          tets.push_back(t);
        }
  // boundary triangles: the tet faces seen once, assigned to the side their nodes lie on
  std::map<std::array<int, 3>, std::pair<int, std::array<int, 3>>> faces;
  const int tf[4][3] = {{0, 1, 2}, {0, 1, 3}, {1, 2, 3}, {0, 2, 3}};
  for (auto& t : tets)
    for (auto& f : tf) {
      std::array<int, 3> tri = {t[f[0]], t[f[1]], t[f[2]]}, key = tri;
      std::sort(key.begin(), key.end());
      auto it = faces.find(key);
      if (it == faces.end()) faces[key] = {1, tri};
      else it->second.first++;
    }
  const char* names[6] = {"xmin", "xmax", "ymin", "ymax", "zmin", "zmax"};
  std::vector<std::vector<std::array<int, 3>>> marker(6);
  auto ijk_of = [&](int node, int d) {
    int i = node % (nx + 1), j = (node / (nx + 1)) % (ny + 1), k = node / ((nx + 1) * (ny + 1));
    return d == 0 ? i : d == 1 ? j : k;
  };
  for (auto& kv : faces) {
    if (kv.second.first != 1) continue;
    const auto& tri = kv.second.second;
    int side = -1;
    for (int d = 0; d < 3 && side < 0; ++d)
      for (int end = 0; end < 2; ++end) {
        int want = end ? n[d] : 0;
        if (ijk_of(tri[0], d) == want && ijk_of(tri[1], d) == want && ijk_of(tri[2], d) == want) side = 2 * d + end;
      }
    if (side < 0) throw Failure{"box mesh: a boundary face on no side"};
    marker[side].push_back(tri);
  }
  std::string path = dir + "/box.su2";
  std::ofstream out(path);
  out.precision(17);
  out << "NDIME= 3\nNELEM= " << tets.size() << "\n";
  for (auto& t : tets) out << "10 " << t[0] << " " << t[1] << " " << t[2] << " " << t[3] << "\n";
  out << "NPOIN= " << x.size() << "\n";
  for (auto& p : x) out << p[0] << " " << p[1] << " " << p[2] << "\n";
  out << "NMARK= 6\n";
  for (int m = 0; m < 6; ++m) {
    out << "MARKER_TAG= " << names[m] << "\nMARKER_ELEMS= " << marker[m].size() << "\n";
    for (auto& t : marker[m]) out << "5 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }
  if (!out) throw Failure{"cannot write " + path};
  return path;
}

Config fixture_config(const std::string& mesh) {
  // The values fosc-solver had as built-in defaults before every key became required (the unit
  // tests' tolerances were set with them); free stream M 2 (rho 1.2, p 1e5). A test fixture, not
  // the solver's defaults: those are BundledSettings' (solver_adapters/bundled.py).
  Config c{};
  c.mesh = mesh;
  c.gamma = 1.4;
  c.gas_constant = 287.05;
  c.rho_inf = 1.2;
  c.p_inf = 1e5;
  c.u_inf = 2.0 * std::sqrt(1.4 * 1e5 / 1.2);
  c.v_inf = 0;
  c.w_inf = 0;
  c.ref_length = 1;
  c.ref_area = 1;
  c.moment[0] = c.moment[1] = c.moment[2] = 0;
  c.symmetry_factor = 1;
  c.threads = 0;
  c.unsteady = 0;
  c.motion_file = "motion.csv";
  c.dt = 0;
  c.n_steps = 0;
  c.restart = 0;
  c.checkpoint_every = 50;
  c.history_file = "history.csv";
  c.initial_solution = "";
  c.model = 0;
  c.order = 2;
  c.limiter = 1;  // venkatakrishnan
  c.venkat_k = 5;
  c.flux = "hllc";
  c.gradient = 0;
  c.ls_stencil = 1;
  c.steady_max_iter = 500;
  c.steady_tol = 1e-6;
  c.cfl_min = 5;
  c.cfl_max = 100;
  c.cfl_ramp_iters = 100;
  c.cfl_floor = 0.5;
  c.cfl_growth = 1.1;
  c.first_order_iters = 150;
  c.first_order_drop = 1e-2;
  c.limiter_freeze = 1e-2;
  c.limiter_freeze_iter = 0;
  c.steady_solver = 0;
  c.newton_switch_drop = 1e-2;
  c.steady_stall_window = 50;
  c.steady_stall_drop = 0.1;
  c.steady_giveup_window = 0;
  c.steady_newton_restarts = 0;
  c.inner_tol_transient = 0;
  c.start_force_tol = 0;
  c.inner_transient_steps = 0;
  c.inner_force_tol = 0;
  c.inner_force_window = 3;
  c.newton_cfl_start = 100.0;
  c.newton_cfl_max = 1000.0;
  c.steady_force_tol = 1e-5;
  c.steady_force_window = 20;
  c.inner_max_iter = 20;
  c.inner_tol = 1e-3;
  c.cfl_inner = 100;
  c.limiter_freeze_inner = 5;
  c.extrapolate = 0;
  c.entropy_floor = 0.5;
  c.lusgs_omega = 1.0;
  c.lusgs_sweeps = 4;
  c.linear_solver = 0;
  c.gmres_restart = 20;
  c.gmres_max_iter = 0;
  c.gmres_tol = 0.05;
  c.gmres_cfl_max = 1e4;
  c.gmres_jv_order = 2;
  c.gmres_precond_sweeps = 4;
  c.lfd = 0;
  c.lfd_file = "lfd_modes.csv";
  c.lfd_require_steady = 0;
  c.lfd_write_field = 0;
  c.lfd_restart = 60;
  c.lfd_max_iter = 600;
  c.lfd_augment = 5;
  c.lfd_tol = 1e-5;
  c.lfd_cfl = 1e6;
  c.lfd_precond_sweeps = 4;
  c.lfd_limiter = 1;
  c.lfd_preconditioner = 0;
  c.gmres_preconditioner = 0;
  c.ilu_single = 1;
  c.jacobian_lag = 1;
  c.newton_max_change = 0.2;
  check_config(c);
  return c;
}

Case box_case(int n, double jitter, int stencil, int gradient) {
  Case c;
  std::string path = write_box_su2(temp_dir(), n, n, n, jitter, 12345u);
  c.cfg = fixture_config(path);
  c.cfg.ls_stencil = stencil;
  c.cfg.gradient = gradient;
  const double fdir[3] = {c.cfg.u_inf, c.cfg.v_inf, c.cfg.w_inf};
  c.mesh = build_mesh(path, c.cfg.moment, fdir, stencil);
  for (auto& name : c.mesh.marker_names) c.cfg.bc[name] = "farfield";
  set_marker_bcs(c.mesh, c.cfg);
  set_gradient_weights(c.mesh, gradient);
  std::remove(path.c_str());
  return c;
}

}  // namespace unit

int main(int argc, char** argv) {
  int failed = 0, ran = 0;
  auto t0 = std::chrono::steady_clock::now();
  for (auto& t : unit::Registry::get().tests) {
    bool pick = argc < 2;
    for (int a = 1; a < argc; ++a) pick |= t.first.find(argv[a]) != std::string::npos;
    if (!pick) continue;
    ++ran;
    try {
      t.second();
      std::printf("ok      %s\n", t.first.c_str());
    } catch (const unit::Failure& f) {
      ++failed;
      std::printf("FAILED  %s\n        %s\n", t.first.c_str(), f.what.c_str());
    } catch (const std::exception& e) {
      ++failed;
      std::printf("FAILED  %s\n        exception: %s\n", t.first.c_str(), e.what());
    }
    std::fflush(stdout);
  }
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%d of %d unit tests passed (%.2f s)\n", ran - failed, ran, s);
  return failed ? 1 : (ran ? 0 : 1);
}
