#include "wingswarm/core/kkt_ldl.hpp"

#include <coin/HSLLoader.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <mutex>
#include <vector>

namespace wingswarm::core::kkt_ldl {
namespace {

// Levels are merged into blocks of at least this many variables (fewer, larger fronts; the block
// structure stays tridiagonal because only neighbouring levels share entries).
constexpr int kMinBlock = 8;
// Dense rows set aside as the border: more neighbours than this fraction of N (and than
// kBorderMinDegree), at most kMaxBorder of them (in our NLP: the free time step h).
constexpr int kBorderMinDegree = 64;
constexpr int kBorderDivisor = 4;
constexpr int kMaxBorder = 8;
// Bunch and Kaufman's constant, for the final front when no pivot passes the threshold test.
const double kAlpha = (1.0 + std::sqrt(17.0)) / 8.0;

// Entry e's 0-based row and column; false if either is out of range.
bool entry(int e, int n, const int* irn, const int* icn, int* i, int* j) {
  *i = irn[e] - 1;
  *j = icn[e] - 1;
  return *i >= 0 && *i < n && *j >= 0 && *j < n;
}

// Symmetric adjacency (0-based, no diagonal, no duplicates) in compressed rows.
struct Graph {
  std::vector<int> start;
  std::vector<int> adj;
  int degree(int i) const { return start[i + 1] - start[i]; }
};

// Returns the number of entries with an index out of range (ignored).
int build_graph(int n, int nz, const int* irn, const int* icn, Graph* g) {
  std::vector<int>& start = g->start;
  start.assign(static_cast<std::size_t>(n) + 1, 0);
  int bad = 0;
  int i = 0;
  int j = 0;
  for (int e = 0; e < nz; ++e) {
    if (!entry(e, n, irn, icn, &i, &j)) {
      ++bad;
      continue;
    }
    if (i == j) continue;
    ++start[i + 1];
    ++start[j + 1];
  }
  for (int r = 0; r < n; ++r) start[r + 1] += start[r];
  std::vector<int> fill(start.begin(), start.end() - 1);
  g->adj.assign(static_cast<std::size_t>(start[n]), 0);
  for (int e = 0; e < nz; ++e) {
    if (!entry(e, n, irn, icn, &i, &j) || i == j) continue;
    g->adj[fill[i]++] = j;
    g->adj[fill[j]++] = i;
  }
  // Sort and drop duplicates row by row, compacting in place (the write position never passes the
  // read position).
  int w = 0;
  for (int r = 0; r < n; ++r) {
    const auto b = g->adj.begin() + start[r];
    const auto e = g->adj.begin() + start[r + 1];
    std::sort(b, e);
    const auto u = std::unique(b, e);
    start[r] = w;
    for (auto it = b; it != u; ++it) g->adj[w++] = *it;
  }
  start[n] = w;
  g->adj.resize(static_cast<std::size_t>(w));
  return bad;
}

// Breadth-first levels from root over the nodes not excluded: order gets the nodes level by level,
// level_start the offsets of the levels (with a final sentinel).
void bfs(const Graph& g, int root, const std::vector<char>& excluded, std::vector<int>* stamp,
         int tag, std::vector<int>* order, std::vector<int>* level_start) {
  order->clear();
  level_start->assign(1, 0);
  order->push_back(root);
  (*stamp)[root] = tag;
  std::size_t begin = 0;
  for (;;) {
    const std::size_t end = order->size();
    for (std::size_t q = begin; q < end; ++q) {
      const int v = (*order)[q];
      for (int k = g.start[v]; k < g.start[v + 1]; ++k) {
        const int w = g.adj[k];
        if (excluded[w] || (*stamp)[w] == tag) continue;
        (*stamp)[w] = tag;
        order->push_back(w);
      }
    }
    if (order->size() == end) break;
    level_start->push_back(static_cast<int>(end));
    begin = end;
  }
  level_start->push_back(static_cast<int>(order->size()));
}

// Which step of the factorization assembles each entry: a function of the structure (irn, icn)
// and the analysis (ikeep, nsteps) alone, which Ipopt keeps for all the factorizations of a solve.
// Made once and kept (per thread) for the last structure seen; a structure is the same when every
// index is (compared in full, so that a structure written over another's memory is never taken
// for it).
class AssemblyPlan {
 public:
  bool made_for(int n, int nz, int nblocks, const int* irn, const int* icn,
                const int* ikeep) const {
    return valid_ && n == n_ && nz == nz_ && nblocks == nblocks_ && same(irn_, irn, nz) &&
           same(icn_, icn, nz) && same(ikeep_, ikeep, 3 * n);
  }

  // Makes the plan; returns 0, or (for MA27's INFO(2) with INFO(1) = -6) the 1-based position
  // whose variable, block number or position is out of range or out of order, or the 1-based
  // index of the first entry that joins blocks the analysis did not put side by side. Then
  // nothing is kept.
  int make(int n, int nz, int nblocks, const int* irn, const int* icn, const int* ikeep);

  std::vector<int> block_start;   // positions of each block, the border after the last
  std::vector<int> bucket_start;  // entries of each step in bucket[bucket_start[st], ...)
  std::vector<int> bucket;
  int bad = 0;  // entries with an index out of range (ignored)

