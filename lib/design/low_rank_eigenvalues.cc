#include "design/low_rank_eigenvalues.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include "design/low_rank_eigenvectors.hpp"
#include "modal/dense_lapack.hpp"

namespace dofc::design {
namespace {

using Complex = std::complex<double>;

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Farthest a value may move from its start, relative to |A|_F: about 100 times a
// single-precision solve's rounding.
constexpr double kMaxMove = 1e-5;

// One block of A0: [[a, b], [c, d]] on states (i, j), or the 1 x 1 block [a] on state i (j < 0).
struct Block {
  int i = 0, j = -1;
  double a = 0.0, b = 0.0, c = 0.0, d = 0.0;

  bool Single() const { return j < 0; }
  // det(A0_k - z I) and its derivative. A determinant that is exactly zero (z on an eigenvalue
  // of the block, to the last bit) is replaced by its rounding level, so that the block's
  // terms stay finite: z is then a converged value of a mode the feedback does not move, or
  // one step from it.
  void Det(Complex z, Complex& det, Complex& derivative) const {
    if (Single()) {
      det = a - z;
      derivative = -1.0;
      if (det == 0.0) det = kEps * std::max(std::abs(z), 1e-300);
    } else {
      det = (z - (a + d)) * z + (a * d - b * c);
      derivative = 2.0 * z - (a + d);
      if (det == 0.0) {
        det =
            kEps * std::max(std::norm(z) + std::abs(z) * std::abs(a + d) + std::abs(a * d - b * c),
                            1e-300);
      }
    }
  }
};

// One value being refined: real, or the pair z, conj(z) (Im z > 0).
struct Value {
  Eigen::Index at = 0;  // its index in `values`
  Complex start, z;
  bool real = false;
  double last_step = INFINITY;
  bool done = false;
};

// S(z) = I + V^T (A0 - zI)^-1 U = I + sum_k (F_k - z G_k) / det_k(z) for many z at once: column
// k of fg_ is vec F_k over vec G_k, F_k = V_k^T adj(A0_k) U_k and G_k = V_k^T U_k (F_k = V_k^T U_k,
// G_k = 0 for a 1 x 1 block), since adj(A0_k - zI) = adj(A0_k) - zI for a 2 x 2 block.
class Secular {
 public:
  // False when a block has more than two states.
  bool Build(const Eigen::MatrixXd& a0, const std::vector<std::vector<int>>& blocks,
             const Eigen::MatrixXd& u, const Eigen::MatrixXd& vt) {
    n_ = u.cols();
    blocks_.clear();
    for (const std::vector<int>& b : blocks) {
      Block k;
      if (b.size() == 1) {
        k.i = b[0];
        k.a = a0(k.i, k.i);
      } else if (b.size() == 2) {
        k.i = b[0];
        k.j = b[1];
        k.a = a0(k.i, k.i), k.b = a0(k.i, k.j), k.c = a0(k.j, k.i), k.d = a0(k.j, k.j);
      } else {
        return false;
      }
      blocks_.push_back(k);
    }
    const Eigen::Index n2 = n_ * n_;
    fg_ = Eigen::MatrixXd::Zero(2 * n2, static_cast<Eigen::Index>(blocks_.size()));
    for (Eigen::Index k = 0; k < fg_.cols(); ++k) {
      const Block& b = blocks_[static_cast<size_t>(k)];
      Eigen::Map<Eigen::MatrixXd> f(fg_.col(k).data(), n_, n_), g(fg_.col(k).data() + n2, n_, n_);
      if (b.Single()) {
        f = vt.col(b.i) * u.row(b.i);
      } else {  // adj [[a, b], [c, d]] = [[d, -b], [-c, a]]
        f = vt.col(b.i) * (b.d * u.row(b.i) - b.b * u.row(b.j)) +
            vt.col(b.j) * (b.a * u.row(b.j) - b.c * u.row(b.i));
        g = vt.col(b.i) * u.row(b.i) + vt.col(b.j) * u.row(b.j);
      }
    }
    return true;
  }

  const std::vector<Block>& blocks() const { return blocks_; }

