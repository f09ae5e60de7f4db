// Case-directory files: history, checkpoint, solution, surface, motion table.
#include "io.hpp"

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "solver.hpp"

namespace {
const char* HEADER = "step,time,inner_iters,res_initial,res_final,CA,CY,CN,Cl,Cm,Cn\n";
const char* HEADER_VISCOUS =
    "step,time,inner_iters,res_initial,res_final,CA,CY,CN,Cl,Cm,Cn,CA_visc,CY_visc,CN_visc,Cl_visc,Cm_visc,Cn_visc\n";
}  // namespace

std::string steady_history_name(const std::string& h) {
  if (h.size() > 4 && h.substr(h.size() - 4) == ".csv") return h.substr(0, h.size() - 4) + "_steady.csv";
  return h + "_steady";
}

void History::open(const std::string& p, bool append_after_truncate, long keep_step) {
  path = p;
  if (append_after_truncate) {
    // keep the header and the rows with step <= keep_step
    std::ifstream in(p);
    std::vector<std::string> keep;
    std::string line;
    bool first = true;
    while (std::getline(in, line)) {
      if (first) { first = false; continue; }
      if (line.empty()) continue;
      long s = std::atol(line.c_str());
      if (s <= keep_step) keep.push_back(line);
    }
    f = std::fopen(p.c_str(), "w");
    if (!f) throw FoscError(4, "cannot write history file '" + p + "'");
    std::fputs(viscous ? HEADER_VISCOUS : HEADER, f);
    for (auto& l : keep) std::fprintf(f, "%s\n", l.c_str());
  } else {
    f = std::fopen(p.c_str(), "w");
    if (!f) throw FoscError(4, "cannot write history file '" + p + "'");
    std::fputs(viscous ? HEADER_VISCOUS : HEADER, f);
  }
  std::fflush(f);
}

void History::row(long step, double t, int inner, double r0, double r1, const Coeffs& c) {
  int rc = std::fprintf(f, "%ld,%.17g,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", step, t, inner, r0, r1,
                        c.c[0], c.c[1], c.c[2], c.c[3], c.c[4], c.c[5]);
  if (rc >= 0 && viscous) {
    rc = std::fprintf(f, ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", c.cv[0], c.cv[1], c.cv[2], c.cv[3], c.cv[4], c.cv[5]);
    if (rc >= 0) rc = std::fputs("\n", f);
  } else if (rc >= 0) {
    rc = std::fputs("\n", f);
  }
  if (rc < 0 || std::fflush(f) != 0) throw FoscError(4, "cannot write history file '" + path + "'");
}

void History::close() {
  if (f) std::fclose(f);
  f = nullptr;
}

Checkpoint steady_checkpoint(const Solver& S, int it, double res0, const std::vector<double>& U,
                             const std::vector<double>* cflc, bool second_started, double sa_res0,
                             const SteadyStage* stage) {
  Checkpoint ck;
  ck.phase = 0;
  ck.step = it;
  ck.res0 = res0;
  ck.Un = U;
  if (S.limiter_frozen) {
    ck.frozen = 1;
    ck.Psi = S.Psi;
  }
  if (cflc) ck.cflc = *cflc;
  ck.second = second_started ? 1 : 0;
  if (S.turbulent) {
    ck.nut = S.nut;
    ck.sa_res0 = sa_res0;
  }
  if (stage) {
    ck.has_stage = 2;
    ck.newton = stage->newton ? 1 : 0;
    ck.second_iter = stage->second_iter;
    ck.res_switch = stage->res_switch;
    ck.newton_failed = stage->newton_failed;
  }
  return ck;
}

Checkpoint unsteady_checkpoint(int step, double res_ref, const std::vector<double>& Un, const std::vector<double>& Unm1) {
  Checkpoint ck;
  ck.phase = 1;
  ck.step = step;
  ck.has_prev = 1;
  ck.res_ref = res_ref;
  ck.Un = Un;
  ck.Unm1 = Unm1;
  return ck;
}

namespace {
const char MAGIC[8] = {'F', 'O', 'S', 'C', 'C', 'K', 'P', '1'};

}  // namespace

void write_checkpoint(const std::string& path, int64_t ncell, const Checkpoint& ck) {
  std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw FoscError(4, "cannot write checkpoint '" + tmp + "'");
  bool ok = std::fwrite(MAGIC, 1, 8, f) == 8;
  ok = ok && std::fwrite(&ncell, 8, 1, f) == 1;
  ok = ok && std::fwrite(&ck.phase, 4, 1, f) == 1 && std::fwrite(&ck.step, 4, 1, f) == 1 &&
       std::fwrite(&ck.has_prev, 4, 1, f) == 1;
  ok = ok && std::fwrite(&ck.res_ref, 8, 1, f) == 1 && std::fwrite(&ck.res0, 8, 1, f) == 1;
  ok = ok && std::fwrite(ck.Un.data(), 8, 5 * ncell, f) == (size_t)(5 * ncell);
  if (ck.has_prev) ok = ok && std::fwrite(ck.Unm1.data(), 8, 5 * ncell, f) == (size_t)(5 * ncell);
  ok = ok && std::fwrite(&ck.frozen, 4, 1, f) == 1;
  if (ck.frozen) ok = ok && std::fwrite(ck.Psi.data(), 8, 5 * ncell, f) == (size_t)(5 * ncell);
  int32_t hc = ck.cflc.size() == (size_t)ncell ? 1 : 0;
  ok = ok && std::fwrite(&hc, 4, 1, f) == 1;
  if (hc) ok = ok && std::fwrite(ck.cflc.data(), 8, ncell, f) == (size_t)ncell;
  ok = ok && std::fwrite(&ck.second, 4, 1, f) == 1;
  int32_t hn = ck.nut.size() == (size_t)ncell ? 1 : 0;  // model = sa: nu_tilde (and its level n-1)
  if (hn) {
    ok = ok && std::fwrite(&hn, 4, 1, f) == 1 && std::fwrite(ck.nut.data(), 8, ncell, f) == (size_t)ncell;
    if (ck.has_prev) ok = ok && std::fwrite(ck.nutm1.data(), 8, ncell, f) == (size_t)ncell;
    ok = ok && std::fwrite(&ck.sa_res0, 8, 1, f) == 1;  // absent in older checkpoints
  } else if (ck.has_stage) {
    ok = ok && std::fwrite(&hn, 4, 1, f) == 1;  // explicit "no nu_tilde" so that the stage can follow
  }
  if (ck.has_stage)
    ok = ok && std::fwrite(&ck.has_stage, 4, 1, f) == 1 && std::fwrite(&ck.newton, 4, 1, f) == 1 &&
         std::fwrite(&ck.second_iter, 4, 1, f) == 1 && std::fwrite(&ck.res_switch, 8, 1, f) == 1 &&
         (ck.has_stage < 2 || std::fwrite(&ck.newton_failed, 4, 1, f) == 1);
  ok = (std::fclose(f) == 0) && ok;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) throw FoscError(4, "cannot write checkpoint '" + path + "'");
}