 private:
  static bool same(const std::vector<int>& kept, const int* v, int count) {
    return static_cast<int>(kept.size()) == count &&
           (count == 0 ||
            std::memcmp(kept.data(), v, sizeof(int) * static_cast<std::size_t>(count)) == 0);
  }
  bool valid_ = false;
  int n_ = 0, nz_ = 0, nblocks_ = 0;
  std::vector<int> irn_, icn_, ikeep_;
};

int AssemblyPlan::make(int n, int nz, int nblocks, const int* irn, const int* icn,
                       const int* ikeep) {
  valid_ = false;
  const int* block_at = ikeep + n;
  const int* position = ikeep + 2 * n;
  // Block ranges of positions; the border after the last block.
  block_start.assign(static_cast<std::size_t>(nblocks) + 1, n);
  for (int p = n - 1; p >= 0; --p) {
    const int b = block_at[p];
    if (b < 0 || b > nblocks || (p + 1 < n && block_at[p + 1] < b) || ikeep[p] < 0 ||
        ikeep[p] >= n || position[p] < 0 || position[p] >= n) {
      return p + 1;
    }
    block_start[b] = p;
  }
  for (int b = nblocks - 1; b >= 0; --b) {
    block_start[b] = std::min(block_start[b], block_start[b + 1]);
  }
  auto block_of = [&](int node) { return block_at[position[node]]; };
  // The step at which a variable enters a front: block 0, block 1 and the border at step 0, block
  // j + 1 at step j. An entry is assembled when its second variable enters.
  auto enters = [&](int b) { return b >= nblocks ? 0 : std::max(0, b - 1); };

  const int steps = nblocks;
  std::vector<int> entry_step(static_cast<std::size_t>(nz), -1);
  bucket_start.assign(static_cast<std::size_t>(steps) + 1, 0);
  bad = 0;
  for (int e = 0; e < nz; ++e) {
    int i = 0;
    int j = 0;
    if (!entry(e, n, irn, icn, &i, &j)) {
      ++bad;
      continue;
    }
    const int bi = block_of(i);
    const int bj = block_of(j);
    if (bi < nblocks && bj < nblocks && std::abs(bi - bj) > 1) return e + 1;
    const int st = std::max(enters(bi), enters(bj));
    entry_step[e] = st;
    ++bucket_start[st + 1];
  }
  for (int st = 0; st < steps; ++st) bucket_start[st + 1] += bucket_start[st];
  bucket.assign(static_cast<std::size_t>(bucket_start[steps]), 0);
  std::vector<int> fill(bucket_start.begin(), bucket_start.end() - 1);
  for (int e = 0; e < nz; ++e) {
    if (entry_step[e] >= 0) bucket[fill[entry_step[e]]++] = e;
  }
  n_ = n;
  nz_ = nz;
  nblocks_ = nblocks;
  irn_.assign(irn, irn + nz);
  icn_.assign(icn, icn + nz);
  ikeep_.assign(ikeep, ikeep + 3 * static_cast<std::size_t>(n));
  valid_ = true;
  return 0;
}

// Thread-local working memory of the factorization and the solve.
struct Scratch {
  AssemblyPlan plan;
  std::vector<int> idx, new_idx, types, step_offset;
  std::vector<double> front, next_front, l1, l2, y, inv, coefficients, dinv;
  std::vector<const double*> terms;
  std::vector<int> out_int;
  std::vector<double> out_double;
};

Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

// The inner loops, compiled for AVX2 where the processor has it (selected at load time). They are
// element-wise (or a maximum), and the file is compiled without contraction into fused
// multiply-adds, so both versions give the same bits. Not under ThreadSanitizer: its
// instrumented load-time selector runs before the sanitizer is up and crashes the process.
#if defined(__SANITIZE_THREAD__)
#define WINGSWARM_KERNEL
#else
#define WINGSWARM_KERNEL __attribute__((target_clones("avx2", "default")))
#endif
WINGSWARM_KERNEL void sub_scaled(double* y, const double* x, double a, int n) {
  for (int i = 0; i < n; ++i) y[i] -= a * x[i];
}

WINGSWARM_KERNEL void sub_scaled2(double* y, const double* x1, double a1, const double* x2,
                                   double a2, int n) {
  for (int i = 0; i < n; ++i) y[i] -= a1 * x1[i] + a2 * x2[i];
}

// y -= sum over s (in order) of c[s] x[s], eight rows at a time held in registers: per entry
// the same sequence of subtractions as sub_scaled once per term.
WINGSWARM_KERNEL void sub_products(double* y, int n, const double* const* x, const double* c,
                                    int terms) {
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    double acc[8];
    for (int q = 0; q < 8; ++q) acc[q] = y[i + q];
    for (int t = 0; t < terms; ++t) {
      const double ct = c[t];
      const double* xt = x[t] + i;
      for (int q = 0; q < 8; ++q) acc[q] -= ct * xt[q];
    }
    for (int q = 0; q < 8; ++q) y[i + q] = acc[q];
  }
  for (; i < n; ++i) {
    double acc = y[i];
    for (int t = 0; t < terms; ++t) acc -= c[t] * x[t][i];
    y[i] = acc;
  }
}

// y_q -= a[q] x for four columns q at once, x loaded once per row: per entry the one
// subtraction of sub_scaled.
WINGSWARM_KERNEL void sub_scaled4(double* __restrict y0, double* __restrict y1,
                                   double* __restrict y2, double* __restrict y3,
                                   const double* __restrict x, const double* a, int n) {
  const double a0 = a[0], a1 = a[1], a2 = a[2], a3 = a[3];
  for (int i = 0; i < n; ++i) {
    const double xi = x[i];
    y0[i] -= a0 * xi;
    y1[i] -= a1 * xi;
    y2[i] -= a2 * xi;
    y3[i] -= a3 * xi;
  }
}

// Four doubles in a vector register (two under SSE2), loaded from and stored to any address;
// element-wise arithmetic on them is that of the doubles, bit for bit.
typedef double V4 __attribute__((vector_size(32), aligned(8), may_alias));

// sub_products for four columns q at once over the same rows, each x[t] loaded once for all
// four: y_q -= sum over t (in order) of c[4 t + q] x[t]. A zero coefficient leaves an entry as it
// was (a Schur-complement entry is never -0: it starts as +0 or a sum and only ever has products
// subtracted), so the terms may be the union of the four columns' own.
WINGSWARM_KERNEL void sub_products4(double* const* y, int n, const double* const* x,
                                     const double* c, int terms) {
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    V4 a0 = *reinterpret_cast<const V4*>(y[0] + i), b0 = *reinterpret_cast<const V4*>(y[0] + i + 4);
    V4 a1 = *reinterpret_cast<const V4*>(y[1] + i), b1 = *reinterpret_cast<const V4*>(y[1] + i + 4);
    V4 a2 = *reinterpret_cast<const V4*>(y[2] + i), b2 = *reinterpret_cast<const V4*>(y[2] + i + 4);
    V4 a3 = *reinterpret_cast<const V4*>(y[3] + i), b3 = *reinterpret_cast<const V4*>(y[3] + i + 4);
    for (int t = 0; t < terms; ++t) {
      const V4 xa = *reinterpret_cast<const V4*>(x[t] + i);
      const V4 xb = *reinterpret_cast<const V4*>(x[t] + i + 4);
      const double* ct = c + 4 * t;
      a0 -= ct[0] * xa;
      b0 -= ct[0] * xb;
      a1 -= ct[1] * xa;
      b1 -= ct[1] * xb;
      a2 -= ct[2] * xa;
      b2 -= ct[2] * xb;
      a3 -= ct[3] * xa;
      b3 -= ct[3] * xb;
    }
    *reinterpret_cast<V4*>(y[0] + i) = a0;
    *reinterpret_cast<V4*>(y[0] + i + 4) = b0;
    *reinterpret_cast<V4*>(y[1] + i) = a1;
    *reinterpret_cast<V4*>(y[1] + i + 4) = b1;
    *reinterpret_cast<V4*>(y[2] + i) = a2;
    *reinterpret_cast<V4*>(y[2] + i + 4) = b2;
    *reinterpret_cast<V4*>(y[3] + i) = a3;
    *reinterpret_cast<V4*>(y[3] + i + 4) = b3;
  }
  for (; i < n; ++i) {
    for (int q = 0; q < 4; ++q) {
      double acc = y[q][i];
      for (int t = 0; t < terms; ++t) acc -= c[4 * t + q] * x[t][i];
      y[q][i] = acc;
    }
  }
}

