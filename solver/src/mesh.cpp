// SU2 ASCII reader, face construction, renumbering, geometry and least-squares weights.
#include <algorithm>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>

#include "fosc.hpp"

namespace {

struct Marker {
  std::string name;
  std::vector<int> type, ptr{0}, nodes;
};

struct Raw {
  std::vector<double> xyz;
  std::vector<int> etype, eptr{0}, enodes;
  std::vector<Marker> markers;
};

int nodes_of(int vtk) {
  switch (vtk) {
    case 10: return 4;
    case 12: return 8;
    case 13: return 6;
    case 14: return 5;
    case 5: return 3;
    case 9: return 4;
    case 3: return 2;
    default: return -1;
  }
}

// local faces (cyclic node order) per VTK volume type
const int TET_F[4][4] = {{0, 1, 2, -1}, {0, 1, 3, -1}, {1, 2, 3, -1}, {0, 2, 3, -1}};
const int HEX_F[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
const int PRI_F[5][4] = {{0, 1, 2, -1}, {3, 4, 5, -1}, {0, 1, 4, 3}, {1, 2, 5, 4}, {2, 0, 3, 5}};
const int PYR_F[5][4] = {{0, 1, 2, 3}, {0, 1, 4, -1}, {1, 2, 4, -1}, {2, 3, 4, -1}, {3, 0, 4, -1}};

int nfaces_of(int vtk) { return vtk == 10 ? 4 : vtk == 12 ? 6 : 5; }
const int* face_of(int vtk, int lf) {
  switch (vtk) {
    case 10: return TET_F[lf];
    case 12: return HEX_F[lf];
    case 13: return PRI_F[lf];
    default: return PYR_F[lf];
  }
}

struct Reader {
  std::string buf;
  size_t pos = 0;
  long lineno = 0;
  std::string path;
  // next non-empty line without comment; false at EOF
  bool next(std::string& out) {
    while (pos < buf.size()) {
      size_t e = buf.find('\n', pos);
      if (e == std::string::npos) e = buf.size();
      std::string l = buf.substr(pos, e - pos);
      pos = e + 1;
      ++lineno;
      size_t pc = l.find('%');
      if (pc != std::string::npos) l = l.substr(0, pc);
      size_t a = l.find_first_not_of(" \t\r");
      if (a == std::string::npos) continue;
      size_t b = l.find_last_not_of(" \t\r");
      out = l.substr(a, b - a + 1);
      return true;
    }
    return false;
  }
  [[noreturn]] void fail(const std::string& m) {
    throw FoscError(2, "mesh '" + path + "' line " + std::to_string(lineno) + ": " + m);
  }
};

bool keyval(const std::string& l, std::string& k, std::string& v) {
  size_t eq = l.find('=');
  if (eq == std::string::npos) return false;
  k = l.substr(0, eq);
  v = l.substr(eq + 1);
  auto tr = [](std::string& s) {
    size_t a = s.find_first_not_of(" \t\r");
    if (a == std::string::npos) { s.clear(); return; }
    size_t b = s.find_last_not_of(" \t\r");
    s = s.substr(a, b - a + 1);
  };
  tr(k);
  tr(v);
  return true;
}

void parse_ints(Reader& r, const std::string& l, std::vector<long>& out) {
  out.clear();
  const char* s = l.c_str();
  char* end;
  while (*s) {
    while (*s == ' ' || *s == '\t') ++s;
    if (!*s) break;
    long x = std::strtol(s, &end, 10);
    if (end == s) r.fail("expected integers: '" + l + "'");
    out.push_back(x);
    s = end;
  }
}

Raw read_su2(const std::string& path) {
  Reader r;
  r.path = path;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw FoscError(4, "cannot open mesh file '" + path + "'");
    std::ostringstream ss;
    ss << in.rdbuf();
    r.buf = ss.str();
  }
  Raw raw;
  std::string l, k, v;
  std::vector<long> ints;
  bool have_dim = false, have_elem = false, have_poin = false;
  int nmark_expected = -1;
  while (r.next(l)) {
    if (!keyval(l, k, v)) r.fail("unexpected line '" + l + "'");
    if (k == "NDIME") {
      if (std::atoi(v.c_str()) != 3) r.fail("NDIME must be 3 (got '" + v + "')");
      have_dim = true;
    } else if (k == "NELEM") {
      long n = std::atol(v.c_str());
      if (n <= 0) r.fail("bad NELEM");
      raw.etype.reserve(n);
      raw.eptr.reserve(n + 1);
      raw.enodes.reserve(4 * n);
      for (long e = 0; e < n; ++e) {
        if (!r.next(l)) r.fail("unexpected end of file in NELEM section");
        parse_ints(r, l, ints);
        if (ints.empty()) r.fail("empty element line");
        int t = (int)ints[0];
        int nn = nodes_of(t);
        if (t != 10 && t != 12 && t != 13 && t != 14)
          r.fail("unsupported volume element type " + std::to_string(t) + " (10 tet, 12 hex, 13 prism, 14 pyramid)");
        if ((int)ints.size() < nn + 1) r.fail("element line has too few nodes");
        raw.etype.push_back(t);
        for (int i = 0; i < nn; ++i) raw.enodes.push_back((int)ints[1 + i]);
        raw.eptr.push_back((int)raw.enodes.size());
      }
      have_elem = true;
    } else if (k == "NPOIN") {
      long n = std::atol(v.c_str());
      if (n <= 0) r.fail("bad NPOIN");
      raw.xyz.resize(3 * n);
      for (long p = 0; p < n; ++p) {
        if (!r.next(l)) r.fail("unexpected end of file in NPOIN section");
        const char* s = l.c_str();
        char* end;
        for (int d = 0; d < 3; ++d) {
          double x = std::strtod(s, &end);
          if (end == s) r.fail("bad point line '" + l + "'");
          raw.xyz[3 * p + d] = x;
          s = end;
        }
      }
      have_poin = true;
    } else if (k == "NMARK") {
      nmark_expected = std::atoi(v.c_str());
    } else if (k == "MARKER_TAG") {
      Marker m;
      m.name = v;
      if (m.name.empty()) r.fail("empty MARKER_TAG");
      raw.markers.push_back(m);
    } else if (k == "MARKER_ELEMS") {
      if (raw.markers.empty()) r.fail("MARKER_ELEMS before MARKER_TAG");
      Marker& m = raw.markers.back();
      long n = std::atol(v.c_str());
      for (long e = 0; e < n; ++e) {
        if (!r.next(l)) r.fail("unexpected end of file in MARKER_ELEMS section");
        parse_ints(r, l, ints);
        if (ints.empty()) r.fail("empty boundary element line");
        int t = (int)ints[0];
        if (t != 5 && t != 9) r.fail("unsupported boundary element type " + std::to_string(t) + " (5 tri, 9 quad)");
        int nn = nodes_of(t);
        if ((int)ints.size() < nn + 1) r.fail("boundary element line has too few nodes");
        m.type.push_back(t);
        for (int i = 0; i < nn; ++i) m.nodes.push_back((int)ints[1 + i]);
        m.ptr.push_back((int)m.nodes.size());
      }
    } else {
      // other keywords are ignored
    }
  }
  if (!have_dim) throw FoscError(2, "mesh '" + path + "': no NDIME");
  if (!have_elem) throw FoscError(2, "mesh '" + path + "': no NELEM section");
  if (!have_poin) throw FoscError(2, "mesh '" + path + "': no NPOIN section");
  if (nmark_expected >= 0 && nmark_expected != (int)raw.markers.size())
    throw FoscError(2, "mesh '" + path + "': NMARK does not match the number of MARKER_TAG sections");
  int np = (int)(raw.xyz.size() / 3);
  for (int x : raw.enodes)
    if (x < 0 || x >= np) throw FoscError(2, "mesh '" + path + "': element node index out of range");
  for (auto& m : raw.markers)
    for (int x : m.nodes)
      if (x < 0 || x >= np) throw FoscError(2, "mesh '" + path + "': marker node index out of range");
  return raw;
}

struct HF {
  int k[4];
  int e, lf;
};
bool hf_less(const HF& a, const HF& b) {
  for (int i = 0; i < 4; ++i)
    if (a.k[i] != b.k[i]) return a.k[i] < b.k[i];
  if (a.e != b.e) return a.e < b.e;
  return a.lf < b.lf;
}
bool key_eq(const int* a, const int* b) { return a[0] == b[0] && a[1] == b[1] && a[2] == b[2] && a[3] == b[3]; }
bool key_less(const int* a, const int* b) {
  for (int i = 0; i < 4; ++i)
    if (a[i] != b[i]) return a[i] < b[i];
  return false;
}
void make_key(const int* nodes, int nn, int* k) {
  for (int i = 0; i < nn; ++i) k[i] = nodes[i];
  for (int i = nn; i < 4; ++i) k[i] = INT_MAX;
  std::sort(k, k + 4);
}

inline void cross(const double* a, const double* b, double* c) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

// Face geometry from cyclic node list: area vector (sum of sub-triangles), centroid, and the
// rigid-rotation flux S = sum_tri (e_y x (x_tri - p)) . A_tri (exact for a linear field).
void face_geom(const double* xyz, const int* nd, int nn, const double* pivot, double* A, double* xf, double& S) {
  A[0] = A[1] = A[2] = 0;
  xf[0] = xf[1] = xf[2] = 0;
  S = 0;
  auto tri = [&](const double* a, const double* b, const double* c, double& wsum) {
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, t[3];
    cross(u, w, t);
    t[0] *= 0.5; t[1] *= 0.5; t[2] *= 0.5;
    double cen[3] = {(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0, (a[2] + b[2] + c[2]) / 3.0};
    double ar = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (int d = 0; d < 3; ++d) { A[d] += t[d]; xf[d] += ar * cen[d]; }
    wsum += ar;
    double rx = cen[0] - pivot[0], rz = cen[2] - pivot[2];
    S += rz * t[0] - rx * t[2];
  };
  double wsum = 0;
  if (nn == 3) {
    tri(xyz + 3 * nd[0], xyz + 3 * nd[1], xyz + 3 * nd[2], wsum);
  } else {
    double m[3] = {0, 0, 0};
    for (int i = 0; i < 4; ++i)
      for (int d = 0; d < 3; ++d) m[d] += 0.25 * xyz[3 * nd[i] + d];
    for (int i = 0; i < 4; ++i) tri(m, xyz + 3 * nd[i], xyz + 3 * nd[(i + 1) % 4], wsum);
  }
  for (int d = 0; d < 3; ++d) xf[d] /= (wsum > 0 ? wsum : 1.0);
}

}  // namespace

Mesh build_mesh(const std::string& path, const double pivot[3], const double* flow_dir, int stencil_kind) {
  Raw raw = read_su2(path);
  const int ne = (int)raw.etype.size();
  const double* xyz = raw.xyz.data();

  // ---- half faces, matching
  std::vector<HF> hfs;
  hfs.reserve((size_t)ne * 5);
  for (int e = 0; e < ne; ++e) {
    int t = raw.etype[e];
    const int* en = raw.enodes.data() + raw.eptr[e];
    for (int lf = 0; lf < nfaces_of(t); ++lf) {
      const int* f = face_of(t, lf);
      int nn = f[3] < 0 ? 3 : 4, nd[4];
      for (int i = 0; i < nn; ++i) nd[i] = en[f[i]];
      HF h;
      make_key(nd, nn, h.k);
      h.e = e;
      h.lf = lf;
      hfs.push_back(h);
    }
  }
  std::sort(hfs.begin(), hfs.end(), hf_less);
  std::vector<std::array<int, 2>> pairs;  // indices into hfs
  std::vector<int> bnd;                   // unmatched half faces (sorted by key)
  for (size_t i = 0; i < hfs.size();) {
    size_t j = i + 1;
    while (j < hfs.size() && key_eq(hfs[j].k, hfs[i].k)) ++j;
    if (j - i == 1) bnd.push_back((int)i);
    else if (j - i == 2) pairs.push_back({(int)i, (int)i + 1});
    else throw FoscError(2, "mesh '" + path + "': a face is shared by more than two elements");
    i = j;
  }
  // boundary elements -> unmatched half faces
  std::vector<int> bnd_marker(bnd.size(), -1), bnd_elem(bnd.size(), -1);
  for (int mk = 0; mk < (int)raw.markers.size(); ++mk) {
    const Marker& m = raw.markers[mk];
    for (int be = 0; be + 1 < (int)m.ptr.size(); ++be) {
      int nn = m.ptr[be + 1] - m.ptr[be], key[4];
      make_key(m.nodes.data() + m.ptr[be], nn, key);
      auto it = std::lower_bound(bnd.begin(), bnd.end(), key,
                                 [&](int a, const int* k) { return key_less(hfs[a].k, k); });
      if (it == bnd.end() || !key_eq(hfs[*it].k, key))
        throw FoscError(2, "mesh '" + path + "': element " + std::to_string(be) + " of marker '" + m.name +
                               "' is not a boundary face of the volume mesh");
      size_t idx = it - bnd.begin();
      if (bnd_marker[idx] >= 0)
        throw FoscError(2, "mesh '" + path + "': boundary face listed twice (marker '" + m.name + "')");
      bnd_marker[idx] = mk;
      bnd_elem[idx] = be;
    }
  }
  for (size_t i = 0; i < bnd.size(); ++i)
    if (bnd_marker[i] < 0)
      throw FoscError(2, "mesh '" + path + "': " + std::to_string(std::count(bnd_marker.begin(), bnd_marker.end(), -1)) +
                             " boundary faces belong to no marker");

  // ---- element graph, BFS (Cuthill-McKee) ordering with levels
  std::vector<int> adj_start(ne + 1, 0), adj;
  for (auto& p : pairs) { adj_start[hfs[p[0]].e + 1]++; adj_start[hfs[p[1]].e + 1]++; }
  for (int e = 0; e < ne; ++e) adj_start[e + 1] += adj_start[e];
  adj.resize(adj_start[ne]);
  {
    std::vector<int> fill(adj_start.begin(), adj_start.end() - 1);
    for (auto& p : pairs) {
      int a = hfs[p[0]].e, b = hfs[p[1]].e;
      adj[fill[a]++] = b;
      adj[fill[b]++] = a;
    }
  }
  std::vector<int> order;
  order.reserve(ne);
  std::vector<int> level(ne, -1);
  {
    std::vector<int> mark(ne, -1), q;
    q.reserve(ne);
    std::vector<int> nbs;
    auto bfs = [&](int s, int tag, bool record, int lev0) {
      q.clear();
      q.push_back(s);
      mark[s] = tag;
      if (record) level[s] = lev0;
      for (size_t h = 0; h < q.size(); ++h) {
        int c = q[h];
        nbs.assign(adj.begin() + adj_start[c], adj.begin() + adj_start[c + 1]);
        std::sort(nbs.begin(), nbs.end(), [&](int a, int b) {
          int da = adj_start[a + 1] - adj_start[a], db = adj_start[b + 1] - adj_start[b];
          return da != db ? da < db : a < b;
        });
        for (int n : nbs)
          if (mark[n] != tag) {
            mark[n] = tag;
            if (record) level[n] = level[c] + 1;
            q.push_back(n);
          }
      }
      return q.back();
    };
    std::vector<char> done(ne, 0);
    // projection of each element's vertex average on the flow direction: BFS starts from the
    // most upstream element of each component so that the Gauss-Seidel sweeps follow the flow
    std::vector<double> proj(ne, 0.0);
    double fd[3] = {1, 0, 0};
    if (flow_dir) {
      double nn = std::sqrt(flow_dir[0] * flow_dir[0] + flow_dir[1] * flow_dir[1] + flow_dir[2] * flow_dir[2]);
      if (nn > 0) for (int d = 0; d < 3; ++d) fd[d] = flow_dir[d] / nn;
    }
    for (int e = 0; e < ne; ++e) {
      int nn = raw.eptr[e + 1] - raw.eptr[e];
      double acc = 0;
      for (int i = 0; i < nn; ++i) {
        const double* x = xyz + 3 * raw.enodes[raw.eptr[e] + i];
        acc += x[0] * fd[0] + x[1] * fd[1] + x[2] * fd[2];
      }
      proj[e] = acc / nn;
    }
    int tag = 0, lev0 = 0;
    for (int s0 = 0; s0 < ne; ++s0) {
      if (done[s0]) continue;
      bfs(s0, tag++, false, 0);  // the component
      int s = s0;
      for (int c : q) if (proj[c] < proj[s] || (proj[c] == proj[s] && c < s)) s = c;
      bfs(s, tag++, true, lev0);
      int maxlev = lev0;
      for (int c : q) { done[c] = 1; order.push_back(c); maxlev = std::max(maxlev, level[c]); }
      lev0 = maxlev + 1;
    }
  }
  // blocks of whole BFS levels; block k touches only k-1 and k+1 -> two colours (parity)
  // few large blocks: Gauss-Seidel propagates through a whole block in one sweep; 16 blocks
  // (8 per colour) balance two to four threads. Independent of the thread count.
  const int B = std::max(64, ne / 16);
  std::vector<int> blk_of_pos(ne);
  std::vector<int> blk_size;
  {
    int cur = 0;
    blk_size.push_back(0);
    for (int i = 0; i < ne; ++i) {
      if (i > 0 && level[order[i]] != level[order[i - 1]] && blk_size[cur] >= B) {
        blk_size.push_back(0);
        ++cur;
      }
      blk_of_pos[i] = cur;
      blk_size[cur]++;
    }
  }
  const int nblk = (int)blk_size.size();
  std::vector<int> newid(ne);
  Mesh m;
  m.ncell = ne;
  m.orig.resize(ne);
  {
    int next = 0;
    m.colour_start.push_back(0);
    for (int parity = 0; parity < 2; ++parity) {
      int pos = 0;
      for (int b = 0; b < nblk; ++b) {
        if (b % 2 == parity) {
          m.block_start.push_back(next);
          for (int i = 0; i < blk_size[b]; ++i) {
            int e = order[pos + i];
            newid[e] = next;
            m.orig[next] = e;
            ++next;
          }
        }
        pos += blk_size[b];
      }
      m.colour_start.push_back((int)m.block_start.size());
    }
    m.block_start.push_back(next);
  }

  // ---- cell geometry (volume by tets around the vertex average, centroid)
  m.vol.resize(ne);
  m.xc.resize(3 * ne);
  m.hcell.resize(ne);
  double vtot = 0;
  for (int c = 0; c < ne; ++c) {
    int e = m.orig[c], t = raw.etype[e];
    const int* en = raw.enodes.data() + raw.eptr[e];
    int nn = raw.eptr[e + 1] - raw.eptr[e];
    double x0[3] = {0, 0, 0};
    for (int i = 0; i < nn; ++i)
      for (int d = 0; d < 3; ++d) x0[d] += xyz[3 * en[i] + d] / nn;
    double V = 0, C[3] = {0, 0, 0};
    for (int lf = 0; lf < nfaces_of(t); ++lf) {
      const int* f = face_of(t, lf);
      int fn = f[3] < 0 ? 3 : 4;
      double P[5][3];
      for (int i = 0; i < fn; ++i)
        for (int d = 0; d < 3; ++d) P[i][d] = xyz[3 * en[f[i]] + d] - x0[d];
      int ntri = fn == 3 ? 1 : 4;
      double tv[4], tc[4][3], fsum = 0;
      if (fn == 4)
        for (int d = 0; d < 3; ++d) P[4][d] = 0.25 * (P[0][d] + P[1][d] + P[2][d] + P[3][d]);
      for (int k = 0; k < ntri; ++k) {
        const double *a, *b, *cc;
        if (fn == 3) { a = P[0]; b = P[1]; cc = P[2]; }
        else { a = P[4]; b = P[k]; cc = P[(k + 1) % 4]; }
        double bc[3];
        cross(b, cc, bc);
        tv[k] = (a[0] * bc[0] + a[1] * bc[1] + a[2] * bc[2]) / 6.0;
        for (int d = 0; d < 3; ++d) tc[k][d] = (a[d] + b[d] + cc[d]) / 4.0;
        fsum += tv[k];
      }
      double s = fsum >= 0 ? 1.0 : -1.0;
      for (int k = 0; k < ntri; ++k) {
        V += s * tv[k];
        for (int d = 0; d < 3; ++d) C[d] += s * tv[k] * tc[k][d];
      }
    }
    if (!(V > 0)) throw FoscError(2, "mesh '" + path + "': element " + std::to_string(e) + " has non-positive volume");
    m.vol[c] = V;
    for (int d = 0; d < 3; ++d) m.xc[3 * c + d] = x0[d] + C[d] / V;
    m.hcell[c] = std::cbrt(V);
    vtot += V;
  }
  m.total_volume = vtot;

  // ---- faces
  struct FaceTmp {
    int L, R, src;  // src: index into hfs of the owner's half face (node order)
    int marker, elem;
  };
  std::vector<FaceTmp> itf, btf;
  itf.reserve(pairs.size());
  for (auto& p : pairs) {
    int a = newid[hfs[p[0]].e], b = newid[hfs[p[1]].e];
    if (a < b) itf.push_back({a, b, p[0], -1, -1});
    else itf.push_back({b, a, p[1], -1, -1});
  }
  std::sort(itf.begin(), itf.end(), [](const FaceTmp& x, const FaceTmp& y) { return x.L != y.L ? x.L < y.L : x.R < y.R; });
  for (size_t i = 0; i < bnd.size(); ++i) btf.push_back({newid[hfs[bnd[i]].e], -1, bnd[i], bnd_marker[i], bnd_elem[i]});
  std::sort(btf.begin(), btf.end(), [](const FaceTmp& x, const FaceTmp& y) {
    if (x.L != y.L) return x.L < y.L;
    if (x.marker != y.marker) return x.marker < y.marker;
    return x.elem < y.elem;
  });
  m.nface = (int)itf.size();
  m.nbface = (int)btf.size();
  const int nf = m.nface + m.nbface;
  m.fL.resize(nf);
  m.fR.resize(nf);
  m.fn.resize(3 * nf);
  m.fA.resize(nf);
  m.fSg.resize(nf);
  m.fdxL.resize(3 * nf);
  m.fdxR.resize(3 * nf, 0.0);
  m.fxc.resize(3 * nf);
  m.bmarker.resize(m.nbface);
  m.belem.resize(m.nbface);
  m.btype.resize(m.nbface, -1);
  for (int f = 0; f < nf; ++f) {
    const FaceTmp& ft = f < m.nface ? itf[f] : btf[f - m.nface];
    const HF& h = hfs[ft.src];
    int e = h.e, t = raw.etype[e];
    const int* en = raw.enodes.data() + raw.eptr[e];
    const int* lfn = face_of(t, h.lf);
    int nn = lfn[3] < 0 ? 3 : 4, nd[4];
    for (int i = 0; i < nn; ++i) nd[i] = en[lfn[i]];
    double A[3], xf[3], S;
    face_geom(xyz, nd, nn, pivot, A, xf, S);
    const double* xL = &m.xc[3 * ft.L];
    double dot = (xf[0] - xL[0]) * A[0] + (xf[1] - xL[1]) * A[1] + (xf[2] - xL[2]) * A[2];
    if (dot < 0) { A[0] = -A[0]; A[1] = -A[1]; A[2] = -A[2]; S = -S; }
    double ar = std::sqrt(A[0] * A[0] + A[1] * A[1] + A[2] * A[2]);
    if (!(ar > 0)) throw FoscError(2, "mesh '" + path + "': degenerate face of element " + std::to_string(e));
    m.fL[f] = ft.L;
    m.fR[f] = ft.R;
    m.fA[f] = ar;
    m.fSg[f] = S / ar;
    for (int d = 0; d < 3; ++d) {
      m.fn[3 * f + d] = A[d] / ar;
      m.fxc[3 * f + d] = xf[d];
      m.fdxL[3 * f + d] = xf[d] - xL[d];
      if (ft.R >= 0) m.fdxR[3 * f + d] = xf[d] - m.xc[3 * ft.R + d];
    }
    if (f >= m.nface) {
      m.bmarker[f - m.nface] = ft.marker;
      m.belem[f - m.nface] = ft.elem;
    }
  }
  for (auto& mk : raw.markers) {
    m.marker_names.push_back(mk.name);
    m.marker_nelem.push_back((int)mk.type.size());
  }

  // ---- cell -> half-face CSR, in increasing face index
  m.hf_start.assign(ne + 1, 0);
  for (int f = 0; f < nf; ++f) {
    m.hf_start[m.fL[f] + 1]++;
    if (m.fR[f] >= 0) m.hf_start[m.fR[f] + 1]++;
  }
  for (int c = 0; c < ne; ++c) m.hf_start[c + 1] += m.hf_start[c];
  int nh = m.hf_start[ne];
  m.hf_nb.resize(nh);
  m.hf_face.resize(nh);
  m.hf_dx.resize(3 * (size_t)nh);
  {
    std::vector<int> fill(m.hf_start.begin(), m.hf_start.end() - 1);
    for (int f = 0; f < nf; ++f) {
      int L = m.fL[f], R = m.fR[f];
      int h = fill[L]++;
      m.hf_nb[h] = R;
      m.hf_face[h] = f;
      for (int d = 0; d < 3; ++d) m.hf_dx[3 * h + d] = m.fdxL[3 * f + d];
      if (R >= 0) {
        h = fill[R]++;
        m.hf_nb[h] = L;
        m.hf_face[h] = f;
        for (int d = 0; d < 3; ++d) m.hf_dx[3 * h + d] = m.fdxR[3 * f + d];
      }
    }
    // rows are filled in increasing face order because faces are visited in order
  }
  // ---- vertex-neighbour stencil for the least-squares gradient: all cells sharing a node with
  // the cell (sorted, without the cell itself). The face-neighbour stencil (4 points on a tet)
  // makes the unlimited second-order scheme unstable on tetrahedra.
  {
    const int np = (int)(raw.xyz.size() / 3);
    std::vector<int> n2e_start(np + 1, 0), n2e;
    for (int e = 0; e < ne; ++e)
      for (int i = raw.eptr[e]; i < raw.eptr[e + 1]; ++i) n2e_start[raw.enodes[i] + 1]++;
    for (int p = 0; p < np; ++p) n2e_start[p + 1] += n2e_start[p];
    n2e.resize(n2e_start[np]);
    {
      std::vector<int> fill(n2e_start.begin(), n2e_start.end() - 1);
      for (int e = 0; e < ne; ++e)
        for (int i = raw.eptr[e]; i < raw.eptr[e + 1]; ++i) n2e[fill[raw.enodes[i]]++] = newid[e];
    }
    m.st_start.assign(ne + 1, 0);
    m.st_nb.clear();
    m.st_nb.reserve((size_t)ne * 40);
    std::vector<int> tmp;
    for (int c = 0; c < ne; ++c) {
      int e = m.orig[c];
      tmp.clear();
      if (stencil_kind == 2) {
        // face neighbours and their face neighbours
        for (int h = m.hf_start[c]; h < m.hf_start[c + 1]; ++h) {
          int j = m.hf_nb[h];
          if (j < 0) continue;
          tmp.push_back(j);
          for (int h2 = m.hf_start[j]; h2 < m.hf_start[j + 1]; ++h2)
            if (m.hf_nb[h2] >= 0 && m.hf_nb[h2] != c) tmp.push_back(m.hf_nb[h2]);
        }
      } else {
        for (int i = raw.eptr[e]; i < raw.eptr[e + 1]; ++i) {
          int p = raw.enodes[i];
          for (int k = n2e_start[p]; k < n2e_start[p + 1]; ++k)
            if (n2e[k] != c) tmp.push_back(n2e[k]);
        }
      }
      std::sort(tmp.begin(), tmp.end());
      tmp.erase(std::unique(tmp.begin(), tmp.end()), tmp.end());
      m.st_nb.insert(m.st_nb.end(), tmp.begin(), tmp.end());
      m.st_start[c + 1] = (int)m.st_nb.size();
    }
    m.st_nb.shrink_to_fit();
  }
  set_gradient_weights(m, 0);
  return m;
}


void set_gradient_weights(Mesh& m, int method) {
  const int ne = m.ncell;
  if (method == 1) {
    m.hf_w.assign(3 * (size_t)m.hf_start[ne], 0.0);
    std::vector<double>().swap(m.ls_inv);
    std::vector<float>().swap(m.st_w);
    // Green-Gauss with face value = mean of the two cells: grad = 1/V sum 0.5 (phi_j - phi_c) n A
    for (int c = 0; c < ne; ++c)
      for (int h = m.hf_start[c]; h < m.hf_start[c + 1]; ++h) {
        int j = m.hf_nb[h], f = m.hf_face[h];
        // boundary face: face value = the boundary state (difference weight n A / V)
        double s = j < 0 ? m.fA[f] / m.vol[c] : (j > c ? 0.5 : -0.5) * m.fA[f] / m.vol[c];
        for (int d = 0; d < 3; ++d) m.hf_w[3 * h + d] = s * m.fn[3 * f + d];
      }
    return;
  }
  // Weighted least squares (weights 1/|dx|^2) over the vertex-neighbour stencil plus, for
  // boundary cells, the centroids of the cell's boundary faces (their value is the first-order
  // boundary state computed in Solver::residual). Stored: the inverse of the 3x3 normal matrix
  // (6 per cell) and the stencil weights 1/|dx_j|^2 as float: the gradient loop then needs no
  // division (15 % of the residual). The normal matrix is built from the same rounded weights, so
  // the gradient stays exact for linear fields.
  std::vector<double>().swap(m.hf_w);
  m.ls_inv.assign(6 * (size_t)ne, 0.0);
  m.st_w.assign(m.st_nb.size(), 0.0f);
  for (int c = 0; c < ne; ++c) {
    double M[6] = {0, 0, 0, 0, 0, 0};  // xx xy xz yy yz zz
    const double* xi = &m.xc[3 * c];
    auto add = [&](const double* dx, double w) {
      M[0] += w * dx[0] * dx[0]; M[1] += w * dx[0] * dx[1]; M[2] += w * dx[0] * dx[2];
      M[3] += w * dx[1] * dx[1]; M[4] += w * dx[1] * dx[2]; M[5] += w * dx[2] * dx[2];
    };
    for (int s = m.st_start[c]; s < m.st_start[c + 1]; ++s) {
      int j = m.st_nb[s];
      double dx[3] = {m.xc[3 * j] - xi[0], m.xc[3 * j + 1] - xi[1], m.xc[3 * j + 2] - xi[2]};
      m.st_w[s] = (float)(1.0 / (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]));
      add(dx, (double)m.st_w[s]);
    }
    for (int h = m.hf_start[c]; h < m.hf_start[c + 1]; ++h)
      if (m.hf_nb[h] < 0) {
        const double* dx = &m.hf_dx[3 * h];
        double r2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
        add(dx, r2 > 0 ? 1.0 / r2 : 0.0);
      }
    double a = M[0], b = M[1], cc = M[2], d = M[3], e = M[4], f = M[5];
    double i00 = d * f - e * e, i01 = cc * e - b * f, i02 = b * e - cc * d;
    double i11 = a * f - cc * cc, i12 = b * cc - a * e, i22 = a * d - b * b;
    double det = a * i00 + b * i01 + cc * i02;
    double tr = (a + d + f) / 3.0;
    if (!(det > 1e-10 * tr * tr * tr)) continue;  // degenerate stencil: first order in this cell
    double inv = 1.0 / det;
    double* o = &m.ls_inv[6 * (size_t)c];
    o[0] = i00 * inv; o[1] = i01 * inv; o[2] = i02 * inv; o[3] = i11 * inv; o[4] = i12 * inv; o[5] = i22 * inv;
  }
}

void set_marker_bcs(Mesh& m, const Config& cfg) {
  std::vector<int> mbc(m.marker_names.size(), -1);
  for (size_t k = 0; k < m.marker_names.size(); ++k) {
    auto it = cfg.bc.find(m.marker_names[k]);
    if (it == cfg.bc.end())
      throw FoscError(2, "config key 'bc." + m.marker_names[k] + "' is missing (every mesh marker needs a boundary condition)");
    const std::string& s = it->second;
    mbc[k] = s == "wall" ? BC_WALL : s == "symmetry" ? BC_SYMMETRY : s == "farfield" ? BC_FARFIELD : BC_OUTFLOW;
  }
  for (auto& kv : cfg.bc)
    if (std::find(m.marker_names.begin(), m.marker_names.end(), kv.first) == m.marker_names.end())
      throw FoscError(2, "config key 'bc." + kv.first + "': the mesh has no marker '" + kv.first + "'");
  for (int b = 0; b < m.nbface; ++b) m.btype[b] = mbc[m.bmarker[b]];
}