Checkpoint read_checkpoint(const std::string& path, int64_t ncell) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw FoscError(4, "restart = 1 but cannot open '" + path + "'");
  Checkpoint ck;
  char mg[8];
  int64_t n = 0;
  bool ok = std::fread(mg, 1, 8, f) == 8 && std::memcmp(mg, MAGIC, 8) == 0;
  ok = ok && std::fread(&n, 8, 1, f) == 1;
  if (ok && n != ncell) {
    std::fclose(f);
    throw FoscError(2, "restart: checkpoint '" + path + "' has " + std::to_string(n) + " cells, the mesh " +
                           std::to_string(ncell));
  }
  ok = ok && std::fread(&ck.phase, 4, 1, f) == 1 && std::fread(&ck.step, 4, 1, f) == 1 &&
       std::fread(&ck.has_prev, 4, 1, f) == 1;
  ok = ok && std::fread(&ck.res_ref, 8, 1, f) == 1 && std::fread(&ck.res0, 8, 1, f) == 1;
  if (ok) {
    ck.Un.resize(5 * ncell);
    ok = std::fread(ck.Un.data(), 8, 5 * ncell, f) == (size_t)(5 * ncell);
    if (ok && ck.has_prev) {
      ck.Unm1.resize(5 * ncell);
      ok = std::fread(ck.Unm1.data(), 8, 5 * ncell, f) == (size_t)(5 * ncell);
    }
    // optional trailer (older checkpoints end here): frozen limiter of the steady phase
    if (ok && std::fread(&ck.frozen, 4, 1, f) == 1 && ck.frozen) {
      ck.Psi.resize(5 * ncell);
      ok = std::fread(ck.Psi.data(), 8, 5 * ncell, f) == (size_t)(5 * ncell);
    } else {
      ck.frozen = 0;
    }
    int32_t hc = 0;
    if (ok && std::fread(&hc, 4, 1, f) == 1 && hc) {
      ck.cflc.resize(ncell);
      ok = std::fread(ck.cflc.data(), 8, ncell, f) == (size_t)ncell;
    }
    if (ok && std::fread(&ck.second, 4, 1, f) != 1) ck.second = 1;
    int32_t hn = 0;
    if (ok && std::fread(&hn, 4, 1, f) == 1 && hn) {
      ck.nut.resize(ncell);
      ok = std::fread(ck.nut.data(), 8, ncell, f) == (size_t)ncell;
      if (ok && ck.has_prev) {
        ck.nutm1.resize(ncell);
        ok = std::fread(ck.nutm1.data(), 8, ncell, f) == (size_t)ncell;
      }
      if (ok && std::fread(&ck.sa_res0, 8, 1, f) != 1) ck.sa_res0 = 0;
    }
    // steady stage of steady_solver = newton (absent otherwise)
    // (has_stage 1: written before the failure count was kept; 2: with it)
    if (ok && std::fread(&ck.has_stage, 4, 1, f) == 1 && (ck.has_stage == 1 || ck.has_stage == 2)) {
      ok = std::fread(&ck.newton, 4, 1, f) == 1 && std::fread(&ck.second_iter, 4, 1, f) == 1 &&
           std::fread(&ck.res_switch, 8, 1, f) == 1 &&
           (ck.has_stage == 1 || std::fread(&ck.newton_failed, 4, 1, f) == 1);
    } else {
      ck.has_stage = 0;
    }
  }
  std::fclose(f);
  if (!ok) throw FoscError(4, "restart: checkpoint '" + path + "' is truncated or not a fosc checkpoint");
  return ck;
}