WINGSWARM_KERNEL double abs_max(const double* x, int n) {
  double m = 0.0;
  for (int i = 0; i < n; ++i) m = std::max(m, std::abs(x[i]));
  return m;
}

// A dense symmetric front of order f, column-major, lower triangle used.
class Front {
 public:
  Front(double* data, int f, int* idx, int* pos) : d_(data), f_(f), idx_(idx), pos_(pos) {}
  double& at(int i, int k) { return d_[i + static_cast<std::size_t>(k) * f_]; }  // i >= k
  double sym(int i, int k) { return i >= k ? at(i, k) : at(k, i); }

  // Symmetric interchange of positions a < b (rows and columns, the computed L rows included).
  void swap(int a, int b) {
    if (a == b) return;
    if (a > b) std::swap(a, b);
    for (int c = 0; c < a; ++c) std::swap(at(a, c), at(b, c));
    std::swap(at(a, a), at(b, b));
    for (int i = a + 1; i < b; ++i) std::swap(at(i, a), at(b, i));
    for (int i = b + 1; i < f_; ++i) std::swap(at(i, a), at(i, b));
    std::swap(idx_[a], idx_[b]);
    pos_[idx_[a]] = a;
    pos_[idx_[b]] = b;
  }

  // Largest |entry| of column k over rows from `first` on, other than k.
  double column_max(int k, int first) {
    double m = column_max_above(k, first);
    if (k + 1 < f_) m = std::max(m, abs_max(&at(k + 1, k), f_ - k - 1));
    return m;
  }
  // The same over rows [first, k) only (stored in row k: a strided scan).
  double column_max_above(int k, int first) {
    double m = 0.0;
    for (int i = first; i < k; ++i) m = std::max(m, std::abs(at(k, i)));
    return m;
  }

  // Largest |entry| of column k over rows from `first` on, other than k; *arg gets its row.
  double column_max(int k, int first, int* arg) {
    double m = 0.0;
    int a = -1;
    for (int i = first; i < f_; ++i) {
      if (i == k) continue;
      const double v = std::abs(sym(i, k));
      if (v > m) {
        m = v;
        a = i;
      }
    }
    *arg = a;
    return m;
  }

