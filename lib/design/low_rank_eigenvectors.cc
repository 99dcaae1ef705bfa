#include "design/low_rank_eigenvectors.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

namespace dofc::design {
namespace {

using Complex = std::complex<double>;
using SmallMatrix =
    Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic, 0, kLowRankMaxBlock, kLowRankMaxBlock>;

// P = A0 - sigma I, inverted block by block (blocks of at most kLowRankMaxBlock: explicit
// inverses are cheaper to apply than a factorisation's solves at this size).
class BlockShift {
 public:
  BlockShift(const Eigen::MatrixXd& a0, const std::vector<std::vector<int>>& blocks)
      : a0_(a0), blocks_(blocks) {
    size_t total = 0;
    for (const std::vector<int>& b : blocks) total += b.size() * b.size();
    inverse_.resize(total);
  }

  // Inverts every block of A0 - sigma I.
  void Shift(Complex sigma) {
    size_t at = 0;
    for (const std::vector<int>& b : blocks_) {
      const size_t s = b.size();
      Complex* inv = &inverse_[at];
      if (s == 1) {
        inv[0] = 1.0 / (a0_(b[0], b[0]) - sigma);
      } else if (s == 2) {
        const Complex p00 = a0_(b[0], b[0]) - sigma, p01 = a0_(b[0], b[1]);
        const Complex p10 = a0_(b[1], b[0]), p11 = a0_(b[1], b[1]) - sigma;
        const Complex det = p00 * p11 - p01 * p10;
        inv[0] = p11 / det;   // (0, 0)
        inv[1] = -p10 / det;  // (1, 0)
        inv[2] = -p01 / det;  // (0, 1)
        inv[3] = p00 / det;   // (1, 1)
      } else {
        SmallMatrix p(static_cast<Eigen::Index>(s), static_cast<Eigen::Index>(s));
        for (size_t q = 0; q < s; ++q) {
          for (size_t r = 0; r < s; ++r) {
            p(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(q)) = a0_(b[r], b[q]);
          }
          p(static_cast<Eigen::Index>(q), static_cast<Eigen::Index>(q)) -= sigma;
        }
        const SmallMatrix pinv = p.partialPivLu().inverse();
        for (size_t q = 0; q < s; ++q) {
          for (size_t r = 0; r < s; ++r) {
            inv[q * s + r] = pinv(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(q));
          }
        }
      }
      at += s * s;
    }
  }

  // x <- P^-1 x for each column of x.
  template <typename Matrix>
  void Solve(Matrix& x) const {
    Complex in[kLowRankMaxBlock];
    for (Eigen::Index c = 0; c < x.cols(); ++c) {
      size_t at = 0;
      for (const std::vector<int>& b : blocks_) {
        const size_t s = b.size();
        for (size_t r = 0; r < s; ++r) in[r] = x(b[r], c);
        for (size_t r = 0; r < s; ++r) {
          Complex sum = 0.0;
          for (size_t q = 0; q < s; ++q) sum += inverse_[at + q * s + r] * in[q];
          x(b[r], c) = sum;
        }
        at += s * s;
      }
    }
  }

  // y <- A0 x.
  void Multiply(const Eigen::VectorXcd& x, Eigen::VectorXcd& y) const {
    y.resize(x.size());
    for (const std::vector<int>& b : blocks_) {
      for (int r : b) {
        Complex sum = 0.0;
        for (int q : b) sum += a0_(r, q) * x(q);
        y(r) = sum;
      }
    }
  }

 private:
  const Eigen::MatrixXd& a0_;
  const std::vector<std::vector<int>>& blocks_;
  std::vector<Complex> inverse_;  // column-major s x s inverse of each block, in block order
};

}  // namespace

bool AnyTwoWithin(const Eigen::VectorXcd& values, const std::vector<Eigen::Index>& among,
                  double separation) {
  std::vector<Complex> w;
  w.reserve(among.size());
  for (Eigen::Index i : among) w.push_back(values(i));
  std::sort(w.begin(), w.end(), [](Complex x, Complex y) { return x.real() < y.real(); });
  // Any two within `separation` have real parts within it: compare each with its successors
  // while their real parts are that close.
  for (size_t i = 0; i < w.size(); ++i) {
    for (size_t j = i + 1; j < w.size() && w[j].real() - w[i].real() <= separation; ++j) {
      if (std::abs(w[j] - w[i]) <= separation) return true;
    }
  }
  return false;
}

bool LowRankEigenvectors(const Eigen::MatrixXd& a0, const std::vector<std::vector<int>>& blocks,
                         const Eigen::MatrixXd& u, const Eigen::MatrixXd& vt,
                         const Eigen::VectorXcd& values, const std::vector<Eigen::Index>& wanted,
                         double a_norm, Eigen::MatrixXcd& vectors) {
  const Eigen::Index m = a0.rows();
  const Eigen::Index n = u.cols();
  for (const std::vector<int>& b : blocks) {
    if (b.empty() || static_cast<int>(b.size()) > kLowRankMaxBlock) return false;
  }
  if (!(a_norm > 0.0) || !std::isfinite(a_norm)) return false;
  if (AnyTwoWithin(values, wanted, kLowRankSeparation * a_norm)) return false;

  vectors.resize(m, static_cast<Eigen::Index>(wanted.size()));
  const Eigen::MatrixXcd uc = u.cast<Complex>();
  Eigen::VectorXcd start(m);
  for (Eigen::Index i = 0; i < m; ++i) {
    // Deterministic and with no zero component, so it is not orthogonal to an eigenvector
    // supported on a few states.
    start(i) = Complex(1.0 + 0.5 * std::sin(0.7 * static_cast<double>(i) + 0.3), 0.0);
  }
  Eigen::VectorXcd ax(m);
  BlockShift p(a0, blocks);
  const double offset = 64.0 * std::numeric_limits<double>::epsilon() * a_norm;
  for (size_t k = 0; k < wanted.size(); ++k) {
    const Complex lambda = values(wanted[k]);
    p.Shift(lambda + Complex(offset, offset));
    Eigen::MatrixXcd y = uc;  // P^-1 U
    p.Solve(y);
    const Eigen::MatrixXcd s = Eigen::MatrixXcd::Identity(n, n) + vt * y;
    const Eigen::PartialPivLU<Eigen::MatrixXcd> s_lu(s);
    Eigen::VectorXcd x = start;
    for (int iteration = 0; iteration < 2; ++iteration) {
      p.Solve(x);
      x -= y * s_lu.solve(vt * x);
      const double norm = x.norm();
      if (!(norm > 0.0) || !std::isfinite(norm)) return false;
      x /= norm;
    }
    p.Multiply(x, ax);
    ax += uc * (vt * x) - lambda * x;
    if (!(ax.norm() <= kLowRankResidual * a_norm)) return false;
    vectors.col(static_cast<Eigen::Index>(k)) = x;
  }
  return true;
}

}  // namespace dofc::design