namespace {
// solution.bin trailer of model = sa: this tag, then n x nu_tilde (mesh element order). Readers of
// the primitive block alone (fosc's read_solution, older solvers) stop before it.
const char NUT_TAG[8] = {'N', 'U', 'T', 'I', 'L', 'D', 'E', '1'};
}  // namespace

// solution.bin: int64 n then n x (rho, u, v, w, p) in mesh element order; nut: the trailer
void write_solution(const std::string& path, const Mesh& m, const std::vector<double>& U, double g,
                    const std::vector<double>* nut) {
  int64_t n = m.ncell;
  std::vector<double> out(5 * (size_t)n);
  for (int c = 0; c < m.ncell; ++c) {
    const double* u = &U[5 * c];
    double* o = &out[5 * (size_t)m.orig[c]];
    o[0] = u[0];
    o[1] = u[1] / u[0];
    o[2] = u[2] / u[0];
    o[3] = u[3] / u[0];
    o[4] = (g - 1) * (u[4] - 0.5 * (u[1] * o[1] + u[2] * o[2] + u[3] * o[3]));
  }
  std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw FoscError(4, "cannot write '" + tmp + "'");
  bool ok = std::fwrite(&n, 8, 1, f) == 1 && std::fwrite(out.data(), 8, out.size(), f) == out.size();
  if (nut) {
    std::vector<double> t(n);
    for (int c = 0; c < m.ncell; ++c) t[m.orig[c]] = (*nut)[c];
    ok = ok && std::fwrite(NUT_TAG, 1, 8, f) == 8 && std::fwrite(t.data(), 8, t.size(), f) == t.size();
  }
  ok = (std::fclose(f) == 0) && ok;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) throw FoscError(4, "cannot write '" + path + "'");
}

bool read_solution(const std::string& path, const Mesh& m, std::vector<double>& U, double g,
                   std::vector<double>* nut) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw FoscError(4, "cannot open initial_solution '" + path + "'");
  int64_t n = 0;
  bool ok = std::fread(&n, 8, 1, f) == 1;
  if (ok && n != m.ncell) {
    std::fclose(f);
    throw FoscError(2, "config key 'initial_solution': '" + path + "' has " + std::to_string(n) + " cells, the mesh " +
                           std::to_string(m.ncell));
  }
  std::vector<double> in(5 * (size_t)m.ncell);
  ok = ok && std::fread(in.data(), 8, in.size(), f) == in.size();
  char tag[8];
  std::vector<double> t;
  const bool has_nut = ok && nut && std::fread(tag, 1, 8, f) == 8 && std::memcmp(tag, NUT_TAG, 8) == 0;
  if (has_nut) {
    t.resize(m.ncell);
    ok = std::fread(t.data(), 8, t.size(), f) == t.size();
  }
  std::fclose(f);
  if (!ok) throw FoscError(4, "initial_solution '" + path + "' is truncated");
  if (has_nut)
    for (int c = 0; c < m.ncell; ++c) (*nut)[c] = t[m.orig[c]];
  for (int c = 0; c < m.ncell; ++c) {
    const double* w = &in[5 * (size_t)m.orig[c]];
    if (!(w[0] > 0 && w[4] > 0)) throw FoscError(2, "config key 'initial_solution': non-physical state in '" + path + "'");
    double* u = &U[5 * c];
    u[0] = w[0];
    u[1] = w[0] * w[1];
    u[2] = w[0] * w[2];
    u[3] = w[0] * w[3];
    u[4] = w[4] / (g - 1) + 0.5 * w[0] * (w[1] * w[1] + w[2] * w[2] + w[3] * w[3]);
  }
  return has_nut;
}