  // Eliminates the 1x1 pivot at position k for the columns before `cols` (f: all): they get
  // their Schur complement updates and column k its L entries in their rows. The rest waits for
  // update_trailing(). Returns 1 / d.
  // Columns are updated four at a time where they can be (the rows all four share at once).
  double pivot1(int k, int cols) {
    const double inv = 1.0 / at(k, k);
    int group[4];
    double l[4];
    int g = 0;
    for (int j = k + 1; j < cols; ++j) {
      const double ljk = at(j, k) * inv;
      if (ljk == 0.0) continue;
      group[g] = j;
      l[g] = ljk;
      if (++g < 4) continue;
      g = 0;
      const int j3 = group[3];
      for (int q = 0; q < 3; ++q) {
        sub_scaled(&at(group[q], group[q]), &at(group[q], k), l[q], j3 - group[q]);
      }
      sub_scaled4(&at(j3, group[0]), &at(j3, group[1]), &at(j3, group[2]), &at(j3, j3), &at(j3, k),
                  l, f_ - j3);
    }
    for (int q = 0; q < g; ++q) {
      sub_scaled(&at(group[q], group[q]), &at(group[q], k), l[q], f_ - group[q]);
    }
    for (int j = k + 1; j < cols; ++j) at(j, k) *= inv;
    return inv;
  }

  // After 1x1 pivots at positions [0, p) with inverses inv, made by pivot1(k, cols): the columns
  // [cols, f) get the updates of all p pivots, in pivot order (so every entry sees the same
  // operations as with pivot1(k, f)), then the pivots' columns their L entries in those rows.
  // Four columns at a time share the loads of the pivots' columns below the fourth's diagonal.
  void update_trailing(int p, int cols, const double* inv, std::vector<const double*>* x,
                       std::vector<double>* c) {
    int j = cols;
    for (; j + 4 <= f_; j += 4) {
      x->clear();
      c->clear();
      for (int t = 0; t < p; ++t) {
        double lq[4];
        bool any = false;
        for (int q = 0; q < 4; ++q) {
          lq[q] = at(j + q, t) * inv[t];
          any = any || lq[q] != 0.0;
        }
        if (!any) continue;
        x->push_back(&at(0, t));
        c->insert(c->end(), lq, lq + 4);
      }
      const int terms = static_cast<int>(x->size());
      // The rows above the fourth column's diagonal, entry by entry.
      for (int q = 0; q < 3; ++q) {
        for (int i = j + q; i < j + 3; ++i) {
          double acc = at(i, j + q);
          for (int t = 0; t < terms; ++t) acc -= (*c)[4 * t + q] * (*x)[t][i];
          at(i, j + q) = acc;
        }
      }
      for (int t = 0; t < terms; ++t) (*x)[t] += j + 3;
      double* y[4] = {&at(j + 3, j), &at(j + 3, j + 1), &at(j + 3, j + 2), &at(j + 3, j + 3)};
      sub_products4(y, f_ - j - 3, x->data(), c->data(), terms);
    }
    for (; j < f_; ++j) {
      x->clear();
      c->clear();
      for (int t = 0; t < p; ++t) {
        const double ljt = at(j, t) * inv[t];
        if (ljt == 0.0) continue;
        x->push_back(&at(j, t));
        c->push_back(ljt);
      }
      sub_products(&at(j, j), f_ - j, x->data(), c->data(), static_cast<int>(c->size()));
    }
    for (int t = 0; t < p; ++t) {
      for (int i = cols; i < f_; ++i) at(i, t) *= inv[t];
    }
  }

  // Eliminates the 2x2 pivot at positions k, k + 1; writes the pivot's inverse to inv[3]
  // (11, 21, 22). l1, l2: scratch of size f.
  void pivot2(int k, double* inv, std::vector<double>* l1, std::vector<double>* l2) {
    const double a = at(k, k);
    const double b = at(k + 1, k);
    const double c = at(k + 1, k + 1);
    const double det = a * c - b * b;
    inv[0] = c / det;
    inv[1] = -b / det;
    inv[2] = a / det;
    for (int i = k + 2; i < f_; ++i) {
      const double w1 = at(i, k);
      const double w2 = at(i, k + 1);
      (*l1)[i] = w1 * inv[0] + w2 * inv[1];
      (*l2)[i] = w1 * inv[1] + w2 * inv[2];
    }
    for (int j = k + 2; j < f_; ++j) {
      const double p1 = (*l1)[j];
      const double p2 = (*l2)[j];
      if (p1 == 0.0 && p2 == 0.0) continue;
      sub_scaled2(&at(j, j), &at(j, k), p1, &at(j, k + 1), p2, f_ - j);
    }
    for (int i = k + 2; i < f_; ++i) {
      at(i, k) = (*l1)[i];
      at(i, k + 1) = (*l2)[i];
    }
  }

 private:
  double* d_;
  int f_;
  int* idx_;
  int* pos_;
};

struct Elimination {
  int pivots = 0;
  int negative = 0;
  bool singular = false;
};

