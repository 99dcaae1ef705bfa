#include "sim/newmark_plant.hpp"

#include <fmt/format.h>
// CHOLMOD's C API, included by path: the sim target does not carry CHOLMOD's include directory
// (Eigen's CholmodSupport would need it, and its solve allocates per call). The library is linked
// through dofc::modal (static, CHOLMOD as a private link dependency).
#include <suitesparse/cholmod.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <vector>

#include "sim/pass_worker.hpp"

// The pass's kernels compiled three times, for AVX-512 (x86-64-v4), AVX2 and baseline x86-64,
// the one the CPU supports picked at load time (GCC target_clones, an ifunc). newmark_plant.cc
// is compiled with -ffp-contract=off: GCC contracts a * b + c into an FMA in C++ by default,
// which only the x86-64-v4 clone could, and it would round differently from the other two.
// Measured on a 2-vCPU AMD EPYC (AVX-512) VM, 100,000-DOF chain: the linear plant loop 11 %
// faster with the x86-64-v4 clone than with AVX2, the cubic one the same within noise.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define DOFC_SIM_KERNEL __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define DOFC_SIM_KERNEL
#endif

namespace dofc::sim {
namespace {

using model::SparseMatrix;

// Non-owning CHOLMOD view of the lower triangle stored in `m` (compressed, sorted).
cholmod_sparse LowerView(SparseMatrix& m) {
  cholmod_sparse s{};
  s.nrow = static_cast<size_t>(m.rows());
  s.ncol = static_cast<size_t>(m.cols());
  s.nzmax = static_cast<size_t>(m.nonZeros());
  s.p = m.outerIndexPtr();
  s.i = m.innerIndexPtr();
  s.nz = nullptr;
  s.x = m.valuePtr();
  s.z = nullptr;
  s.stype = -1;
  s.itype = CHOLMOD_INT;
  s.xtype = CHOLMOD_REAL;
  s.dtype = CHOLMOD_DOUBLE;
  s.sorted = 1;
  s.packed = 1;
  return s;
}

// Non-owning CHOLMOD view of a vector as an N x 1 dense matrix.
cholmod_dense DenseView(Eigen::VectorXd& v) {
  cholmod_dense d{};
  d.nrow = static_cast<size_t>(v.size());
  d.ncol = 1;
  d.nzmax = static_cast<size_t>(v.size());
  d.d = static_cast<size_t>(v.size());
  d.x = v.data();
  d.z = nullptr;
  d.xtype = CHOLMOD_REAL;
  d.dtype = CHOLMOD_DOUBLE;
  return d;
}

// x^T A x over the stored entries of a full (both triangles) sparse matrix; no allocation.
double QuadraticForm(const SparseMatrix& a, const Eigen::VectorXd& x) {
  double sum = 0.0;
  for (Eigen::Index j = 0; j < a.outerSize(); ++j) {
    double column = 0.0;
    for (SparseMatrix::InnerIterator it(a, j); it; ++it) column += it.value() * x(it.index());
    sum += x(j) * column;
  }
  return sum;
}

// Index into the values of compressed `m` of entry (row, col), or -1 if not stored.
int ValueIndex(const SparseMatrix& m, int row, int col) {
  const int* begin = m.innerIndexPtr() + m.outerIndexPtr()[col];
  const int* end = m.innerIndexPtr() + m.outerIndexPtr()[col + 1];
  const int* at = std::lower_bound(begin, end, row);
  if (at == end || *at != row) return -1;
  return static_cast<int>(at - m.innerIndexPtr());
}

void CpuRelax() {
#if defined(__x86_64__)
  __builtin_ia32_pause();
#endif
}

void CheckOption(double value, const char* name) {
  if (!std::isfinite(value) || value < 0.0) {
    throw std::invalid_argument(
        fmt::format("NewmarkPlant: option {} = {} must be finite and >= 0", name, value));
  }
}

// Four doubles in one AVX2 register, or two SSE2 ones (GCC vector extensions: the same lanes and
// the same arithmetic on either ISA).
using Lanes = double __attribute__((vector_size(32)));

// DualColumnSums for kCols columns c_k = m + k ld at once: y and v are loaded once for all of
// them, and each of the 2 kCols sums is kept in four lanes (row i in lane i mod 4), so no add
// waits for the previous one's result (a single accumulator made the sums latency-bound: 3 of
// every 4 cycles waiting on the add). The lanes are added as (l0 + l1) + (l2 + l3).
template <int kCols>
inline void ColumnGroupSums(const double* __restrict m, Eigen::Index ld, Eigen::Index len,
                            const double* __restrict y, const double* __restrict v,
                            double* __restrict q, double* __restrict qd) {
  Lanes s[kCols], sd[kCols];
  for (int k = 0; k < kCols; ++k) s[k] = sd[k] = Lanes{0.0, 0.0, 0.0, 0.0};
  Eigen::Index i = 0;
  for (; i + 4 <= len; i += 4) {
    Lanes yi, vi;
    std::memcpy(&yi, y + i, sizeof yi);
    std::memcpy(&vi, v + i, sizeof vi);
    for (int k = 0; k < kCols; ++k) {
      Lanes c;
      std::memcpy(&c, m + k * ld + i, sizeof c);
      s[k] += c * yi;
      sd[k] += c * vi;
    }
  }
  for (; i < len; ++i) {
    for (int k = 0; k < kCols; ++k) {
      const double c = m[k * ld + i];
      s[k][i % 4] += c * y[i];
      sd[k][i % 4] += c * v[i];
    }
  }
  for (int k = 0; k < kCols; ++k) {
    q[k] += (s[k][0] + s[k][1]) + (s[k][2] + s[k][3]);
    qd[k] += (sd[k][0] + sd[k][1]) + (sd[k][2] + sd[k][3]);
  }
}

// q_j += sum_i c_j[i] y[i] and qd_j += sum_i c_j[i] v[i] over i < len, for the r columns c_j of
// a column-major block with leading dimension ld: columns four at a time (ColumnGroupSums), then
// one at a time. A DOFC_SIM_KERNEL, with the same bits on every ISA.
DOFC_SIM_KERNEL
void DualColumnSums(const double* __restrict m, Eigen::Index ld, Eigen::Index r, Eigen::Index len,
                    const double* __restrict y, const double* __restrict v, double* __restrict q,
                    double* __restrict qd) {
  Eigen::Index j = 0;
  for (; j + 4 <= r; j += 4) ColumnGroupSums<4>(m + j * ld, ld, len, y, v, q + j, qd + j);
  for (; j < r; ++j) ColumnGroupSums<1>(m + j * ld, ld, len, y, v, q + j, qd + j);
}

}  // namespace

// CHOLMOD workspace, the factor of A (or of the Newton tangent) and the reused solve buffers.
struct NewmarkPlant::Cholmod {
  cholmod_common common{};
  cholmod_factor* factor = nullptr;
  cholmod_dense* x = nullptr;  // Solution, owned by CHOLMOD, reused by cholmod_solve2.
  cholmod_dense* y = nullptr;  // Solve workspace.
  cholmod_dense* e = nullptr;  // Solve workspace (supernodal).

  Cholmod() {
    cholmod_start(&common);
    // Always an LL^T factor (as in modal_analysis.cc): a simplicial LDL^T would accept an
    // indefinite matrix. Failures are reported by status, not printed.
    common.final_asis = 0;
    common.final_ll = 1;
    common.print = 0;
    common.error_handler = nullptr;
  }
  ~Cholmod() {
    cholmod_free_dense(&x, &common);
    cholmod_free_dense(&y, &common);
    cholmod_free_dense(&e, &common);
    cholmod_free_factor(&factor, &common);
    cholmod_finish(&common);
  }
  Cholmod(const Cholmod&) = delete;
  Cholmod& operator=(const Cholmod&) = delete;

  bool Analyze(SparseMatrix& lower) {
    cholmod_sparse a = LowerView(lower);
    factor = cholmod_analyze(&a, &common);
    return factor != nullptr && common.status == CHOLMOD_OK;
  }
  bool Factorize(SparseMatrix& lower) {
    cholmod_sparse a = LowerView(lower);
    const int ok = cholmod_factorize(&a, factor, &common);
    return ok != 0 && common.status == CHOLMOD_OK;
  }
  // x = A^{-1} b into the CHOLMOD-owned buffer `x` (allocated on the first call only).
  bool Solve(Eigen::VectorXd& b) {
    // cholmod_solve2 reuses X, Y and E only when their shapes equal what it asks for, but the
    // simplicial solver leaves Y shaped for the columns it last processed (1 x n of a 4 x n
    // buffer), so every call would free and reallocate Y. Restore the shapes it allocates
    // (CHOLMOD 3.0 cholmod_solve2, one real right-hand side): simplicial Y = 4 x n, d = 4;
    // supernodal Y = n x 1, E = 1 x maxesize. A different CHOLMOD is still correct, it just
    // allocates (the unit test counts allocations).
    const size_t n = factor->n;
    if (factor->is_super) {
      Reshape(y, n, 1, n);
      Reshape(e, 1, factor->maxesize, 1);
    } else {
      Reshape(y, 4, n, 4);
    }
    cholmod_dense rhs = DenseView(b);
    const int ok = cholmod_solve2(CHOLMOD_A, factor, &rhs, nullptr, &x, nullptr, &y, &e, &common);
    return ok != 0 && common.status == CHOLMOD_OK;
  }
  static void Reshape(cholmod_dense* m, size_t nrow, size_t ncol, size_t d) {
    if (m != nullptr && nrow * ncol <= m->nzmax && d >= nrow) {
      m->nrow = nrow;
      m->ncol = ncol;
      m->d = d;
    }
  }
  Eigen::Map<const Eigen::VectorXd> Solution() const {
    return {static_cast<const double*>(x->x), static_cast<Eigen::Index>(x->nrow)};
  }