  // S(z) for each z (s[a]), and when `ds` is not null S'(z) and sum_k det_k'(z)/det_k(z).
  bool Evaluate(const std::vector<Complex>& zs, std::vector<Eigen::MatrixXcd>& s,
                std::vector<Eigen::MatrixXcd>* ds, std::vector<Complex>* open_log) {
    const auto nk = static_cast<Eigen::Index>(blocks_.size());
    const auto na = static_cast<Eigen::Index>(zs.size());
    const Eigen::Index per = ds != nullptr ? 4 : 2;  // columns per z
    // Columns per*a ...: Re, Im of 1/det_k(z) (and of its derivative).
    coefficients_.resize(nk, per * na);
    if (open_log != nullptr) open_log->assign(zs.size(), 0.0);
    for (Eigen::Index a = 0; a < na; ++a) {
      const Complex z = zs[static_cast<size_t>(a)];
      double* c = coefficients_.data() + per * a * nk;
      Complex log_sum = 0.0;
      for (Eigen::Index k = 0; k < nk; ++k) {
        Complex det, derivative;
        blocks_[static_cast<size_t>(k)].Det(z, det, derivative);
        const Complex inv = 1.0 / det;
        c[k] = inv.real();
        c[nk + k] = inv.imag();
        if (ds != nullptr) {
          const Complex dinv = -derivative * inv * inv;
          log_sum += derivative * inv;
          c[2 * nk + k] = dinv.real();
          c[3 * nk + k] = dinv.imag();
        }
      }
      if (open_log != nullptr) (*open_log)[static_cast<size_t>(a)] = log_sum;
    }
    if (!modal::MatrixProduct(fg_, coefficients_, products_)) return false;
    const Eigen::Index n2 = n_ * n_, rows = products_.rows();
    s.resize(zs.size());
    if (ds != nullptr) ds->resize(zs.size());
    Eigen::MatrixXcd f(n_, n_), g(n_, n_), df(n_, n_), dg(n_, n_);
    for (Eigen::Index a = 0; a < na; ++a) {
      const Complex z = zs[static_cast<size_t>(a)];
      const double* col = products_.data() + per * a * rows;
      for (Eigen::Index e = 0; e < n2; ++e) {
        f(e) = Complex(col[e], col[rows + e]);
        g(e) = Complex(col[n2 + e], col[rows + n2 + e]);
      }
      s[static_cast<size_t>(a)] = Eigen::MatrixXcd::Identity(n_, n_) + f - z * g;
      if (ds == nullptr) continue;
      const double* col_d = col + 2 * rows;
      for (Eigen::Index e = 0; e < n2; ++e) {
        df(e) = Complex(col_d[e], col_d[rows + e]);
        dg(e) = Complex(col_d[n2 + e], col_d[rows + n2 + e]);
      }
      (*ds)[static_cast<size_t>(a)] = df - g - z * dg;
    }
    return true;
  }