// Eliminates 1x1 pivots among the fully summed positions [0, fully_summed) of a front of order f
// under the threshold u (|d| >= u max|column|, the column over the whole front). With `final`,
// every position is fully summed and the pivots that fail the test are taken by Bunch and
// Kaufman's rule instead, with 1x1 and 2x2 pivots (stable for a front with nothing left to delay
// into).
// s.types gets 1 for a 1x1 pivot, 2 and 0 for the two columns of a 2x2; s.dinv three numbers per
// column.
Elimination eliminate(Front& fr, int f, int fully_summed, double u, bool final, Scratch& s) {
  Elimination out;
  int next = 0;
  const int cols = final ? f : fully_summed;  // columns updated pivot by pivot
  s.inv.clear();
  auto take1 = [&](int k) {
    fr.swap(next, k);
    const double d = fr.at(next, next);
    const double inv = fr.pivot1(next, cols);
    s.inv.push_back(inv);
    s.types.push_back(1);
    s.dinv.insert(s.dinv.end(), {inv, 0.0, 0.0});
    if (d < 0.0) ++out.negative;
    ++next;
  };
  auto take2 = [&](int k, int r) {
    const int lo = std::min(k, r);
    const int hi = std::max(k, r);
    fr.swap(next, lo);
    fr.swap(next + 1, hi);
    const double a = fr.at(next, next);
    const double det = a * fr.at(next + 1, next + 1) - fr.at(next + 1, next) * fr.at(next + 1, next);
    double inv[3];
    fr.pivot2(next, inv, &s.l1, &s.l2);
    s.types.push_back(2);
    s.types.push_back(0);
    s.dinv.insert(s.dinv.end(), {inv[0], inv[1], inv[2], 0.0, 0.0, 0.0});
    if (det < 0.0) {
      out.negative += 1;
    } else if (a < 0.0) {
      out.negative += 2;
    }
    next += 2;
  };

  // Passes of 1x1 pivots (a zero diagonal is skipped at once) until one finds none: the rest is
  // delayed into the next front, where more of their neighbours are fully summed (in a KKT
  // matrix, a multiplier's diagonal fills in once its primal neighbours are eliminated). 2x2
  // pivots are left to the last front: testing them in every front cost more than the delays.
  while (next < fully_summed) {
    bool progress = false;
    for (int k = next; k < fully_summed; ++k) {
      const double akk = fr.at(k, k);
      if (akk == 0.0) continue;
      // The rows below k first (contiguous): if they already fail the test, the rows above
      // (other candidates, a strided scan) cannot make it pass.
      const double below = fr.column_max(k, k);
      if (!(std::abs(akk) >= u * below)) continue;
      const double gamma = std::max(below, fr.column_max_above(k, next));
      if (std::abs(akk) >= u * gamma) {
        take1(k);  // the candidate that was at `next` moves to k; it is retried in the next pass
        progress = true;
      }
    }
    if (!progress) break;
  }
  if (!final) {
    fr.update_trailing(next, cols, s.inv.data(), &s.terms, &s.coefficients);
    out.pivots = next;
    return out;
  }
  // The last front: Bunch and Kaufman's partial pivoting for whatever failed the threshold test.
  while (next < f) {
    const int k = next;
    int r = -1;
    const double lambda = fr.column_max(k, next, &r);
    const double akk = std::abs(fr.at(k, k));
    if (lambda == 0.0) {
      if (akk == 0.0) {
        out.singular = true;
        break;
      }
      take1(k);
      continue;
    }
    if (akk >= kAlpha * lambda) {
      take1(k);
      continue;
    }
    int r2 = -1;
    const double sigma = fr.column_max(r, next, &r2);
    if (akk * sigma >= kAlpha * lambda * lambda) {
      take1(k);
    } else if (std::abs(fr.at(r, r)) >= kAlpha * sigma) {
      take1(r);
    } else {
      const double det = fr.at(k, k) * fr.at(r, r) - fr.sym(r, k) * fr.sym(r, k);
      if (det == 0.0 || !std::isfinite(det)) {
        out.singular = true;
        break;
      }
      take2(k, r);
    }
  }
  out.pivots = next;
  return out;
}

int clamp_size(long long v) { return v > INT_MAX / 2 ? INT_MAX / 2 : static_cast<int>(v); }

}  // namespace

void initialize(int* icntl, double* cntl) {
  for (int i = 0; i < 30; ++i) icntl[i] = 0;
  for (int i = 0; i < 5; ++i) cntl[i] = 0.0;
  cntl[0] = 0.01;
}