  // The linear path's solve without CHOLMOD: its simplicial LL^T factor of the constant A,
  // copied once into plain arrays with the reciprocal of the diagonal. A banded factor (a chain)
  // is one serial recurrence per triangular pass (x_j needs x_{j-1}), and CHOLMOD divides by
  // L_jj on that chain in both passes; multiplying by the reciprocal shortens it (and rounds
  // differently from CHOLMOD in the last bit). Supernodal factors keep cholmod_solve2.
  struct Frozen {
    std::vector<int> start;  // n + 1 offsets into row/value: column j's entries below the diagonal
    std::vector<int> row;
    std::vector<double> value;
    std::vector<double> inv_diag;
    std::vector<int> perm;  // L L^T = A(perm, perm)
    // L bidiagonal (a chain: at most L_{j+1,j} below each diagonal): sub[j] = L_{j+1,j}, and
    // each pass carries the previous unknown in a register instead of through memory.
    bool bidiagonal = false;
    std::vector<double> sub;
    Eigen::VectorXd z, solution;
  };
  std::optional<Frozen> frozen;

  void Freeze() {
    if (factor == nullptr || factor->is_super || !factor->is_ll || factor->xtype != CHOLMOD_REAL ||
        factor->itype != CHOLMOD_INT) {
      return;
    }
    const auto n = static_cast<int>(factor->n);
    const int* lp = static_cast<const int*>(factor->p);
    const int* li = static_cast<const int*>(factor->i);
    const int* lnz = static_cast<const int*>(factor->nz);
    const double* lx = static_cast<const double*>(factor->x);
    const int* perm = static_cast<const int*>(factor->Perm);
    Frozen f;
    f.start.reserve(static_cast<size_t>(n) + 1);
    f.inv_diag.resize(static_cast<size_t>(n));
    f.perm.resize(static_cast<size_t>(n));
    f.start.push_back(0);
    for (int j = 0; j < n; ++j) {
      const int p0 = lp[j];
      if (lnz[j] < 1 || li[p0] != j || !(lx[p0] > 0.0)) return;  // not diagonal-first: keep CHOLMOD
      f.inv_diag[static_cast<size_t>(j)] = 1.0 / lx[p0];
      for (int q = p0 + 1; q < p0 + lnz[j]; ++q) {
        f.row.push_back(li[q]);
        f.value.push_back(lx[q]);
      }
      f.start.push_back(static_cast<int>(f.row.size()));
      f.perm[static_cast<size_t>(j)] = perm != nullptr ? perm[j] : j;
    }
    f.bidiagonal = true;
    f.sub.assign(static_cast<size_t>(n), 0.0);
    for (int j = 0; j < n && f.bidiagonal; ++j) {
      const int count = f.start[static_cast<size_t>(j) + 1] - f.start[static_cast<size_t>(j)];
      if (count == 1 && f.row[static_cast<size_t>(f.start[static_cast<size_t>(j)])] == j + 1) {
        f.sub[static_cast<size_t>(j)] =
            f.value[static_cast<size_t>(f.start[static_cast<size_t>(j)])];
      } else if (count != 0) {
        f.bidiagonal = false;
      }
    }
    f.z = Eigen::VectorXd::Zero(n);
    f.solution = Eigen::VectorXd::Zero(n);
    frozen = std::move(f);
  }

  // frozen->solution = A^{-1} b: gather P b, L z = P b, L^T w = z, scatter P^T w.
  const Eigen::VectorXd& SolveFrozen(const Eigen::VectorXd& b) {
    Frozen& f = *frozen;
    const auto n = static_cast<int>(f.inv_diag.size());
    double* z = f.z.data();
    const int* start = f.start.data();
    const int* row = f.row.data();
    const double* value = f.value.data();
    const double* inv_diag = f.inv_diag.data();
    const int* perm = f.perm.data();
    double* out = f.solution.data();
    if (f.bidiagonal) {
      const double* sub = f.sub.data();
      double carry = 0.0;  // L_{j,j-1} z_{j-1}
      for (int j = 0; j < n; ++j) {
        const double zj = (b(perm[j]) - carry) * inv_diag[j];
        z[j] = zj;
        carry = sub[j] * zj;
      }
      double next = 0.0;  // w_{j+1}
      for (int j = n - 1; j >= 0; --j) {
        next = (z[j] - sub[j] * next) * inv_diag[j];
        out[perm[j]] = next;
      }
      return f.solution;
    }
    for (int i = 0; i < n; ++i) z[i] = b(perm[i]);
    for (int j = 0; j < n; ++j) {
      const double zj = z[j] * inv_diag[j];
      z[j] = zj;
      for (int q = start[j]; q < start[j + 1]; ++q) z[row[q]] -= value[q] * zj;
    }
    for (int j = n - 1; j >= 0; --j) {
      double s = z[j];
      for (int q = start[j]; q < start[j + 1]; ++q) s -= value[q] * z[row[q]];
      z[j] = s * inv_diag[j];
    }
    for (int i = 0; i < n; ++i) out[perm[i]] = z[i];
    return f.solution;
  }
};

// The Jacobi path (NewmarkOptions::Solver::kAuto) for a tridiagonal, strongly diagonally
// dominant A. Row i of a tridiagonal matrix X is X_i,i-1 = sub[i], X_ii = diag[i],
// X_i,i+1 = sub[i + 1], with sub[0] = sub[N] = 0 (arrays of N + 1). The step works through the
// chain in chunks of kChunk rows with a halo of `halo` rows on each side: every stage (the
// right-hand side, each sweep, the residual) needs the previous stage's values of the two
// neighbours, so a stage's values are exact one row further inside the loaded range than the
// previous stage's, and after `halo` stages the chunk's own rows are exact. The state is read
// from y_, v_ and written to y_next_, v_next_ (swapped at the end), so a chunk's halo always
// sees the old state.
struct NewmarkPlant::Tridiagonal {
  static constexpr int kChunk = 512;
  static constexpr int kMaxCubicSweeps = 16;
  // Converged steps after a failed pass before the sweep count may drop again.
  static constexpr int kSteadySteps = 32;
  int n = 0;
  int sweeps = 0;        // Linear: a priori count, rho^sweeps <= 2^-52.
  int cubic_sweeps = 0;  // Cubic: sweeps before the residual check (grows after a fallback).
  std::vector<double> a_diag, a_inv, a_sub;  // A
  std::vector<double> k_diag, k_sub;         // K
  std::vector<double> d_diag, d_sub;         // rhs_damping_ (2 alpha M_s or 2 D), if any
  bool damping = false;
  bool damping_diagonal = false;  // d_sub is zero throughout
  // The cubic pass computes these from K's sub-diagonal rows (in cache from the right-hand side)
  // instead of reading two more arrays: k3 of the spring joining DOF i - 1 and i (0 if none) is
  // K3Of(k_sub[i]) by construction, and a_sub[i] = SubOfA(k_sub[i]) to the bit when
  // a_sub_from_k (Rayleigh or no damping, a diagonal M); else a_sub is read.
  bool a_sub_from_k = false;
  double a_sub_c2 = 0.0, a_sub_beta = 0.0, neg_cubic_ratio = 0.0;
  double SubOfA(double ks) const { return ks + a_sub_c2 * (a_sub_beta * ks); }
  double K3Of(double ks) const { return ks < 0.0 ? neg_cubic_ratio * ks : 0.0; }
  std::vector<double> k3_ground;  // N: k3 of the ground spring at DOF i (else 0)
  std::vector<int> ground_rows;   // The DOF with a ground spring, ascending
  bool cubic = false;
  bool gradient = true;
  // A thread's chunk buffers, with one padding entry before and after (index -1 and `rows`).
  struct Scratch {
    std::vector<double> y_buf, v_buf, work_buf, rhs_buf, w_buf, w_next_buf, force_buf, g_buf,
        tangent_buf, t_buf, work_spring_buf, a_sub_buf, k3_buf;
  };
  std::vector<Scratch> scratch;  // [0]: the caller's; [i]: helper thread i's
  // A pass's arguments (JacobiPass), read by every thread taking its chunks.
  struct Pass {
    NewmarkPlant* plant = nullptr;  // the plant running it (its address changes with a move)
    int sweeps = 0;
    const double* p1 = nullptr;
    const double* p2 = nullptr;
    double* out = nullptr;
    bool commands = true;
    const Eigen::MatrixXd* project = nullptr;
  };
  Pass pass;
  // Chunks per grab: 4 x 512 rows, long enough runs for the prefetcher.
  static constexpr int kBatch = 4;
  // The open pass: its number (high 32 bits) and its first chunk not yet taken (low 32 bits).
  // A thread takes a batch by a compare-exchange of both, so a helper that wakes late takes
  // nothing of a later pass, and the pass's arguments stay put while any of its batches runs.
  std::atomic<uint64_t> grab{0};
  uint32_t pass_number = 0;
  std::atomic<int> done{0};  // chunks of the open pass finished, by every thread
  // The context of each helper thread's task (HelperTask).
  struct Helper {
    Tridiagonal* t = nullptr;
    int thread = 0;
    std::atomic<int64_t> chunks{0};  // taken so far
  };
  std::vector<std::unique_ptr<Helper>> helpers;
  // The helper threads (options threads - 1): last, so joined before anything they use goes.
  std::vector<std::unique_ptr<PassWorker>> workers;
  // Cubic: the increments w of the last two steps (the predictor 2 w_k-1 - w_k-2) and the
  // current pass's iterate, all N rows, in three buffers: history[h1] = w_k-1, history[h2] =
  // w_k-2 (valid: how many of the two are known), history[out] written by the pass.
  Eigen::VectorXd history[3];
  int h1 = 0, h2 = 1, out = 2;
  int valid = 0;
  int steady_steps = kSteadySteps;  // Converged steps since the last failed pass.
  // Cubic: the criterion sums of each chunk of the last pass (added in chunk order, as one
  // pass adds them), the chunks a prepared step redoes, and the sweeps Prepare used.
  std::vector<std::array<double, 5>> chunk_sums;
  std::vector<char> chunk_redo;
  int prepared_sweeps = 0;

