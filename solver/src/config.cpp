#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <vector>

#include "fosc.hpp"

static std::string trim(const std::string& s) {
  size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

static double to_double(const std::string& key, const std::string& v) {
  const char* s = v.c_str();
  char* end = nullptr;
  errno = 0;
  double x = std::strtod(s, &end);
  if (end == s || *end != '\0' || errno == ERANGE || !std::isfinite(x))
    throw FoscError(2, "config key '" + key + "': not a finite number: '" + v + "'");
  return x;
}

static int to_int(const std::string& key, const std::string& v) {
  const char* s = v.c_str();
  char* end = nullptr;
  errno = 0;
  long x = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || errno == ERANGE || x < -2147483647L || x > 2147483647L)
    throw FoscError(2, "config key '" + key + "': not an integer: '" + v + "'");
  return (int)x;
}

namespace {

using Setter = std::function<void(Config&, const std::string& key, const std::string& val)>;

template <class T>
Setter real(T Config::*f) {
  return [f](Config& c, const std::string& k, const std::string& v) { c.*f = to_double(k, v); };
}
Setter real_at(int d) {  // moment_x, moment_y, moment_z
  return [d](Config& c, const std::string& k, const std::string& v) { c.moment[d] = to_double(k, v); };
}
Setter integer(int Config::*f) {
  return [f](Config& c, const std::string& k, const std::string& v) { c.*f = to_int(k, v); };
}
Setter text(std::string Config::*f) {
  return [f](Config& c, const std::string&, const std::string& v) { c.*f = v; };
}
// one of the named values: stores its number (limiter: limiter.hpp LimiterKind)
template <class T>
Setter choice(T Config::*f, std::vector<std::pair<std::string, int>> names) {
  return [f, names](Config& c, const std::string& k, const std::string& v) {
    std::string all;
    for (auto& nv : names) {
      if (nv.first == v) {
        c.*f = (T)nv.second;
        return;
      }
      all += (all.empty() ? "" : " or ") + nv.first;
    }
    throw FoscError(2, "config key '" + k + "': '" + v + "' (" + all + ")");
  };
}
Setter flux_kind() {
  return [](Config& c, const std::string& k, const std::string& v) {
    if (v != "hllc" && v != "roe") throw FoscError(2, "config key '" + k + "': '" + v + "' (hllc or roe)");
    c.flux = v;
  };
}

// Every config key (bc.<marker> apart); each one is required.
const std::vector<std::pair<std::string, Setter>>& keys() {
  static const std::vector<std::pair<std::string, Setter>> table = {
      {"mesh", text(&Config::mesh)},
      {"gamma", real(&Config::gamma)},
      {"gas_constant", real(&Config::gas_constant)},
      {"rho_inf", real(&Config::rho_inf)},
      {"p_inf", real(&Config::p_inf)},
      {"u_inf", real(&Config::u_inf)},
      {"v_inf", real(&Config::v_inf)},
      {"w_inf", real(&Config::w_inf)},
      {"ref_length", real(&Config::ref_length)},
      {"ref_area", real(&Config::ref_area)},
      {"moment_x", real_at(0)},
      {"moment_y", real_at(1)},
      {"moment_z", real_at(2)},
      {"symmetry_factor", real(&Config::symmetry_factor)},
      {"threads", integer(&Config::threads)},
      {"unsteady", integer(&Config::unsteady)},
      {"motion_file", text(&Config::motion_file)},
      {"dt", real(&Config::dt)},
      {"n_steps", integer(&Config::n_steps)},
      {"restart", integer(&Config::restart)},
      {"checkpoint_every", integer(&Config::checkpoint_every)},
      {"checkpoint_seconds", real(&Config::checkpoint_seconds)},
      {"history_file", text(&Config::history_file)},
      {"initial_solution", text(&Config::initial_solution)},
      {"model", choice(&Config::model, {{"euler", 0}, {"laminar", 1}, {"sa", 2}})},
      {"order", integer(&Config::order)},
      {"limiter", choice(&Config::limiter, {{"venkatakrishnan", 1}, {"venkatakrishnan_differentiable", 2}, {"none", 0}})},
      {"venkat_k", real(&Config::venkat_k)},
      {"flux", flux_kind()},
      {"gradient", choice(&Config::gradient, {{"least_squares", 0}, {"green_gauss", 1}})},
      {"ls_stencil", choice(&Config::ls_stencil, {{"vertex", 1}, {"face2", 2}})},
      {"steady_max_iter", integer(&Config::steady_max_iter)},
      {"steady_tol", real(&Config::steady_tol)},
      {"cfl_min", real(&Config::cfl_min)},
      {"cfl_max", real(&Config::cfl_max)},
      {"cfl_ramp_iters", integer(&Config::cfl_ramp_iters)},
      {"cfl_floor", real(&Config::cfl_floor)},
      {"cfl_growth", real(&Config::cfl_growth)},
      {"first_order_iters", integer(&Config::first_order_iters)},
      {"first_order_drop", real(&Config::first_order_drop)},
      {"limiter_freeze", real(&Config::limiter_freeze)},
      {"limiter_freeze_iter", integer(&Config::limiter_freeze_iter)},
      {"steady_solver", choice(&Config::steady_solver, {{"lusgs", 0}, {"newton", 1}})},
      {"newton_switch_drop", real(&Config::newton_switch_drop)},
      {"steady_stall_window", integer(&Config::steady_stall_window)},
      {"steady_stall_drop", real(&Config::steady_stall_drop)},
      {"steady_giveup_window", integer(&Config::steady_giveup_window)},
      {"steady_newton_restarts", integer(&Config::steady_newton_restarts)},
      {"steady_newton_max_failures", integer(&Config::steady_newton_max_failures)},
      {"newton_cfl_start", real(&Config::newton_cfl_start)},
      {"newton_cfl_max", real(&Config::newton_cfl_max)},
      {"inner_max_iter", integer(&Config::inner_max_iter)},
      {"inner_tol", real(&Config::inner_tol)},
      {"inner_tol_transient", real(&Config::inner_tol_transient)},
      {"start_force_tol", real(&Config::start_force_tol)},
      {"inner_transient_steps", integer(&Config::inner_transient_steps)},
      {"inner_force_tol", real(&Config::inner_force_tol)},
      {"inner_force_window", integer(&Config::inner_force_window)},
      {"cfl_inner", real(&Config::cfl_inner)},
      {"inner_max_change", real(&Config::inner_max_change)},
      {"limiter_freeze_inner", integer(&Config::limiter_freeze_inner)},
      {"extrapolate", integer(&Config::extrapolate)},
      {"entropy_floor", real(&Config::entropy_floor)},
      {"lusgs_omega", real(&Config::lusgs_omega)},
      {"lusgs_sweeps", integer(&Config::lusgs_sweeps)},
      {"linear_solver", choice(&Config::linear_solver, {{"lusgs", 0}, {"gmres", 1}})},
      {"gmres_preconditioner", choice(&Config::gmres_preconditioner, {{"ilu", 0}, {"lusgs", 1}})},
      {"ilu_precision", choice(&Config::ilu_single, {{"single", 1}, {"double", 0}})},
      {"jacobian_lag", integer(&Config::jacobian_lag)},
      {"newton_max_change", real(&Config::newton_max_change)},
      {"steady_force_tol", real(&Config::steady_force_tol)},
      {"steady_force_window", integer(&Config::steady_force_window)},
      {"gmres_restart", integer(&Config::gmres_restart)},
      {"gmres_max_iter", integer(&Config::gmres_max_iter)},
      {"gmres_tol", real(&Config::gmres_tol)},
      {"gmres_cfl_max", real(&Config::gmres_cfl_max)},
      {"gmres_jv_order", integer(&Config::gmres_jv_order)},
      {"gmres_precond_sweeps", integer(&Config::gmres_precond_sweeps)},
      {"lfd", integer(&Config::lfd)},
      {"lfd_file", text(&Config::lfd_file)},
      {"lfd_require_steady", integer(&Config::lfd_require_steady)},
      {"lfd_write_field", integer(&Config::lfd_write_field)},
      {"lfd_restart", integer(&Config::lfd_restart)},
      {"lfd_max_iter", integer(&Config::lfd_max_iter)},
      {"lfd_augment", integer(&Config::lfd_augment)},
      {"lfd_deflate", integer(&Config::lfd_deflate)},
      {"lfd_tol", real(&Config::lfd_tol)},
      {"lfd_cfl", real(&Config::lfd_cfl)},
      {"lfd_precond_sweeps", integer(&Config::lfd_precond_sweeps)},
      {"lfd_limiter", choice(&Config::lfd_limiter, {{"frozen", 0}, {"linearised", 1}})},
      {"lfd_preconditioner", choice(&Config::lfd_preconditioner, {{"lusgs", 0}, {"ilu", 1}})},
  };
  return table;
}

}  // namespace