 private:
  Eigen::Index n_ = 0;
  std::vector<Block> blocks_;
  Eigen::MatrixXd fg_, coefficients_, products_;
};

// trace(A) and trace(A^2) of A = A0 + U V^T: trace(A0) + trace(V^T U) and
// trace(A0^2) + 2 trace(V^T A0 U) + trace((V^T U)^2).
void Traces(const std::vector<Block>& kb, const Eigen::MatrixXd& u, const Eigen::MatrixXd& vt,
            double& trace1, double& trace2) {
  const Eigen::MatrixXd vtu = vt * u;
  trace1 = vtu.trace();
  trace2 = (vtu * vtu).trace();
  for (const Block& b : kb) {
    const auto ui = u.row(b.i).transpose();
    if (b.Single()) {
      trace1 += b.a;
      trace2 += b.a * b.a + 2.0 * b.a * vt.col(b.i).dot(ui);
    } else {
      const auto uj = u.row(b.j).transpose();
      trace1 += b.a + b.d;
      trace2 += b.a * b.a + 2.0 * b.b * b.c + b.d * b.d;
      trace2 += 2.0 * (vt.col(b.i).dot(b.a * ui + b.b * uj) + vt.col(b.j).dot(b.c * ui + b.d * uj));
    }
  }
}

}  // namespace

bool LowRankEigenvaluesPay(Eigen::Index m, Eigen::Index n) { return 4 * n * n <= m; }

bool LowRankEigenvalues(const Eigen::MatrixXd& a0, const std::vector<std::vector<int>>& blocks,
                        const Eigen::MatrixXd& u, const Eigen::MatrixXd& vt, double a_norm,
                        Eigen::VectorXcd& values, LowRankEigenvalueStats* stats) {
  const Eigen::Index m = a0.rows();
  const Eigen::Index n = u.cols();
  if (!(a_norm > 0.0) || !std::isfinite(a_norm) || a0.cols() != m || u.rows() != m ||
      vt.rows() != n || vt.cols() != m || values.size() != m || !values.allFinite()) {
    return false;
  }
  Secular secular;
  if (!secular.Build(a0, blocks, u, vt)) return false;

  // The values to step: each real one, and the first of each pair.
  std::vector<Value> todo;
  for (Eigen::Index i = 0; i < m; ++i) {
    const Complex v = values(i);
    if (v.imag() == 0.0) {
      todo.push_back({i, v, v, true});
    } else if (v.imag() > 0.0) {
      if (i + 1 >= m || values(i + 1) != std::conj(v)) return false;  // not LAPACK's layout
      todo.push_back({i, v, v, false});
      ++i;
    } else {
      return false;
    }
  }

  LowRankEigenvalueStats local;
  LowRankEigenvalueStats& st = stats != nullptr ? *stats : local;
  st = {};
  std::vector<size_t> active;
  std::vector<Complex> zs, open_log;
  std::vector<Eigen::MatrixXcd> ss, dss;
  for (int sweep = 0; sweep < kLowRankMaxSteps; ++sweep) {
    active.clear();
    zs.clear();
    for (size_t i = 0; i < todo.size(); ++i) {
      if (todo[i].done) continue;
      active.push_back(i);
      zs.push_back(todo[i].z);
    }
    if (active.empty()) break;
    ++st.sweeps;
    st.steps += static_cast<long>(active.size());
    if (!secular.Evaluate(zs, ss, &dss, &open_log)) return false;
    for (size_t a = 0; a < active.size(); ++a) {
      Value& v = todo[active[a]];
      const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(ss[a]);
      Complex w = 1.0 / (open_log[a] + lu.solve(dss[a]).trace());
      if (v.real) w = Complex(w.real(), 0.0);
      if (!std::isfinite(w.real()) || !std::isfinite(w.imag())) return false;
      v.z -= w;
      if (!v.real && !(v.z.imag() > 0.0)) return false;  // a pair that is not one
      // Converged: a step at rounding level, or a small one no longer shrinking quadratically
      // (the determinant's own rounding).
      // Or a small step in the quadratic regime whose successor, predicted as
      // (h / h_last^2) h^2, is below rounding: that sweep would not move the value.
      const double h = std::abs(w), scale = std::abs(v.z);
      const double next = h * (h / v.last_step) * (h / v.last_step);
      if (h <= 4.0 * kEps * scale || (h <= 1e-12 * scale && h > 0.25 * v.last_step) ||
          (std::isfinite(v.last_step) && h <= 1e-9 * scale && next <= kEps * scale)) {
        v.done = true;
      }
      v.last_step = h;
    }
  }
  for (const Value& v : todo) {
    if (!v.done || std::abs(v.z - v.start) > kMaxMove * a_norm) return false;
    values(v.at) = v.z;
    if (!v.real) values(v.at + 1) = std::conj(v.z);
  }
  if (!values.allFinite()) return false;
  std::vector<Eigen::Index> every(static_cast<size_t>(m));
  for (Eigen::Index i = 0; i < m; ++i) every[static_cast<size_t>(i)] = i;
  if (AnyTwoWithin(values, every, kLowRankSeparation * a_norm)) return false;
  double trace1 = 0.0, trace2 = 0.0;
  Traces(secular.blocks(), u, vt, trace1, trace2);
  Complex sum1 = 0.0, sum2 = 0.0;
  double mag1 = 0.0, mag2 = 0.0;
  for (Eigen::Index i = 0; i < m; ++i) {
    sum1 += values(i);
    sum2 += values(i) * values(i);
    mag1 += std::abs(values(i));
    mag2 += std::norm(values(i));
  }
  return std::abs(sum1 - trace1) <= 1e-9 * mag1 && std::abs(sum2 - trace2) <= 1e-9 * mag2;
}

std::vector<size_t> BatchedLowRankEigenvectors(const Eigen::MatrixXd& a0,
                                               const std::vector<std::vector<int>>& blocks,
                                               const Eigen::MatrixXd& u, const Eigen::MatrixXd& vt,
                                               const Eigen::VectorXcd& values,
                                               const std::vector<Eigen::Index>& wanted,
                                               double a_norm, Eigen::MatrixXcd& vectors) {
  const Eigen::Index m = a0.rows();
  vectors.resize(m, static_cast<Eigen::Index>(wanted.size()));
  std::vector<size_t> missed;
  Secular secular;
  std::vector<Complex> shifts;
  // The shift: the eigenvalue plus a rounding-level offset, as LowRankEigenvectors takes it.
  const double offset = 64.0 * kEps * a_norm;
  for (Eigen::Index i : wanted) shifts.push_back(values(i) + Complex(offset, offset));
  std::vector<Eigen::MatrixXcd> ss;
  if (!secular.Build(a0, blocks, u, vt) || !secular.Evaluate(shifts, ss, nullptr, nullptr)) {
    for (size_t k = 0; k < wanted.size(); ++k) missed.push_back(k);
    return missed;
  }
  const std::vector<Block>& kb = secular.blocks();
  // 1 / det_k(sigma) of every block, for the block solves of one shift.
  std::vector<Complex> inv_det(kb.size());
  // x <- (A0 - sigma I)^-1 x, block by block: (A0_k - sigma I)^-1 = (adj(A0_k) - sigma I) / det_k.
  auto block_solve = [&kb, &inv_det](Complex sigma, Eigen::VectorXcd& x) {
    for (size_t k = 0; k < kb.size(); ++k) {
      const Block& b = kb[k];
      if (b.Single()) {
        x(b.i) *= inv_det[k];
      } else {
        const Complex p = x(b.i), q = x(b.j);
        x(b.i) = ((b.d - sigma) * p - b.b * q) * inv_det[k];
        x(b.j) = ((b.a - sigma) * q - b.c * p) * inv_det[k];
      }
    }
  };
  const Eigen::MatrixXcd uc = u.cast<Complex>();
  Eigen::VectorXcd start(m);
  for (Eigen::Index i = 0; i < m; ++i) {
    // Deterministic and with no zero component, so it is not orthogonal to an eigenvector
    // supported on a few states.
    start(i) = Complex(1.0 + 0.5 * std::sin(0.7 * static_cast<double>(i) + 0.3), 0.0);
  }
  Eigen::VectorXcd x(m), w(m), r(m);
  for (size_t k = 0; k < wanted.size(); ++k) {
    const Complex sigma = shifts[k], lambda = values(wanted[k]);
    const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(ss[k]);
    for (size_t j = 0; j < kb.size(); ++j) {
      Complex det, derivative;
      kb[j].Det(sigma, det, derivative);
      inv_det[j] = 1.0 / det;
    }
    // Two steps of inverse iteration, each by the Woodbury identity:
    // (P + U V^T)^-1 x = P^-1 x - P^-1 U S^-1 V^T P^-1 x, P = A0 - sigma I, S = S(sigma).
    x = start;
    bool ok = true;
    for (int iteration = 0; iteration < 2 && ok; ++iteration) {
      block_solve(sigma, x);
      w.noalias() = uc * lu.solve(vt * x);
      block_solve(sigma, w);
      x -= w;
      const double norm = x.norm();
      ok = norm > 0.0 && std::isfinite(norm);
      if (ok) x /= norm;
    }
    if (ok) {  // r = A0 x + U V^T x - lambda x
      r.noalias() = uc * (vt * x);
      for (const Block& b : kb) {
        if (b.Single()) {
          r(b.i) += (b.a - lambda) * x(b.i);
        } else {
          const Complex p = x(b.i), q = x(b.j);
          r(b.i) += (b.a - lambda) * p + b.b * q;
          r(b.j) += b.c * p + (b.d - lambda) * q;
        }
      }
      ok = r.norm() <= kLowRankResidual * a_norm;
    }
    if (ok) {
      vectors.col(static_cast<Eigen::Index>(k)) = x;
    } else {
      missed.push_back(k);
    }
  }
  return missed;
}

}  // namespace dofc::design