  void AddChunkSums(double sums[5]) const {
    for (const auto& c : chunk_sums) {
      for (int j = 0; j < 5; ++j) sums[j] += c[static_cast<size_t>(j)];
    }
  }

  int chunks() const { return (n + kChunk - 1) / kChunk; }

  void Allocate(int halo, int threads) {
    const auto size = static_cast<size_t>(kChunk + 2 * halo + 3);
    scratch.resize(static_cast<size_t>(threads));
    for (Scratch& s : scratch) {
      for (auto* b :
           {&s.y_buf, &s.v_buf, &s.work_buf, &s.rhs_buf, &s.w_buf, &s.w_next_buf, &s.force_buf,
            &s.g_buf, &s.tangent_buf, &s.t_buf, &s.work_spring_buf, &s.a_sub_buf, &s.k3_buf}) {
        b->assign(size, 0.0);
      }
    }
    helpers.clear();
    for (int i = 1; i < threads; ++i) {
      helpers.push_back(std::make_unique<Helper>());
      helpers.back()->t = this;
      helpers.back()->thread = i;
    }
    for (auto& h : history) h = Eigen::VectorXd::Zero(cubic ? n : 0);
    const auto count = static_cast<size_t>(cubic ? chunks() : 0);
    chunk_sums.assign(count, {0.0, 0.0, 0.0, 0.0, 0.0});
    chunk_redo.assign(count, 0);
  }

  // Forces 2 G of the internal springs l = 0..rows (joining local rows l - 1 and l) at iterate
  // x: elongation e0 at the start of the step, e1 = (e0 + h (v_l - v_l-1)) + (x_l - x_l-1).
  template <bool kGradient>
  static void SpringForces(int rows, const double* __restrict e0s, const double* __restrict e0h,
                           const double* __restrict k3s, const double* __restrict x,
                           double* __restrict f) {
    for (int l = 0; l <= rows; ++l) {
      const double e0 = e0s[l];
      const double e1 = e0h[l] + (x[l] - x[l - 1]);
      f[l] = kGradient ? 0.5 * k3s[l] * (e0 + e1) * (e0 * e0 + e1 * e1)
                       : k3s[l] * (e0 * e0 * e0 + e1 * e1 * e1);
    }
  }

  // y_out = y + (h v + w), a_out = acceleration w (unless a_out is null), v_out = v + velocity w
  // over `rows` rows.
  static void Update(int rows, double h, double acceleration, double velocity,
                     const double* __restrict y, const double* __restrict v,
                     const double* __restrict w, double* __restrict y_out, double* __restrict a_out,
                     double* __restrict v_out) {
    if (a_out == nullptr) {
      for (int l = 0; l < rows; ++l) {
        const double wi = w[l];
        y_out[l] = y[l] + (h * v[l] + wi);
        v_out[l] = v[l] + velocity * wi;
      }
      return;
    }
    for (int l = 0; l < rows; ++l) {
      const double wi = w[l];
      y_out[l] = y[l] + (h * v[l] + wi);
      a_out[l] = acceleration * wi;
      v_out[l] = v[l] + velocity * wi;
    }
  }

  // Per internal spring l = 0..rows: e0 = y_l - y_l-1, e0 + h (v_l - v_l-1) and the tangent
  // 2 dG/de at the iterate x.
  template <bool kGradient>
  static void SpringStart(int rows, double h, const double* __restrict y,
                          const double* __restrict v, const double* __restrict x,
                          const double* __restrict k3s, double* __restrict e0s,
                          double* __restrict e0h, double* __restrict ts) {
    for (int l = 0; l <= rows; ++l) {
      const double e0 = y[l] - y[l - 1];
      const double eh = e0 + (h * v[l] - h * v[l - 1]);
      const double e1 = eh + (x[l] - x[l - 1]);
      e0s[l] = e0;
      e0h[l] = eh;
      ts[l] = kGradient ? 0.5 * k3s[l] * (3.0 * e1 * e1 + 2.0 * e0 * e1 + e0 * e0)
                        : 3.0 * k3s[l] * e1 * e1;
    }
  }