Config read_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FoscError(4, "cannot open config file '" + path + "'");
  Config c{};
  std::set<std::string> given;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    size_t hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    line = trim(line);
    if (line.empty()) continue;
    size_t eq = line.find('=');
    if (eq == std::string::npos)
      throw FoscError(2, "config line " + std::to_string(lineno) + ": expected 'key = value': '" + line + "'");
    std::string key = trim(line.substr(0, eq)), val = trim(line.substr(eq + 1));
    if (key.empty()) throw FoscError(2, "config line " + std::to_string(lineno) + ": empty key");
    if (given.count(key)) throw FoscError(2, "config key '" + key + "' given twice");
    given.insert(key);
    if (key.rfind("bc.", 0) == 0) {
      std::string marker = key.substr(3);
      if (marker.empty()) throw FoscError(2, "config key '" + key + "': empty marker name");
      if (val != "wall" && val != "symmetry" && val != "farfield" && val != "outflow")
        throw FoscError(2, "config key '" + key + "': unknown boundary kind '" + val +
                               "' (wall, symmetry, farfield, outflow)");
      c.bc[marker] = val;
      continue;
    }
    bool known = false;
    for (auto& kv : keys())
      if (kv.first == key) {
        kv.second(c, key, val);
        known = true;
        break;
      }
    if (!known) throw FoscError(2, "unknown config key '" + key + "' (line " + std::to_string(lineno) + ")");
  }
  std::string missing;
  int nmissing = 0;
  for (auto& kv : keys())
    if (!given.count(kv.first)) missing += std::string(nmissing++ ? ", '" : "'") + kv.first + "'";
  if (nmissing)
    throw FoscError(2, "config '" + path + "': missing key" + (nmissing > 1 ? "s " : " ") + missing +
                           " (every key is required; fosc writes them all, see docs/solver.md \"Config keys\")");
  check_config(c);
  return c;
}