void analyse(int* n_in, int* nz_in, const int* irn, const int* icn, int* /*iw*/, int* /*liw*/,
             int* ikeep, int* /*iw1*/, int* nsteps, int* iflag, int* /*icntl*/, double* /*cntl*/,
             int* info, double* ops) {
  for (int i = 0; i < 20; ++i) info[i] = 0;
  *ops = 0.0;
  const int n = *n_in;
  const int nz = *nz_in;
  if (n < 1) {
    info[0] = *iflag = -1;
    info[1] = n;
    return;
  }
  if (nz < 0) {
    info[0] = *iflag = -2;
    info[1] = nz;
    return;
  }
  Graph g;
  const int bad = build_graph(n, nz, irn, icn, &g);

  // The border: the densest rows, if they are much denser than the rest.
  std::vector<char> excluded(static_cast<std::size_t>(n), 0);
  std::vector<int> border;
  const int dense = std::max(kBorderMinDegree, n / kBorderDivisor);
  for (int i = 0; i < n; ++i) {
    if (g.degree(i) > dense) border.push_back(i);
  }
  std::sort(border.begin(), border.end(),
            [&](int a, int b) { return g.degree(a) != g.degree(b) ? g.degree(a) > g.degree(b) : a < b; });
  if (static_cast<int>(border.size()) > kMaxBorder) border.resize(kMaxBorder);
  std::sort(border.begin(), border.end());
  for (int b : border) excluded[b] = 1;

  // Levels of each connected component from a pseudo-peripheral node (George and Liu), merged into
  // blocks.
  std::vector<int> perm;
  std::vector<int> block_of_position;
  perm.reserve(static_cast<std::size_t>(n));
  block_of_position.reserve(static_cast<std::size_t>(n));
  std::vector<int> stamp(static_cast<std::size_t>(n), 0);
  std::vector<char> placed(static_cast<std::size_t>(n), 0);
  std::vector<int> order, levels, trial_order, trial_levels;
  int tag = 0;
  int block = 0;
  int fill = 0;
  for (int s0 = 0; s0 < n; ++s0) {
    if (placed[s0] || excluded[s0]) continue;
    bfs(g, s0, excluded, &stamp, ++tag, &order, &levels);
    for (int attempt = 0; attempt < 8; ++attempt) {
      const int depth = static_cast<int>(levels.size()) - 1;
      int best = -1;
      for (int q = levels[depth - 1]; q < levels[depth]; ++q) {
        if (best < 0 || g.degree(order[q]) < g.degree(best)) best = order[q];
      }
      bfs(g, best, excluded, &stamp, ++tag, &trial_order, &trial_levels);
      if (static_cast<int>(trial_levels.size()) - 1 <= depth) break;
      order.swap(trial_order);
      levels.swap(trial_levels);
    }
    const int depth = static_cast<int>(levels.size()) - 1;
    for (int l = 0; l < depth; ++l) {
      for (int q = levels[l]; q < levels[l + 1]; ++q) {
        perm.push_back(order[q]);
        placed[order[q]] = 1;
        block_of_position.push_back(block);
      }
      fill += levels[l + 1] - levels[l];
      if (fill >= kMinBlock) {
        ++block;
        fill = 0;
      }
    }
  }
  if (fill > 0) ++block;
  if (block == 0) {
    // Nothing but border rows: factorize them as one block.
    for (int b : border) {
      perm.push_back(b);
      block_of_position.push_back(0);
    }
    border.clear();
    block = 1;
  }
  const int nblocks = block;
  for (int b : border) {
    perm.push_back(b);
    block_of_position.push_back(nblocks);
  }
  for (int p = 0; p < n; ++p) {
    ikeep[p] = perm[p];
    ikeep[n + p] = block_of_position[p];
    ikeep[2 * n + perm[p]] = p;
  }
  *nsteps = nblocks;

  // Sizes without delayed pivots; delays can need more (the factorization then asks for it).
  std::vector<int> size(static_cast<std::size_t>(nblocks), 0);
  for (int p = 0; p < n; ++p) {
    if (block_of_position[p] < nblocks) ++size[block_of_position[p]];
  }
  const long long nb = static_cast<long long>(border.size());
  long long doubles = 0;
  long long ints = 2;
  double flops = 0.0;
  for (int j = 0; j < nblocks; ++j) {
    const bool last = j == nblocks - 1;
    const long long p = size[j] + (last ? nb : 0);
    const long long f = size[j] + (last ? nb : size[j + 1] + nb);
    doubles += p * (3 + f);
    ints += 2 + f + p;
    flops += static_cast<double>(p) * static_cast<double>(f) * static_cast<double>(f);
  }
  info[4] = clamp_size(doubles + doubles / 4 + 16);
  info[5] = clamp_size(ints + ints / 4 + 16);
  info[0] = *iflag = bad > 0 ? 1 : 0;
  info[1] = bad;
  *ops = flops;
}