  // Cubic: `count` Jacobi-Newton sweeps from the predictor over local rows [0, rows) and the
  // Newton criterion of the final iterate on the own rows [own0, own1), whose sums
  // |R|^2, |b|^2, |A w|^2, |2 G|^2 are added to sums[0..3]; sums[4] gets |R|^2 of the iterate
  // before the last (count > 1), which tells whether one sweep fewer would have done. The
  // predictor is 2 p1 - p2 (p2 != nullptr), p1, or 0 (p1 == nullptr), p1 and p2 global rows.
  // Returns the final iterate (w_buf or w_next_buf). A DOFC_SIM_KERNEL: the arithmetic is the
  // same on each ISA (no FMA contraction), only the lanes of the criterion's omp-simd sums
  // differ, i.e. their rounding. K's and A's sub-diagonal rows and the springs' k3 come as
  // as_rows and k3_rows (local rows 0..rows).
  template <bool kGradient>
  DOFC_SIM_KERNEL double* CubicSweeps(Scratch& s, int lo, int rows, int own0, int own1, int count,
                                      double h, const double* rhs, const double* as_rows,
                                      const double* k3_rows, const double* p1, const double* p2,
                                      double sums[5]) {
    const double* __restrict yl = s.y_buf.data() + 1;
    const double* __restrict vl = s.v_buf.data() + 1;
    double* w = s.w_buf.data() + 1;
    double* wn = s.w_next_buf.data() + 1;
    const double* __restrict ad = a_diag.data() + lo;
    const double* __restrict as = as_rows;
    const double* __restrict k3s = k3_rows;
    double* __restrict f = s.force_buf.data() + 1;
    double* __restrict e0s = s.tangent_buf.data() + 1;      // per spring: e0
    double* __restrict e0h = s.work_spring_buf.data() + 1;  // per spring: e0 + h (v_l - v_l-1)
    double* __restrict ts = s.g_buf.data() + 1;             // per spring: its tangent
    double* __restrict tinv = s.t_buf.data() + 1;
    if (p2 != nullptr) {
      for (int l = 0; l < rows; ++l) w[l] = 2.0 * p1[lo + l] - p2[lo + l];
    } else if (p1 != nullptr) {
      for (int l = 0; l < rows; ++l) w[l] = p1[lo + l];
    } else {
      for (int l = 0; l < rows; ++l) w[l] = 0.0;
    }
    w[-1] = w[rows] = wn[-1] = wn[rows] = 0.0;
    // Jacobi-Newton: w <- w - R(w) / T_ii, T_ii the diagonal of the Newton tangent
    // A + 2 dG/dw at the predictor. Its diagonal takes a strongly stretched spring's
    // stiffening, where A_ii alone would converge slowly; which T_ii is used only changes how
    // fast the sweeps converge, not what they converge to (R = 0).
    SpringStart<kGradient>(rows, h, yl, vl, w, k3s, e0s, e0h, ts);
    for (int l = 0; l < rows; ++l) tinv[l] = ad[l] + ts[l] + ts[l + 1];
    for (const int i : ground_rows) {
      if (i < lo || i >= lo + rows) continue;
      const int l = i - lo;
      const double k3 = k3_ground[static_cast<size_t>(i)];
      const double e0 = yl[l];
      const double e1 = e0 + (h * vl[l] + w[l]);
      tinv[l] +=
          kGradient ? 0.5 * k3 * (3.0 * e1 * e1 + 2.0 * e0 * e1 + e0 * e0) : 3.0 * k3 * e1 * e1;
    }
    for (int l = 0; l < rows; ++l) tinv[l] = 1.0 / tinv[l];
    auto ground_force = [&](int l, int i, const double* x) {
      const double k3 = k3_ground[static_cast<size_t>(i)];
      const double e0 = yl[l];
      const double e1 = e0 + (h * vl[l] + x[l]);
      return kGradient ? 0.5 * k3 * (e0 + e1) * (e0 * e0 + e1 * e1)
                       : k3 * (e0 * e0 * e0 + e1 * e1 * e1);
    };
    for (int k = 0; k < count; ++k) {
      const double* __restrict wc = w;
      double* __restrict wo = wn;
      SpringForces<kGradient>(rows, e0s, e0h, k3s, wc, f);
      for (int l = 0; l < rows; ++l) {
        const double r = (as[l] * wc[l - 1] + ad[l] * wc[l] + as[l + 1] * wc[l + 1]) +
                         (f[l] - f[l + 1]) - rhs[l];
        wo[l] = wc[l] - r * tinv[l];
      }
      // Rows with a ground spring: add its force to the residual.
      for (const int i : ground_rows) {
        if (i < lo || i >= lo + rows) continue;
        const int l = i - lo;
        wo[l] -= ground_force(l, i, wc) * tinv[l];
      }
      if (k == count - 1 && count > 1) {
        // |R|^2 of this sweep's input on the own rows: (w - w_next) T_ii = R.
        double r2 = 0.0;
#pragma omp simd reduction(+ : r2)
        for (int l = own0; l < own1; ++l) {
          const double r = (wc[l] - wo[l]) / tinv[l];
          r2 += r * r;
        }
        sums[4] += r2;
      }
      std::swap(w, wn);
    }
    // The Newton criterion on the own rows: R = A w + 2 G(h v + w) - b.
    SpringForces<kGradient>(rows, e0s, e0h, k3s, w, f);
    double* __restrict g = wn;  // The other iterate's buffer is free now.
    for (int l = own0; l < own1; ++l) g[l] = f[l] - f[l + 1];
    for (const int i : ground_rows) {
      if (i < lo + own0 || i >= lo + own1) continue;
      const int l = i - lo;
      g[l] += ground_force(l, i, w);
    }
    double r2 = 0.0, b2 = 0.0, aw2 = 0.0, g2 = 0.0;
#pragma omp simd reduction(+ : r2, b2, aw2, g2)
    for (int l = own0; l < own1; ++l) {
      const double aw = as[l] * w[l - 1] + ad[l] * w[l] + as[l + 1] * w[l + 1];
      const double r = aw + g[l] - rhs[l];
      r2 += r * r;
      b2 += rhs[l] * rhs[l];
      aw2 += aw * aw;
      g2 += g[l] * g[l];
    }
    sums[0] += r2;
    sums[1] += b2;
    sums[2] += aw2;
    sums[3] += g2;
    return w;
  }
};

NewmarkPlant::NewmarkPlant(const model::Structure& structure, std::vector<int> stations,
                           const NewmarkOptions& options, double period_s)
    : options_(options), period_s_(period_s) {
  const Eigen::Index n = structure.dof();
  const double h = period_s;
  if (!(h > 0.0) || !std::isfinite(h)) {
    throw std::invalid_argument(
        fmt::format("NewmarkPlant: period_s = {} must be finite and > 0", period_s));
  }
  CheckOption(options.pair_mass_kg, "pair_mass_kg");
  CheckOption(options.cubic_ratio, "cubic_ratio");
  CheckOption(options.saturation_n, "saturation_n");
  if (!(options.newton_tolerance > 0.0) || options.newton_max_iterations < 1) {
    throw std::invalid_argument(
        fmt::format("NewmarkPlant: newton_tolerance = {} must be > 0 and newton_max_iterations "
                    "= {} >= 1",
                    options.newton_tolerance, options.newton_max_iterations));
  }
  if (options.threads < 1 || options.threads > kMaxThreads) {
    throw std::invalid_argument(fmt::format("NewmarkPlant: option threads = {} must be in [1, {}]",
                                            options.threads, kMaxThreads));
  }
  const std::string& name = structure.name;
  if (n < 1 || structure.mass.cols() != n || structure.stiffness.rows() != n ||
      structure.stiffness.cols() != n) {
    throw std::invalid_argument(
        fmt::format("NewmarkPlant '{}': M is {}x{} and K {}x{}; both must be N x N with N >= 1",
                    name, structure.mass.rows(), structure.mass.cols(), structure.stiffness.rows(),
                    structure.stiffness.cols()));
  }
  for (int s : stations) {
    if (s < 1 || s > n) {
      throw std::invalid_argument(fmt::format(
          "NewmarkPlant '{}': station {} is outside 1..{} (stations are 1-based DOF indices)", name,
          s, n));
    }
    stations_.push_back(s - 1);
  }

  // Damping in physical coordinates.
  const auto& dm = structure.damping_model;
  SparseMatrix damping(n, n);
  rhs_velocity_factor_ = h;
  switch (dm.kind) {
    case model::DampingModel::Kind::kNone:
      break;
    case model::DampingModel::Kind::kModal:
      throw std::invalid_argument(fmt::format(
          "NewmarkPlant '{}': modal damping (per-mode ratios) cannot be represented as a sparse "
          "physical damping matrix D; use Rayleigh damping D = alpha M + beta K (kRayleigh) or an "
          "explicit D (kExplicit), or the modal DiscretePlant",
          name));
    case model::DampingModel::Kind::kRayleigh:
      CheckOption(dm.alpha_per_s, "Rayleigh alpha_per_s");
      CheckOption(dm.beta_s, "Rayleigh beta_s");
      damping = dm.alpha_per_s * structure.mass + dm.beta_s * structure.stiffness;
      // 2 D v = 2 alpha M_s v + 2 beta K v: the K part joins the stiffness product of b.
      rhs_velocity_factor_ = h + 2.0 * dm.beta_s;
      if (dm.alpha_per_s != 0.0) rhs_damping_ = (2.0 * dm.alpha_per_s) * structure.mass;
      break;
    case model::DampingModel::Kind::kExplicit:
      if (!structure.damping || structure.damping->rows() != n || structure.damping->cols() != n) {
        throw std::invalid_argument(fmt::format(
            "NewmarkPlant '{}': explicit damping needs an N x N damping matrix (N = {})", name, n));
      }
      damping = *structure.damping;
      rhs_damping_ = 2.0 * damping;
      break;
  }

  // M with the pair masses (Thm 2.5); A = K + 2/h D + 4/h^2 M, with the diagonal always stored.
  std::vector<Eigen::Triplet<double, int>> diag;
  for (int s : stations_) diag.emplace_back(s, s, options.pair_mass_kg);
  SparseMatrix pair_mass(n, n);
  pair_mass.setFromTriplets(diag.begin(), diag.end());
  structure_mass_ = structure.mass;
  mass_ = structure.mass + pair_mass;
  stiffness_ = structure.stiffness;
  SparseMatrix identity(n, n);
  identity.setIdentity();
  effective_ = stiffness_ + (2.0 / h) * damping + (4.0 / (h * h)) * mass_ + 0.0 * identity;
  effective_.makeCompressed();
  rhs_stiffness_ = -stiffness_;
  tangent_lower_ = effective_.triangularView<Eigen::Lower>();
  tangent_lower_.makeCompressed();
  effective_lower_values_.assign(tangent_lower_.valuePtr(),
                                 tangent_lower_.valuePtr() + tangent_lower_.nonZeros());

  // Spring topology of K: K_ab < 0 (a > b) is a spring; a positive row sum a ground spring.
  Eigen::VectorXd row_sum = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd k_diag = Eigen::VectorXd::Zero(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    for (SparseMatrix::InnerIterator it(stiffness_, j); it; ++it) {
      row_sum(it.index()) += it.value();
      if (it.index() == j) k_diag(j) = it.value();
      if (it.index() > j && it.value() < 0.0) {
        ++spring_count_;
        if (options.cubic_ratio > 0.0) {
          Spring s;
          s.a = static_cast<int>(it.index());
          s.b = static_cast<int>(j);
          s.k3 = -options.cubic_ratio * it.value();
          springs_.push_back(s);
        }
      }
    }
  }
  for (Eigen::Index a = 0; a < n; ++a) {
    if (row_sum(a) > 1e-12 * std::abs(k_diag(a))) {
      ++spring_count_;
      if (options.cubic_ratio > 0.0) {
        Spring s;
        s.a = static_cast<int>(a);
        s.k3 = options.cubic_ratio * row_sum(a);
        springs_.push_back(s);
      }
    }
  }
  for (Spring& s : springs_) {
    s.pos_aa = ValueIndex(tangent_lower_, s.a, s.a);
    if (s.b >= 0) {
      s.pos_bb = ValueIndex(tangent_lower_, s.b, s.b);
      s.pos_ab = ValueIndex(tangent_lower_, s.a, s.b);
    }
    if (s.pos_aa < 0 || (s.b >= 0 && (s.pos_bb < 0 || s.pos_ab < 0))) {
      throw std::logic_error("NewmarkPlant: spring entry missing from the pattern of A");
    }
  }

  // Symbolic analysis once; the numeric factor of A (also checks that A is positive definite).
  cholmod_ = std::make_unique<Cholmod>();
  if (!cholmod_->Analyze(tangent_lower_) || !cholmod_->Factorize(tangent_lower_)) {
    throw std::invalid_argument(fmt::format(
        "NewmarkPlant '{}': the effective matrix K + 2/h D + 4/h^2 M is not positive definite "
        "(CHOLMOD status {}); check that M is positive definite and K, D semidefinite",
        name, cholmod_->common.status));
  }

  y_ = Eigen::VectorXd::Zero(n);
  v_ = Eigen::VectorXd::Zero(n);
  a_ = Eigen::VectorXd::Zero(n);
  rhs_ = Eigen::VectorXd::Zero(n);
  increment_ = Eigen::VectorXd::Zero(n);
  delta_ = Eigen::VectorXd::Zero(n);
  work_ = Eigen::VectorXd::Zero(n);
  residual_ = Eigen::VectorXd::Zero(n);
  cubic_force_ = Eigen::VectorXd::Zero(n);
  e0_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(springs_.size()));
  held_ = Eigen::VectorXd::Zero(pairs());
  // The linear path solves with a copy of the (constant) factor; the Newton path refactorises.
  if (!nonlinear()) cholmod_->Freeze();
  SetUpJacobi(rhs_damping_.nonZeros() > 0,
              dm.kind == model::DampingModel::Kind::kRayleigh ? dm.beta_s : 0.0);
  // A first solve allocates CHOLMOD's solution and workspace buffers; Step reuses them.
  if (!cholmod_->Solve(rhs_)) {
    throw std::runtime_error(fmt::format("NewmarkPlant '{}': CHOLMOD solve failed (status {})",
                                         name, cholmod_->common.status));
  }
}