void write_surface(const std::string& path, const Solver& s) {
  const Mesh& m = s.m;
  std::vector<std::vector<int>> idx(m.marker_names.size());
  for (size_t k = 0; k < idx.size(); ++k) idx[k].assign(m.marker_nelem[k], -1);
  for (int b = 0; b < m.nbface; ++b) idx[m.bmarker[b]][m.belem[b]] = b;
  std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f) throw FoscError(4, "cannot write '" + tmp + "'");
  std::fputs(s.viscous ? "marker,element,xc,yc,zc,Cp,cf_x,cf_y,cf_z,y_plus\n" : "marker,element,xc,yc,zc,Cp\n", f);
  for (size_t k = 0; k < idx.size(); ++k)
    for (size_t e = 0; e < idx[k].size(); ++e) {
      int b = idx[k][e];
      if (b < 0 || m.btype[b] != BC_WALL) continue;
      int fc = m.nface + b;
      double cp = s.qinf > 0 ? (s.bp[b] - s.cfg.p_inf) / s.qinf : 0.0;
      std::fprintf(f, "%s,%zu,%.10g,%.10g,%.10g,%.10g", m.marker_names[k].c_str(), e, m.fxc[3 * fc], m.fxc[3 * fc + 1],
                   m.fxc[3 * fc + 2], cp);
      if (s.viscous) {
        const double q = s.qinf > 0 ? s.qinf : 1.0;
        std::fprintf(f, ",%.10g,%.10g,%.10g,%.10g", s.tauw[3 * b] / q, s.tauw[3 * b + 1] / q, s.tauw[3 * b + 2] / q,
                     s.yplus[b]);
      }
      std::fputs("\n", f);
    }
  bool ok = std::fclose(f) == 0;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) throw FoscError(4, "cannot write '" + path + "'");
}

std::vector<std::string> csv_columns(const std::string& header) {
  std::vector<std::string> cols;
  std::stringstream ss(header);
  std::string c;
  while (std::getline(ss, c, ',')) {
    while (!c.empty() && (c.back() == '\r' || c.back() == ' ')) c.pop_back();
    while (!c.empty() && c.front() == ' ') c.erase(0, 1);
    cols.push_back(c);
  }
  return cols;
}

std::vector<int> csv_require(const std::vector<std::string>& cols, const std::vector<std::string>& need,
                             const std::string& what) {
  std::vector<int> ix(need.size(), -1);
  for (size_t k = 0; k < need.size(); ++k) {
    for (size_t j = 0; j < cols.size(); ++j)
      if (cols[j] == need[k]) ix[k] = (int)j;
    if (ix[k] < 0) throw FoscError(2, what + ": missing column '" + need[k] + "'");
  }
  return ix;
}

MotionTable read_motion(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FoscError(4, "cannot open motion file '" + path + "'");
  std::string line;
  if (!std::getline(in, line)) throw FoscError(2, "motion file '" + path + "' is empty");
  const std::vector<std::string> cols = csv_columns(line);
  const std::vector<int> ix = csv_require(
      cols, {"step", "time", "theta", "theta_dot", "dx", "dy", "dz", "vx", "vy", "vz"}, "motion file '" + path + "'");
  MotionTable mt;
  long lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<double> v;
    const char* s = line.c_str();
    while (true) {
      char* end;
      double x = std::strtod(s, &end);
      if (end == s) throw FoscError(2, "motion file '" + path + "' line " + std::to_string(lineno) + ": bad number");
      v.push_back(x);
      s = end;
      while (*s == ' ' || *s == '\t' || *s == '\r') ++s;
      if (*s == ',') { ++s; continue; }
      if (*s == '\0') break;
      throw FoscError(2, "motion file '" + path + "' line " + std::to_string(lineno) + ": bad separator");
    }
    if (v.size() != cols.size())
      throw FoscError(2, "motion file '" + path + "' line " + std::to_string(lineno) + ": wrong number of columns");
    if ((long)v[ix[0]] != (long)mt.t.size())
      throw FoscError(2, "motion file '" + path + "' line " + std::to_string(lineno) + ": step must be the row index");
    mt.t.push_back(v[ix[1]]);
    mt.th.push_back(v[ix[2]]);
    mt.thd.push_back(v[ix[3]]);
    for (int d = 0; d < 3; ++d) { mt.d[d].push_back(v[ix[4 + d]]); mt.v[d].push_back(v[ix[7 + d]]); }
  }
  if (mt.rows() < 1) throw FoscError(2, "motion file '" + path + "' has no rows");
  return mt;
}