void factorize(int* n_in, int* nz_in, const int* irn, const int* icn, double* a, int* la, int* iw,
               int* liw, int* ikeep, int* nsteps, int* maxfrt, int* iw1, int* /*icntl*/,
               double* cntl, int* info) {
  for (int i = 0; i < 20; ++i) info[i] = 0;
  const int n = *n_in;
  const int nz = *nz_in;
  const int nblocks = *nsteps;
  *maxfrt = n;
  if (n < 1) {
    info[0] = -1;
    info[1] = n;
    return;
  }
  if (nz < 0) {
    info[0] = -2;
    info[1] = nz;
    return;
  }
  if (nblocks < 1 || nblocks > n) {  // not what analyse() returned
    info[0] = -6;
    info[1] = nblocks;
    return;
  }
  const int* perm = ikeep;
  Scratch& s = scratch();
  AssemblyPlan& plan = s.plan;
  if (!plan.made_for(n, nz, nblocks, irn, icn, ikeep)) {
    const int error_at = plan.make(n, nz, nblocks, irn, icn, ikeep);
    if (error_at > 0) {
      info[0] = -6;  // not the analysed structure
      info[1] = error_at;
      return;
    }
  }
  const std::vector<int>& block_start = plan.block_start;
  const int nb = n - block_start[nblocks];
  const int steps = nblocks;
  const int bad = plan.bad;
  double u = cntl[0];
  if (!(u > 0.0)) u = 0.0;
  if (u > 0.5) u = 0.5;

  int* pos = iw1;  // node -> position in the current front (IW1 has 2N entries)
  s.out_int.assign(2, 0);
  s.out_double.clear();
  s.idx.clear();
  int f_old = 0;
  int p_old = 0;
  int negative = 0;
  int rank = 0;
  bool singular = false;
  for (int j = 0; j < steps; ++j) {
    const bool last = j == steps - 1;
    // New front: [carried | block j + 1 | border].
    s.new_idx.clear();
    if (j == 0) {
      for (int p = block_start[0]; p < block_start[1]; ++p) s.new_idx.push_back(perm[p]);
    } else {
      for (int q = p_old; q < f_old - nb; ++q) s.new_idx.push_back(s.idx[q]);
    }
    const int c = static_cast<int>(s.new_idx.size());
    if (!last) {
      for (int p = block_start[j + 1]; p < block_start[j + 2]; ++p) s.new_idx.push_back(perm[p]);
    }
    const int m = static_cast<int>(s.new_idx.size()) - c;
    if (j == 0) {
      for (int p = block_start[nblocks]; p < n; ++p) s.new_idx.push_back(perm[p]);
    } else {
      for (int q = f_old - nb; q < f_old; ++q) s.new_idx.push_back(s.idx[q]);
    }
    const int f = static_cast<int>(s.new_idx.size());
    // Only the lower triangle is ever read.
    s.next_front.resize(static_cast<std::size_t>(f) * f);
    for (int k = 0; k < f; ++k) {
      std::fill(s.next_front.begin() + static_cast<std::ptrdiff_t>(k) * f + k,
                s.next_front.begin() + static_cast<std::ptrdiff_t>(k + 1) * f, 0.0);
    }
    if (j > 0) {
      // The Schur complement of the previous front, positions [p_old, f_old).
      auto to_new = [&](int q) { return q < f_old - nb ? q - p_old : c + m + (q - (f_old - nb)); };
      for (int k = p_old; k < f_old; ++k) {
        const int nk = to_new(k);
        for (int i = k; i < f_old; ++i) {
          s.next_front[to_new(i) + static_cast<std::size_t>(nk) * f] =
              s.front[i + static_cast<std::size_t>(k) * f_old];
        }
      }
    }
    s.front.swap(s.next_front);
    s.idx.swap(s.new_idx);
    for (int q = 0; q < f; ++q) pos[s.idx[q]] = q;
    for (int t = plan.bucket_start[j]; t < plan.bucket_start[j + 1]; ++t) {
      const int e = plan.bucket[t];
      const int pi = pos[irn[e] - 1];
      const int pk = pos[icn[e] - 1];
      const int r = std::max(pi, pk);
      const int col = std::min(pi, pk);
      s.front[r + static_cast<std::size_t>(col) * f] += a[e];
    }
    s.types.clear();
    s.dinv.clear();
    Front fr(s.front.data(), f, s.idx.data(), pos);
    s.l1.resize(static_cast<std::size_t>(f));
    s.l2.resize(static_cast<std::size_t>(f));
    const Elimination el = eliminate(fr, f, last ? f : c, u, last, s);
    negative += el.negative;
    rank += el.pivots;
    const int p = el.pivots;
    // Record: f, p, the front's variables in their final order, the pivot types; then D^-1 (three
    // per column) and L's columns below their diagonal.
    s.out_int.push_back(f);
    s.out_int.push_back(p);
    s.out_int.insert(s.out_int.end(), s.idx.begin(), s.idx.end());
    s.out_int.insert(s.out_int.end(), s.types.begin(), s.types.end());
    s.out_double.insert(s.out_double.end(), s.dinv.begin(), s.dinv.end());
    for (int col = 0; col < p; ++col) {
      const double* src = &s.front[static_cast<std::size_t>(col) * f];
      const std::size_t at = s.out_double.size();
      s.out_double.insert(s.out_double.end(), src + col + 1, src + f);
      if (s.types[col] == 2) s.out_double[at] = 0.0;  // the pivot's own off-diagonal is in D
    }
    ++s.out_int[0];
    if (el.singular || (last && p < f)) {
      singular = true;
      break;
    }
    f_old = f;
    p_old = p;
  }
  s.out_int[1] = n;
  info[14] = negative;
  if (singular) {
    info[0] = 3;
    info[1] = rank;
    return;
  }
  const long long need_d = static_cast<long long>(s.out_double.size());
  const long long need_i = static_cast<long long>(s.out_int.size());
  if (need_d > *la) {
    info[0] = -4;
    info[1] = clamp_size(need_d);
    return;
  }
  if (need_i > *liw) {
    info[0] = -3;
    info[1] = clamp_size(need_i);
    return;
  }
  std::memcpy(a, s.out_double.data(), s.out_double.size() * sizeof(double));
  std::memcpy(iw, s.out_int.data(), s.out_int.size() * sizeof(int));
  info[0] = bad > 0 ? 1 : 0;
  info[1] = bad;
}