void check_config(const Config& c) {
  if (c.mesh.empty()) throw FoscError(2, "config key 'mesh' is empty");
  if (!(c.rho_inf > 0)) throw FoscError(2, "config key 'rho_inf' must be > 0");
  if (!(c.p_inf > 0)) throw FoscError(2, "config key 'p_inf' must be > 0");
  if (!(c.gamma > 1)) throw FoscError(2, "config key 'gamma' must be > 1");
  if (!(c.gas_constant > 0)) throw FoscError(2, "config key 'gas_constant' must be > 0");
  if (!(c.ref_length > 0)) throw FoscError(2, "config key 'ref_length' must be > 0");
  if (!(c.ref_area > 0)) throw FoscError(2, "config key 'ref_area' must be > 0");
  if (c.order != 1 && c.order != 2) throw FoscError(2, "config key 'order' must be 1 or 2");
  if (!(c.venkat_k > 0)) throw FoscError(2, "config key 'venkat_k' must be > 0");
  if (c.threads < 0) throw FoscError(2, "config key 'threads' must be >= 0");
  if (c.steady_max_iter < 0) throw FoscError(2, "config key 'steady_max_iter' must be >= 0");
  if (!(c.steady_tol > 0)) throw FoscError(2, "config key 'steady_tol' must be > 0");
  if (!(c.cfl_min > 0)) throw FoscError(2, "config key 'cfl_min' must be > 0");
  if (!(c.cfl_max >= c.cfl_min)) throw FoscError(2, "config key 'cfl_max' must be >= cfl_min");
  if (c.cfl_ramp_iters < 0) throw FoscError(2, "config key 'cfl_ramp_iters' must be >= 0");
  if (c.unsteady != 0 && c.unsteady != 1) throw FoscError(2, "config key 'unsteady' must be 0 or 1");
  if (c.unsteady) {
    if (c.n_steps < 1) throw FoscError(2, "config key 'n_steps' must be >= 1 for unsteady = 1");
    if (!(c.dt > 0)) throw FoscError(2, "config key 'dt' must be > 0 for unsteady = 1");
    if (c.motion_file.empty()) throw FoscError(2, "config key 'motion_file' is empty");
  }
  if (c.inner_max_iter < 1) throw FoscError(2, "config key 'inner_max_iter' must be >= 1");
  if (!(c.inner_tol > 0 && c.inner_tol < 1)) throw FoscError(2, "config key 'inner_tol' must be in (0, 1)");
  if (!(c.inner_tol_transient >= 0 && c.inner_tol_transient < 1))
    throw FoscError(2, "config key 'inner_tol_transient' must be in [0, 1) (0 = inner_tol)");
  if (!(c.start_force_tol >= 0)) throw FoscError(2, "config key 'start_force_tol' must be >= 0 (0 = steady_force_tol)");
  if (c.inner_transient_steps < 0) throw FoscError(2, "config key 'inner_transient_steps' must be >= 0");
  if (!(c.inner_force_tol >= 0 && c.inner_force_tol < 1))
    throw FoscError(2, "config key 'inner_force_tol' must be in [0, 1) (0 = residual criterion only)");
  if (c.inner_force_window < 1) throw FoscError(2, "config key 'inner_force_window' must be >= 1");
  if (!(c.cfl_inner > 0)) throw FoscError(2, "config key 'cfl_inner' must be > 0");
  if (!(c.inner_max_change >= 0)) throw FoscError(2, "config key 'inner_max_change' must be >= 0");
  if (c.restart != 0 && c.restart != 1) throw FoscError(2, "config key 'restart' must be 0 or 1");
  if (c.checkpoint_every < 1) throw FoscError(2, "config key 'checkpoint_every' must be >= 1");
  if (!(c.checkpoint_seconds >= 0)) throw FoscError(2, "config key 'checkpoint_seconds' must be >= 0");
  if (!(c.symmetry_factor > 0)) throw FoscError(2, "config key 'symmetry_factor' must be > 0");
  if (!(c.limiter_freeze >= 0 && c.limiter_freeze < 1)) throw FoscError(2, "config key 'limiter_freeze' must be in [0, 1)");
  if (!(c.entropy_floor >= 0 && c.entropy_floor < 1)) throw FoscError(2, "config key 'entropy_floor' must be in [0, 1)");
  if (c.lusgs_sweeps < 1) throw FoscError(2, "config key 'lusgs_sweeps' must be >= 1");
  if (!(c.cfl_floor > 0)) throw FoscError(2, "config key 'cfl_floor' must be > 0");
  if (!(c.cfl_growth >= 1)) throw FoscError(2, "config key 'cfl_growth' must be >= 1");
  if (!(c.newton_switch_drop >= 0 && c.newton_switch_drop < 1))
    throw FoscError(2, "config key 'newton_switch_drop' must be in [0, 1) (0 = switch on a stall only)");
  if (c.steady_stall_window < 2) throw FoscError(2, "config key 'steady_stall_window' must be >= 2");
  if (!(c.steady_stall_drop >= 0 && c.steady_stall_drop < 1))
    throw FoscError(2, "config key 'steady_stall_drop' must be in [0, 1) (0 = no stall test)");
  if (c.steady_giveup_window != 0 && c.steady_giveup_window <= c.steady_stall_window)
    throw FoscError(2, "config key 'steady_giveup_window' must be 0 (off) or > steady_stall_window (the stall test acts first)");
  if (c.steady_newton_max_failures < 0)
    throw FoscError(2, "config key 'steady_newton_max_failures' must be >= 0 (0 = never give up on failed solves)");
  if (c.steady_newton_restarts < 0) throw FoscError(2, "config key 'steady_newton_restarts' must be >= 0 (0 = never)");
  if (!(c.newton_cfl_start > 0)) throw FoscError(2, "config key 'newton_cfl_start' must be > 0");
  if (!(c.newton_cfl_max >= c.newton_cfl_start)) throw FoscError(2, "config key 'newton_cfl_max' must be >= newton_cfl_start");
  if (c.limiter_freeze_iter < 0) throw FoscError(2, "config key 'limiter_freeze_iter' must be >= 0");
  if (c.limiter_freeze_inner < -1) throw FoscError(2, "config key 'limiter_freeze_inner' must be >= -1 (-1: keep the steady-phase limiter)");
  if (!(c.lusgs_omega > 0)) throw FoscError(2, "config key 'lusgs_omega' must be > 0");
  if (c.gmres_restart < 1 || c.gmres_restart > 200) throw FoscError(2, "config key 'gmres_restart' must be in [1, 200]");
  if (c.gmres_max_iter < 0) throw FoscError(2, "config key 'gmres_max_iter' must be >= 0");
  if (!(c.gmres_tol > 0 && c.gmres_tol < 1)) throw FoscError(2, "config key 'gmres_tol' must be in (0, 1)");
  if (!(c.gmres_cfl_max > 0)) throw FoscError(2, "config key 'gmres_cfl_max' must be > 0");
  if (c.gmres_precond_sweeps < 1) throw FoscError(2, "config key 'gmres_precond_sweeps' must be >= 1");
  if (c.gmres_jv_order != 1 && c.gmres_jv_order != 2) throw FoscError(2, "config key 'gmres_jv_order' must be 1 or 2");
  if (c.lfd != 0 && c.lfd != 1) throw FoscError(2, "config key 'lfd' must be 0 or 1");
  if (c.lfd && c.unsteady) throw FoscError(2, "config key 'lfd': the linearised frequency domain needs unsteady = 0");
  if (c.lfd && c.lfd_file.empty()) throw FoscError(2, "config key 'lfd_file' is empty");
  if (c.lfd_restart < 1 || c.lfd_restart > 500) throw FoscError(2, "config key 'lfd_restart' must be in [1, 500]");
  if (c.lfd_max_iter < 1) throw FoscError(2, "config key 'lfd_max_iter' must be >= 1");
  if (c.lfd_augment < 0 || c.lfd_augment >= c.lfd_restart)
    throw FoscError(2, "config key 'lfd_augment' must be in [0, lfd_restart)");
  if (c.lfd_deflate < 0 || (c.lfd_deflate > 0 && c.lfd_deflate > c.lfd_restart - 2))
    throw FoscError(2, "config key 'lfd_deflate' must be 0 or in [1, lfd_restart - 2]");
  if (!(c.lfd_tol > 0 && c.lfd_tol < 1)) throw FoscError(2, "config key 'lfd_tol' must be in (0, 1)");
  if (!(c.lfd_cfl > 0)) throw FoscError(2, "config key 'lfd_cfl' must be > 0");
  if (c.lfd_precond_sweeps < 1) throw FoscError(2, "config key 'lfd_precond_sweeps' must be >= 1");
  if (c.lfd_require_steady != 0 && c.lfd_require_steady != 1) throw FoscError(2, "config key 'lfd_require_steady' must be 0 or 1");
  if (c.lfd_write_field != 0 && c.lfd_write_field != 1) throw FoscError(2, "config key 'lfd_write_field' must be 0 or 1");
  if (c.jacobian_lag < 1) throw FoscError(2, "config key 'jacobian_lag' must be >= 1");
  if (!(c.newton_max_change >= 0)) throw FoscError(2, "config key 'newton_max_change' must be >= 0");
  if (!(c.steady_force_tol >= 0)) throw FoscError(2, "config key 'steady_force_tol' must be >= 0");
  if (c.steady_force_window < 1) throw FoscError(2, "config key 'steady_force_window' must be >= 1");
  if (c.history_file.empty()) throw FoscError(2, "config key 'history_file' is empty");
}