NewmarkPlant::~NewmarkPlant() = default;
NewmarkPlant::NewmarkPlant(NewmarkPlant&&) noexcept = default;
NewmarkPlant& NewmarkPlant::operator=(NewmarkPlant&&) noexcept = default;

double NewmarkPlant::factor_nonzeros() const { return cholmod_->common.lnz; }

bool NewmarkPlant::factor_supernodal() const { return cholmod_->factor->is_super != 0; }

void NewmarkPlant::Reset(const Eigen::VectorXd& y0, const Eigen::VectorXd& v0, int64_t step) {
  if (y0.size() != dof() || v0.size() != dof()) {
    throw std::invalid_argument(
        fmt::format("NewmarkPlant::Reset: y0 has {} and v0 {} entries, expected N = {} each",
                    y0.size(), v0.size(), dof()));
  }
  y_ = y0;
  v_ = v0;
  a_.setZero();
  a_from_increment_ = false;
  step_ = step;
  prepared_ = false;
  modal_ready_ = false;
  if (tri_ != nullptr) tri_->valid = 0;  // The predictor's history is of another trajectory.
}

const Eigen::VectorXd& NewmarkPlant::a() const {
  if (a_from_increment_) {
    // As Tridiagonal::Update would have written it: acceleration * w_i per row.
    const double acceleration = 2.0 / (period_s_ * period_s_);
    a_ = acceleration * tri_->history[tri_->h1];
    a_from_increment_ = false;
  }
  return a_;
}

void NewmarkPlant::Outputs(Eigen::VectorXd& rate, Eigen::VectorXd& displacement) const {
  rate.resize(pairs());
  displacement.resize(pairs());
  for (Eigen::Index i = 0; i < pairs(); ++i) {
    const int s = stations_[static_cast<size_t>(i)];
    rate(i) = v_(s);
    displacement(i) = y_(s);
  }
}

bool NewmarkPlant::jacobi_a_from_stiffness() const { return tri_ != nullptr && tri_->a_sub_from_k; }

bool NewmarkPlant::prepares() const { return tri_ != nullptr; }