void solve(int* n_in, double* a, int* /*la*/, int* iw, int* /*liw*/, double* /*w*/,
           int* /*maxfrt*/, double* rhs, int* /*iw1*/, int* /*nsteps*/, int* /*icntl*/,
           double* /*cntl*/) {
  const int n = *n_in;
  if (iw[1] != n) return;  // not a factor of this order (a failed factorization)
  const int steps = iw[0];
  Scratch& s = scratch();
  s.step_offset.assign(2 * static_cast<std::size_t>(steps), 0);
  // Forward: L y = b, step by step in elimination order.
  std::size_t oi = 2;
  std::size_t od = 0;
  for (int st = 0; st < steps; ++st) {
    s.step_offset[2 * st] = static_cast<int>(oi);
    s.step_offset[2 * st + 1] = static_cast<int>(od);
    const int f = iw[oi];
    const int p = iw[oi + 1];
    const int* idx = iw + oi + 2;
    const double* l = a + od + 3 * static_cast<std::size_t>(p);
    // The front's part of the right-hand side, gathered so that the columns apply contiguously.
    s.y.resize(static_cast<std::size_t>(f));
    for (int q = 0; q < f; ++q) s.y[q] = rhs[idx[q]];
    for (int c = 0; c < p; ++c) {
      const double x = s.y[c];
      const int len = f - 1 - c;
      if (x != 0.0) sub_scaled(&s.y[c + 1], l, x, len);
      l += len;
    }
    for (int q = 0; q < f; ++q) rhs[idx[q]] = s.y[q];
    oi += 2 + static_cast<std::size_t>(f) + static_cast<std::size_t>(p);
    od += 3 * static_cast<std::size_t>(p) + static_cast<std::size_t>(p) * (f - 1) -
          static_cast<std::size_t>(p) * (p - 1) / 2;
  }
  // D^-1.
  for (int st = 0; st < steps; ++st) {
    const int* rec = iw + s.step_offset[2 * st];
    const int f = rec[0];
    const int p = rec[1];
    const int* idx = rec + 2;
    const int* types = idx + f;
    const double* d = a + s.step_offset[2 * st + 1];
    for (int c = 0; c < p; ++c) {
      if (types[c] == 1) {
        rhs[idx[c]] *= d[3 * c];
      } else if (types[c] == 2) {
        const double x1 = rhs[idx[c]];
        const double x2 = rhs[idx[c + 1]];
        rhs[idx[c]] = d[3 * c] * x1 + d[3 * c + 1] * x2;
        rhs[idx[c + 1]] = d[3 * c + 1] * x1 + d[3 * c + 2] * x2;
      }
    }
  }
  // Backward: L' x = y, in reverse.
  for (int st = steps - 1; st >= 0; --st) {
    const int* rec = iw + s.step_offset[2 * st];
    const int f = rec[0];
    const int p = rec[1];
    const int* idx = rec + 2;
    const double* l0 = a + s.step_offset[2 * st + 1] + 3 * static_cast<std::size_t>(p);
    s.y.resize(static_cast<std::size_t>(f));
    for (int q = 0; q < f; ++q) s.y[q] = rhs[idx[q]];
    for (int c = p - 1; c >= 0; --c) {
      const double* l = l0 + static_cast<std::size_t>(c) * (f - 1) -
                        static_cast<std::size_t>(c) * (c - 1) / 2;
      const int len = f - 1 - c;
      double sum = 0.0;
      for (int r = 0; r < len; ++r) sum += l[r] * s.y[c + 1 + r];
      s.y[c] -= sum;
    }
    for (int q = 0; q < p; ++q) rhs[idx[q]] = s.y[q];
  }
}

namespace {
extern "C" {
void ma27id_entry(ipfint* icntl, double* cntl) { initialize(icntl, cntl); }
void ma27ad_entry(ipfint* n, ipfint* nz, const ipfint* irn, const ipfint* icn, ipfint* iw,
                  ipfint* liw, ipfint* ikeep, ipfint* iw1, ipfint* nsteps, ipfint* iflag,
                  ipfint* icntl, double* cntl, ipfint* info, double* ops) {
  analyse(n, nz, irn, icn, iw, liw, ikeep, iw1, nsteps, iflag, icntl, cntl, info, ops);
}
void ma27bd_entry(ipfint* n, ipfint* nz, const ipfint* irn, const ipfint* icn, double* a, ipfint* la,
                  ipfint* iw, ipfint* liw, ipfint* ikeep, ipfint* nsteps, ipfint* maxfrt,
                  ipfint* iw1, ipfint* icntl, double* cntl, ipfint* info) {
  factorize(n, nz, irn, icn, a, la, iw, liw, ikeep, nsteps, maxfrt, iw1, icntl, cntl, info);
}
void ma27cd_entry(ipfint* n, double* a, ipfint* la, ipfint* iw, ipfint* liw, double* w,
                  ipfint* maxfrt, double* rhs, ipfint* iw1, ipfint* nsteps, ipfint* icntl,
                  double* cntl) {
  solve(n, a, la, iw, liw, w, maxfrt, rhs, iw1, nsteps, icntl, cntl);
}
}
}  // namespace

void register_with_ipopt() {
  static std::once_flag once;
  std::call_once(once, [] { LSL_setMA27(&ma27ad_entry, &ma27bd_entry, &ma27cd_entry, &ma27id_entry); });
}

}  // namespace wingswarm::core::kkt_ldl