void NewmarkPlant::Prepare() {
  if (!prepares() || prepared_) return;
  // The full pass without the commands: every row the commands cannot reach is final. Cubic:
  // the step's first pass (its predictor, sweep count and output buffer), with each chunk's
  // criterion sums kept for StepJacobi.
  Tridiagonal& t = *tri_;
  if (projection_ != nullptr) prepared_modal_.setZero();
  if (!t.cubic) {
    JacobiPass(t.sweeps, nullptr, nullptr, nullptr, nullptr, /*commands=*/false, projection_);
  } else {
    double unused[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
    JacobiPass(t.cubic_sweeps, t.valid >= 1 ? t.history[t.h1].data() : nullptr,
               t.valid >= 2 ? t.history[t.h2].data() : nullptr, t.history[t.out].data(), unused,
               /*commands=*/false, projection_);
    t.prepared_sweeps = t.cubic_sweeps;
  }
  modal_ready_ = projection_ != nullptr;
  prepared_ = true;
}

StepStatus NewmarkPlant::Step(const Eigen::VectorXd& command) {
  StepStatus status;
  modal_ready_ = false;  // the projection was of the state this step leaves
  const double sat = options_.saturation_n;
  for (Eigen::Index i = 0; i < held_.size(); ++i) {
    double u = command(i);
    if (sat > 0.0 && std::abs(u) > sat) {
      u = std::clamp(u, -sat, sat);
      ++status.clipped;
    }
    held_(i) = u;
  }
  if (tri_ != nullptr) {
    const StepStatus jacobi = StepJacobi();
    status.converged = jacobi.converged;
    status.iterations = jacobi.iterations;
    status.residual = jacobi.residual;
    ++step_;
    return status;
  }
  // b = 2 S^T u - K (2 y + h v) - 2 D v. K and D are symmetric with both triangles stored, so
  // K^T x (a dot product per column: rhs_j stays in a register) equals K x (a scatter into
  // rhs, each update waiting for the store before it), with the same terms in the same order.
  work_ = 2.0 * y_ + rhs_velocity_factor_ * v_;
  rhs_.noalias() = rhs_stiffness_.transpose() * work_;
  if (rhs_damping_.nonZeros() > 0) rhs_.noalias() -= rhs_damping_.transpose() * v_;
  for (Eigen::Index i = 0; i < held_.size(); ++i) {
    rhs_(stations_[static_cast<size_t>(i)]) += 2.0 * held_(i);
  }
  if (nonlinear()) {
    const StepStatus newton = SolveNonlinear();
    status.converged = newton.converged;
    status.iterations = newton.iterations;
    status.residual = newton.residual;
    Advance(increment_);
  } else {
    status.iterations = 1;
    if (cholmod_->frozen) {
      Advance(cholmod_->SolveFrozen(rhs_));
    } else if (cholmod_->Solve(rhs_)) {
      Advance(cholmod_->Solution());
    } else {
      status.converged = false;
      increment_.setZero();
      Advance(increment_);
    }
  }
  ++step_;
  return status;
}

void NewmarkPlant::Advance(const Eigen::Ref<const Eigen::VectorXd>& w) {
  const double h = period_s_;
  y_ += h * v_ + w;
  a_ = (2.0 / (h * h)) * w;
  a_from_increment_ = false;
  v_ += (2.0 / h) * w;
}

double NewmarkPlant::CubicForceOf(const Eigen::VectorXd& dy) {
  cubic_force_.setZero();
  const bool gradient = options_.cubic_force == NewmarkOptions::CubicForce::kDiscreteGradient;
  for (size_t i = 0; i < springs_.size(); ++i) {
    const Spring& s = springs_[i];
    const double e0 = e0_(static_cast<Eigen::Index>(i));
    const double e1 = e0 + Elongation(s, dy);
    // 2 G for this spring: 2 (H(e1) - H(e0)) / (e1 - e0), or h(e0) + h(e1).
    const double f = gradient ? 0.5 * s.k3 * (e0 + e1) * (e0 * e0 + e1 * e1)
                              : s.k3 * (e0 * e0 * e0 + e1 * e1 * e1);
    cubic_force_(s.a) += f;
    if (s.b >= 0) cubic_force_(s.b) -= f;
  }
  return cubic_force_.norm();
}

void NewmarkPlant::AssembleTangent(const Eigen::VectorXd& dy) {
  double* values = tangent_lower_.valuePtr();
  std::copy(effective_lower_values_.begin(), effective_lower_values_.end(), values);
  const bool gradient = options_.cubic_force == NewmarkOptions::CubicForce::kDiscreteGradient;
  for (size_t i = 0; i < springs_.size(); ++i) {
    const Spring& s = springs_[i];
    const double e0 = e0_(static_cast<Eigen::Index>(i));
    const double e1 = e0 + Elongation(s, dy);
    const double t =
        gradient ? 0.5 * s.k3 * (3.0 * e1 * e1 + 2.0 * e0 * e1 + e0 * e0) : 3.0 * s.k3 * e1 * e1;
    values[s.pos_aa] += t;
    if (s.b >= 0) {
      values[s.pos_bb] += t;
      values[s.pos_ab] -= t;
    }
  }
}

StepStatus NewmarkPlant::SolveNonlinear(bool from_increment) {
  StepStatus status;
  status.converged = false;
  for (size_t i = 0; i < springs_.size(); ++i) {
    e0_(static_cast<Eigen::Index>(i)) = Elongation(springs_[i], y_);
  }
  const double h = period_s_;
  const double rhs_norm = rhs_.norm();
  if (!from_increment) increment_.setZero();  // Predictor: constant velocity.
  for (int it = 0;; ++it) {
    // R = A w + 2 G(h v + w) - b, relative to the largest of its terms.
    delta_ = h * v_ + increment_;
    residual_.noalias() = effective_ * increment_;
    const double linear_norm = residual_.norm();
    const double cubic_norm = CubicForceOf(delta_);
    residual_ += cubic_force_ - rhs_;
    const double scale = std::max({rhs_norm, linear_norm, cubic_norm});
    status.residual = scale > 0.0 ? residual_.norm() / scale : 0.0;
    status.iterations = it;
    if (!std::isfinite(status.residual)) break;
    if (status.residual <= options_.newton_tolerance) {
      status.converged = true;
      break;
    }
    if (it == options_.newton_max_iterations) break;
    AssembleTangent(delta_);
    if (!cholmod_->Factorize(tangent_lower_) || !cholmod_->Solve(residual_)) {
      status.iterations = it + 1;
      break;
    }
    increment_ -= cholmod_->Solution();
  }
  return status;
}

void NewmarkPlant::SetUpJacobi(bool damping, double beta_s) {
  const Eigen::Index n = dof();
  if (options_.solver != NewmarkOptions::Solver::kAuto) return;
  // Row i of a tridiagonal full matrix into diag[i], sub[i] (= X_i,i-1), sub[i + 1]; false when
  // an entry lies outside the three diagonals.
  auto split = [n](const SparseMatrix& x, std::vector<double>& diag, std::vector<double>& sub) {
    diag.assign(static_cast<size_t>(n), 0.0);
    sub.assign(static_cast<size_t>(n) + 1, 0.0);
    for (Eigen::Index j = 0; j < x.outerSize(); ++j) {
      for (SparseMatrix::InnerIterator it(x, j); it; ++it) {
        const Eigen::Index i = it.index();
        if (i == j) {
          diag[static_cast<size_t>(j)] = it.value();
        } else if (i == j + 1) {
          sub[static_cast<size_t>(i)] = it.value();  // X_i,i-1 (lower triangle)
        } else if (i + 1 != j) {
          if (it.value() != 0.0) return false;
        }
      }
    }
    return true;
  };
  auto t = std::make_unique<Tridiagonal>();
  t->n = static_cast<int>(n);
  if (!split(effective_, t->a_diag, t->a_sub) || !split(stiffness_, t->k_diag, t->k_sub)) return;
  t->damping = damping;
  if (damping && !split(rhs_damping_, t->d_diag, t->d_sub)) return;
  t->damping_diagonal =
      std::all_of(t->d_sub.begin(), t->d_sub.end(), [](double d) { return d == 0.0; });
  double rho = 0.0;
  t->a_inv.resize(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto u = static_cast<size_t>(i);
    if (!(t->a_diag[u] > 0.0)) return;
    t->a_inv[u] = 1.0 / t->a_diag[u];
    rho = std::max(rho, (std::abs(t->a_sub[u]) + std::abs(t->a_sub[u + 1])) / t->a_diag[u]);
  }
  dominance_ = rho;
  if (n < kJacobiMinDof || !(rho <= kJacobiMaxRho)) return;
  // Linear: from w = 0 the Jacobi error after s sweeps is at most rho^s |w| (infinity norm).
  t->sweeps = rho > 0.0 ? static_cast<int>(std::ceil(std::log(0x1p-52) / std::log(rho))) : 1;
  t->sweeps = std::max(1, t->sweeps);
  t->cubic = nonlinear();
  t->gradient = options_.cubic_force == NewmarkOptions::CubicForce::kDiscreteGradient;
  t->cubic_sweeps = t->sweeps;
  t->neg_cubic_ratio = -options_.cubic_ratio;
  std::vector<double> k3_spring(static_cast<size_t>(n) + 1, 0.0);
  t->k3_ground.assign(static_cast<size_t>(n), 0.0);
  for (const Spring& sp : springs_) {
    if (sp.b < 0) {
      if (t->k3_ground[static_cast<size_t>(sp.a)] == 0.0) t->ground_rows.push_back(sp.a);
      t->k3_ground[static_cast<size_t>(sp.a)] += sp.k3;
    } else if (sp.a == sp.b + 1) {
      k3_spring[static_cast<size_t>(sp.a)] += sp.k3;
    } else {
      return;  // Not a chain spring (cannot happen with a tridiagonal K).
    }
  }
  std::sort(t->ground_rows.begin(), t->ground_rows.end());
  // The springs' k3 as the pass computes them (K3Of), and A's sub-diagonal if it is
  // K + 2/h (alpha M + beta K) + 4/h^2 M's with M diagonal, to the bit; a spring that is not
  // what K3Of gives (it cannot be: both come from K_i,i-1) would leave the direct path in charge.
  auto same = [](double a, double b) {
    return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
  };
  t->a_sub_c2 = 2.0 / period_s_;
  t->a_sub_beta = beta_s;
  // Only on the cubic path: the linear one measured 4 % slower computing a_sub (its several
  // sweeps keep it nearer compute-bound than memory-bound).
  t->a_sub_from_k = t->cubic;
  for (size_t i = 0; i <= static_cast<size_t>(n); ++i) {
    const double ks = t->k_sub[i];
    if (t->cubic && !same(k3_spring[i], t->K3Of(ks))) return;
    t->a_sub_from_k = t->a_sub_from_k && same(t->a_sub[i], t->SubOfA(ks));
  }
  t->Allocate(Tridiagonal::kMaxCubicSweeps + 3, options_.threads);
  for (auto& helper : t->helpers) {
    t->workers.push_back(std::make_unique<PassWorker>(&NewmarkPlant::HelperTask, helper.get()));
  }
  y_next_ = Eigen::VectorXd::Zero(n);
  v_next_ = Eigen::VectorXd::Zero(n);
  // The cubic path writes no acceleration (a() derives it from the kept increment).
  if (!t->cubic) a_next_ = Eigen::VectorXd::Zero(n);
  tri_ = std::move(t);
}

void NewmarkPlant::JacobiPass(int sweeps, const double* p1, const double* p2, double* out,
                              double sums[5], bool commands, const Eigen::MatrixXd* project) {
  Tridiagonal& t = *tri_;
  static_assert(Tridiagonal::kChunk == kProjectionRows, "the projection's blocks are the chunks");
  const int chunks = t.chunks();
  pass_chunks_ += chunks;
  t.pass = {this, sweeps, p1, p2, out, commands, project};
  t.done.store(0, std::memory_order_relaxed);
  // Open the pass with its first batch already the caller's (release: its arguments are visible
  // to whoever takes a batch of it). A helper woken now can take only the second batch on, so the
  // caller never waits for a helper that won the first batch and then lost its core, and the
  // helpers' share of a pass is at most (chunks - kBatch) / chunks whatever the scheduling.
  const int first_batch = std::min(chunks, Tridiagonal::kBatch);
  t.grab.store((static_cast<uint64_t>(++t.pass_number) << 32) | static_cast<uint64_t>(first_batch),
               std::memory_order_release);
  // Helpers only when there is more than one batch. Every chunk writes its own rows, criterion
  // sums and projection terms, so who takes which does not change a bit.
  if (chunks > Tridiagonal::kBatch) {
    for (auto& w : t.workers) w->Wake();
  }
  for (int c = 0; c < first_batch; ++c) PassChunk(c, 0);
  t.done.fetch_add(first_batch, std::memory_order_relaxed);  // the caller's own: no one waits
  PassChunks(t, 0);
  // Every batch is taken; wait for those a helper is still doing (acquire: their rows).
  int finished = t.done.load(std::memory_order_acquire);
  for (int spins = 0; finished != chunks; ++spins) {
    if (spins < 4096) {
      CpuRelax();
    } else {
      t.done.wait(finished, std::memory_order_acquire);
    }
    finished = t.done.load(std::memory_order_acquire);
  }
  if (project != nullptr) {
    // The blocks' terms in block order (ModalStateInto adds the same blocks in the same order).
    const auto r2 = static_cast<size_t>(2 * project->cols());
    for (size_t c = 0; c < static_cast<size_t>(chunks); ++c) {
      for (size_t j = 0; j < r2; ++j) {
        prepared_modal_[static_cast<Eigen::Index>(j)] += block_modal_[c * r2 + j];
      }
    }
  }
  if (t.cubic) t.AddChunkSums(sums);
}

void NewmarkPlant::HelperTask(void* context) {
  auto* helper = static_cast<Tridiagonal::Helper*>(context);
  const int taken = PassChunks(*helper->t, helper->thread);
  helper->chunks.fetch_add(taken, std::memory_order_relaxed);
}

int64_t NewmarkPlant::helper_chunks() const {
  int64_t sum = 0;
  if (tri_ != nullptr) {
    for (const auto& h : tri_->helpers) sum += h->chunks.load(std::memory_order_relaxed);
  }
  return sum;
}

int NewmarkPlant::PassChunks(Tridiagonal& t, int thread) {
  const int chunks = t.chunks();
  int taken = 0;
  uint64_t open = t.grab.load(std::memory_order_acquire);
  for (;;) {
    const auto first = static_cast<int>(open & 0xffffffffu);
    if (first >= chunks) return taken;  // all taken (or no pass open)
    const uint64_t next = open + Tridiagonal::kBatch;
    if (!t.grab.compare_exchange_weak(open, next, std::memory_order_acq_rel,
                                      std::memory_order_acquire)) {
      continue;  // another thread took it, or a new pass opened: `open` is the new value
    }
    const int last = std::min(chunks, first + Tridiagonal::kBatch);
    for (int c = first; c < last; ++c) t.pass.plant->PassChunk(c, thread);
    taken += last - first;
    t.done.fetch_add(last - first, std::memory_order_release);
    t.done.notify_one();
    open = t.grab.load(std::memory_order_acquire);
  }
}

void NewmarkPlant::PassChunk(int c, int thread) {
  Tridiagonal& t = *tri_;
  const Tridiagonal::Pass& p = t.pass;
  double* chunk = t.cubic ? t.chunk_sums[static_cast<size_t>(c)].data() : nullptr;
  if (chunk != nullptr) std::fill(chunk, chunk + 5, 0.0);
  const int b = c * Tridiagonal::kChunk;
  const int e = std::min(t.n, b + Tridiagonal::kChunk);
  JacobiRows(b, e, p.sweeps, p.commands, p.p1, p.p2, p.out, chunk, thread);
  // The state's modal projection over the same rows while they are in cache.
  if (p.project != nullptr) {
    const Eigen::Index r = p.project->cols();
    double* q = block_modal_.data() + static_cast<size_t>(c) * static_cast<size_t>(2 * r);
    std::fill(q, q + 2 * r, 0.0);
    ProjectRows(*p.project, b, e, q, q + r);
  }
}

DOFC_SIM_KERNEL void NewmarkPlant::JacobiRows(int b, int e, int sweeps, bool commands,
                                              const double* p1, const double* p2, double* out,
                                              double sums[5], int thread) {
  Tridiagonal& t = *tri_;
  const int n = t.n;
  const double h = period_s_;
  const double c = rhs_velocity_factor_;
  const double acceleration = 2.0 / (h * h);
  const double velocity = 2.0 / h;
  const int halo = sweeps + 3;  // rhs, the tangent, `sweeps` sweeps and the residual
  const double* y = y_.data();
  const double* v = v_.data();
  double* y_out = y_next_.data();
  double* v_out = v_next_.data();
  // The cubic path keeps w (history) instead, from which a() computes the acceleration.
  double* a_out = t.cubic ? nullptr : a_next_.data();
  Tridiagonal::Scratch& scratch = t.scratch[static_cast<size_t>(thread)];
  double* yl = scratch.y_buf.data() + 1;
  double* vl = scratch.v_buf.data() + 1;
  double* work = scratch.work_buf.data() + 1;
  double* rhs = scratch.rhs_buf.data() + 1;
  {
    const int lo = std::max(0, b - halo);
    const int hi = std::min(n, e + halo);
    const int rows = hi - lo;
    for (int l = 0; l < rows; ++l) {
      yl[l] = y[lo + l];
      vl[l] = v[lo + l];
      work[l] = 2.0 * yl[l] + c * vl[l];
    }
    yl[-1] = yl[rows] = vl[-1] = vl[rows] = work[-1] = work[rows] = 0.0;
    // b = -K (2 y + c v) - D_rhs v + 2 S^T u.
    const double* kd = t.k_diag.data() + lo;
    const double* ks = t.k_sub.data() + lo;
    for (int l = 0; l < rows; ++l) {
      rhs[l] = -(ks[l] * work[l - 1] + kd[l] * work[l] + ks[l + 1] * work[l + 1]);
    }
    if (t.damping) {
      const double* dd = t.d_diag.data() + lo;
      if (t.damping_diagonal) {
        // Rayleigh's 2 alpha M_s: a zero sub-diagonal, not read.
        for (int l = 0; l < rows; ++l) rhs[l] -= dd[l] * vl[l];
      } else {
        const double* ds = t.d_sub.data() + lo;
        for (int l = 0; l < rows; ++l) {
          rhs[l] -= ds[l] * vl[l - 1] + dd[l] * vl[l] + ds[l + 1] * vl[l + 1];
        }
      }
    }
    for (Eigen::Index k = 0; commands && k < held_.size(); ++k) {
      const int s = stations_[static_cast<size_t>(k)];
      if (s >= lo && s < hi) rhs[s - lo] += 2.0 * held_(k);
    }
    const double* ai = t.a_inv.data() + lo;
    const double* as = t.a_sub.data() + lo;
    if (t.a_sub_from_k) {
      double* asl = scratch.a_sub_buf.data() + 1;
      for (int l = 0; l <= rows; ++l) asl[l] = t.SubOfA(ks[l]);
      as = asl;
    }
    double* w = scratch.w_buf.data() + 1;
    double* wn = scratch.w_next_buf.data() + 1;
    w[-1] = w[rows] = wn[-1] = wn[rows] = 0.0;
    if (!t.cubic) {
      for (int l = 0; l < rows; ++l) w[l] = ai[l] * rhs[l];
      for (int k = 1; k < sweeps; ++k) {
        for (int l = 0; l < rows; ++l) {
          wn[l] = ai[l] * (rhs[l] - (as[l] * w[l - 1] + as[l + 1] * w[l + 1]));
        }
        std::swap(w, wn);
      }
    } else {
      double* k3s = scratch.k3_buf.data() + 1;
      for (int l = 0; l <= rows; ++l) k3s[l] = t.K3Of(ks[l]);
      w = t.gradient ? t.CubicSweeps<true>(scratch, lo, rows, b - lo, e - lo, sweeps, h, rhs, as,
                                           k3s, p1, p2, sums)
                     : t.CubicSweeps<false>(scratch, lo, rows, b - lo, e - lo, sweeps, h, rhs, as,
                                            k3s, p1, p2, sums);
      for (int l = b - lo; l < e - lo; ++l) out[lo + l] = w[l];
    }
    // y += h v + w, a = 2/h^2 w, v += 2/h w (Advance), into the next state.
    Tridiagonal::Update(e - b, h, acceleration, velocity, y + b, v + b, w + (b - lo), y_out + b,
                        a_out != nullptr ? a_out + b : nullptr, v_out + b);
  }
}

StepStatus NewmarkPlant::StepJacobi() {
  Tridiagonal& t = *tri_;
  StepStatus status;
  if (!t.cubic) {
    if (prepared_) {
      // Only the rows the commands reach: a row's w after `sweeps` sweeps depends on the
      // right-hand side within sweeps - 1 rows, and the command enters it at the station's row
      // alone. Each window repeats the full pass's arithmetic for its rows, so the result is the
      // full pass's to the bit (NewmarkPlantTest.PreparedStepIsTheFullStepToTheBit).
      for (const int s : stations_) {
        JacobiRows(std::max(0, s - t.sweeps), std::min(t.n, s + t.sweeps + 1), t.sweeps,
                   /*commands=*/true, nullptr, nullptr, nullptr, nullptr);
      }
      prepared_ = false;
    } else {
      JacobiPass(t.sweeps, nullptr, nullptr, nullptr, nullptr);
    }
    status.iterations = 1;
    y_.swap(y_next_);
    v_.swap(v_next_);
    a_.swap(a_next_);
    return status;
  }
  // Cubic: passes of t.cubic_sweeps sweeps, the first from the predictor 2 w_k-1 - w_k-2 (or
  // w_k-1, or 0, as far as the last steps are known), each further one from the previous pass's
  // iterate, until the Newton criterion holds; Newton (CHOLMOD) when kMaxCubicSweeps do not do.
  const double tolerance = options_.newton_tolerance;
  const double* p1 = t.valid >= 1 ? t.history[t.h1].data() : nullptr;
  const double* p2 = t.valid >= 2 ? t.history[t.h2].data() : nullptr;
  int out = t.out;
  int spare = t.h2;  // w_k-2 is not needed after the first pass.
  int total = 0;
  bool newton = false;
  for (;;) {
    const int sweeps = t.cubic_sweeps;
    double sums[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
    if (prepared_ && sweeps == t.prepared_sweeps) {
      // Prepare did this pass without the commands: redo the chunks whose rows or criterion
      // the commands reach (within sweeps + 1 rows of a station: the sweeps, then the residual),
      // each exactly as the full pass does it, and add the chunks' sums in the same order, so
      // the pass and its criterion are the full pass's to the bit.
      const int reach = sweeps + 2;
      for (const int st : stations_) {
        const int c0 = std::max(0, st - reach) / Tridiagonal::kChunk;
        const int c1 = std::min(t.n - 1, st + reach) / Tridiagonal::kChunk;
        for (int c = c0; c <= c1; ++c) t.chunk_redo[static_cast<size_t>(c)] = 1;
      }
      for (const int st : stations_) {
        const int c0 = std::max(0, st - reach) / Tridiagonal::kChunk;
        const int c1 = std::min(t.n - 1, st + reach) / Tridiagonal::kChunk;
        for (int c = c0; c <= c1; ++c) {
          if (t.chunk_redo[static_cast<size_t>(c)] == 0) continue;  // done for another station
          t.chunk_redo[static_cast<size_t>(c)] = 0;
          double* chunk = t.chunk_sums[static_cast<size_t>(c)].data();
          std::fill(chunk, chunk + 5, 0.0);
          const int b = c * Tridiagonal::kChunk;
          JacobiRows(b, std::min(t.n, b + Tridiagonal::kChunk), sweeps, /*commands=*/true, p1, p2,
                     t.history[out].data(), chunk);
        }
      }
      t.AddChunkSums(sums);
    } else {
      JacobiPass(sweeps, p1, p2, t.history[out].data(), sums);
    }
    prepared_ = false;
    total += sweeps;
    const double scale2 = std::max({sums[1], sums[2], sums[3]});
    status.iterations = total;
    status.residual = scale2 > 0.0 ? std::sqrt(sums[0] / scale2) : 0.0;
    status.converged = status.residual <= tolerance;
    if (status.converged) {
      // One sweep fewer would have done (the iterate before the last met the criterion): take
      // one fewer from the next step on, unless a pass failed in the last kSteadySteps steps.
      if (t.steady_steps < Tridiagonal::kSteadySteps) ++t.steady_steps;
      if (sweeps > 1 && t.steady_steps >= Tridiagonal::kSteadySteps &&
          sums[4] <= tolerance * tolerance * scale2) {
        --t.cubic_sweeps;
      }
      break;
    }
    t.steady_steps = 0;
    t.cubic_sweeps = std::min(sweeps + 1, Tridiagonal::kMaxCubicSweeps);
    if (!std::isfinite(status.residual) || total >= Tridiagonal::kMaxCubicSweeps) {
      newton = true;
      break;
    }
    p1 = t.history[out].data();
    p2 = nullptr;
    std::swap(out, spare);
  }
  if (newton) {
    // Newton (CHOLMOD) from the last sweep, on the old state.
    work_ = 2.0 * y_ + rhs_velocity_factor_ * v_;
    rhs_.noalias() = rhs_stiffness_.transpose() * work_;
    if (rhs_damping_.nonZeros() > 0) rhs_.noalias() -= rhs_damping_.transpose() * v_;
    for (Eigen::Index i = 0; i < held_.size(); ++i) {
      rhs_(stations_[static_cast<size_t>(i)]) += 2.0 * held_(i);
    }
    increment_ = t.history[out];
    const StepStatus solved = SolveNonlinear(/*from_increment=*/true);
    status.converged = solved.converged;
    status.iterations = total + solved.iterations;
    status.residual = solved.residual;
    Advance(increment_);
    t.history[out] = increment_;
  } else {
    y_.swap(y_next_);
    v_.swap(v_next_);
    a_from_increment_ = true;  // history[out], w_k, becomes history[h1] below
  }
  // w_k is history[out]; w_k-1 becomes w_k-2; the third buffer is the next pass's output.
  const int old_h1 = t.h1;
  t.h2 = old_h1;
  t.h1 = out;
  t.out = 3 - old_h1 - out;
  t.valid = std::min(t.valid + 1, 2);
  return status;
}

double NewmarkPlant::CubicEnergy() const {
  double sum = 0.0;
  for (const Spring& s : springs_) {
    const double e = Elongation(s, y_);
    sum += 0.25 * s.k3 * (e * e) * (e * e);
  }
  return sum;
}

double NewmarkPlant::Energy() const {
  return 0.5 * QuadraticForm(mass_, v_) + 0.5 * QuadraticForm(stiffness_, y_) + CubicEnergy();
}

Eigen::VectorXd NewmarkPlant::ModalCoordinates(const Eigen::MatrixXd& phi_r) const {
  if (phi_r.rows() != dof()) {
    throw std::invalid_argument(fmt::format(
        "NewmarkPlant::ModalCoordinates: phi_r has {} rows, expected N = {}", phi_r.rows(), dof()));
  }
  const Eigen::Index r = phi_r.cols();
  Eigen::VectorXd x(2 * r);
  x.head(r) = phi_r.transpose() * (structure_mass_ * y_);
  x.tail(r) = phi_r.transpose() * (structure_mass_ * v_);
  return x;
}

void NewmarkPlant::ModalStateInto(const Eigen::MatrixXd& mass_phi, Eigen::VectorXd& out) const {
  const Eigen::Index r = mass_phi.cols();
  if (out.size() != 2 * r) out.resize(2 * r);
  if (modal_ready_ && &mass_phi == projection_) {
    out = prepared_modal_;  // Prepare projected this state, with the same arithmetic
    return;
  }
  out.setZero();
  for (int at = 0; at < static_cast<int>(mass_phi.rows()); at += kProjectionRows) {
    ProjectRows(mass_phi, at,
                std::min<int>(static_cast<int>(mass_phi.rows()), at + kProjectionRows), out.data(),
                out.data() + r);
  }
}

void NewmarkPlant::ProjectRows(const Eigen::MatrixXd& mass_phi, int b, int e, double* q,
                               double* qd) const {
  // Blocks of rows small enough that y, v and the block stay in cache across the r columns;
  // the registered matrix from its copy with each block's columns contiguous (one stream per
  // block for the prefetcher instead of r short ones). The sums do not depend on the layout.
  const Eigen::Index r = mass_phi.cols();
  if (&mass_phi == projection_) {
    DualColumnSums(blocked_.data() + static_cast<Eigen::Index>(b) * r, e - b, r, e - b,
                   y_.data() + b, v_.data() + b, q, qd);
  } else {
    DualColumnSums(mass_phi.data() + b, mass_phi.rows(), r, e - b, y_.data() + b, v_.data() + b, q,
                   qd);
  }
}

void NewmarkPlant::SetProjection(const Eigen::MatrixXd* mass_phi) {
  if (mass_phi != nullptr && mass_phi->rows() != dof()) {
    throw std::invalid_argument(
        fmt::format("NewmarkPlant::SetProjection: mass_phi has {} rows, expected N = {}",
                    mass_phi->rows(), dof()));
  }
  projection_ = mass_phi;
  modal_ready_ = false;
  prepared_modal_ = Eigen::VectorXd::Zero(mass_phi != nullptr ? 2 * mass_phi->cols() : 0);
  blocked_.clear();
  block_modal_.clear();
  if (mass_phi == nullptr) return;
  const Eigen::Index n = mass_phi->rows(), r = mass_phi->cols();
  blocked_.resize(static_cast<size_t>(n * r));
  block_modal_.assign(static_cast<size_t>((n + kProjectionRows - 1) / kProjectionRows * 2 * r),
                      0.0);
  for (Eigen::Index b = 0; b < n; b += kProjectionRows) {
    const Eigen::Index len = std::min<Eigen::Index>(kProjectionRows, n - b);
    for (Eigen::Index j = 0; j < r; ++j) {
      for (Eigen::Index i = 0; i < len; ++i) {
        blocked_[static_cast<size_t>(b * r + j * len + i)] = (*mass_phi)(b + i, j);
      }
    }
  }
}

Eigen::MatrixXd NewmarkPlant::MassTimes(const Eigen::MatrixXd& x) const {
  if (x.rows() != dof()) {
    throw std::invalid_argument(
        fmt::format("NewmarkPlant::MassTimes: x has {} rows, expected N = {}", x.rows(), dof()));
  }
  return structure_mass_ * x;
}

}  // namespace dofc::sim
