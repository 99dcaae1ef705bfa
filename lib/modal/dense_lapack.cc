#include "modal/dense_lapack.hpp"

#include <lapacke.h>

#include <limits>
#include <vector>

namespace dofc::modal {
namespace {

lapack_int Int(Eigen::Index n) { return static_cast<lapack_int>(n); }

extern "C" void dgemm_(const char* transa, const char* transb, const lapack_int* m,
                       const lapack_int* n, const lapack_int* k, const double* alpha,
                       const double* a, const lapack_int* lda, const double* b,
                       const lapack_int* ldb, const double* beta, double* c, const lapack_int* ldc);

bool FitsLapackInt(Eigen::Index n) {
  return n >= 0 && n <= static_cast<Eigen::Index>(std::numeric_limits<lapack_int>::max() / 2);
}

}  // namespace

bool TridiagonalEigen(const Eigen::VectorXd& d, const Eigen::VectorXd& e, Eigen::VectorXd& values,
                      Eigen::MatrixXd& vectors) {
  const Eigen::Index n = d.size();
  if (!FitsLapackInt(n) || (n > 0 && e.size() != n - 1)) return false;
  values.resize(n);
  vectors.resize(n, n);
  if (n == 0) return true;
  Eigen::VectorXd diag = d;
  Eigen::VectorXd sub = Eigen::VectorXd::Zero(n);  // dstemr wants n entries (the last is work)
  sub.head(n - 1) = e;
  std::vector<lapack_int> support(static_cast<size_t>(2 * n));
  lapack_int found = 0;
  lapack_logical tryrac = 1;  // try for high relative accuracy where the matrix allows it
  const lapack_int info = LAPACKE_dstemr(LAPACK_COL_MAJOR, 'V', 'A', Int(n), diag.data(),
                                         sub.data(), 0.0, 0.0, 0, 0, &found, values.data(),
                                         vectors.data(), Int(n), Int(n), support.data(), &tryrac);
  return info == 0 && found == Int(n);
}

bool SymmetricEigen(Eigen::MatrixXd& a, Eigen::VectorXd& values) {
  const Eigen::Index n = a.rows();
  if (!FitsLapackInt(n) || a.cols() != n) return false;
  values.resize(n);
  if (n == 0) return true;
  return LAPACKE_dsyevd(LAPACK_COL_MAJOR, 'V', 'L', Int(n), a.data(), Int(n), values.data()) == 0;
}

bool GeneralizedSymmetricEigen(Eigen::MatrixXd& k, Eigen::MatrixXd& m, Eigen::VectorXd& values) {
  const Eigen::Index n = k.rows();
  if (!FitsLapackInt(n) || k.cols() != n || m.rows() != n || m.cols() != n) return false;
  values.resize(n);
  if (n == 0) return true;
  return LAPACKE_dsygvd(LAPACK_COL_MAJOR, 1, 'V', 'L', Int(n), k.data(), Int(n), m.data(), Int(n),
                        values.data()) == 0;
}

bool NonsymmetricEigen(Eigen::MatrixXd& a, Eigen::VectorXcd& values, Eigen::MatrixXcd* vectors) {
  const Eigen::Index n = a.rows();
  if (!FitsLapackInt(n) || a.cols() != n) return false;
  values.resize(n);
  if (vectors != nullptr) vectors->resize(n, n);
  if (n == 0) return true;
  Eigen::VectorXd re(n), im(n);
  Eigen::MatrixXd vr(vectors != nullptr ? n : 0, vectors != nullptr ? n : 0);
  const lapack_int info =
      LAPACKE_dgeev(LAPACK_COL_MAJOR, 'N', vectors != nullptr ? 'V' : 'N', Int(n), a.data(), Int(n),
                    re.data(), im.data(), nullptr, 1, vectors != nullptr ? vr.data() : nullptr,
                    vectors != nullptr ? Int(n) : 1);
  if (info != 0) return false;
  for (Eigen::Index i = 0; i < n; ++i) values(i) = {re(i), im(i)};
  if (vectors == nullptr) return true;
  // dgeev stores a pair lambda_j, lambda_j+1 = conj(lambda_j) (Im lambda_j > 0) as the real
  // and imaginary parts of v_j in columns j and j + 1.
  for (Eigen::Index j = 0; j < n; ++j) {
    if (im(j) > 0.0 && j + 1 < n) {
      vectors->col(j).real() = vr.col(j);
      vectors->col(j).imag() = vr.col(j + 1);
      vectors->col(j + 1) = vectors->col(j).conjugate();
      ++j;
    } else {
      vectors->col(j).real() = vr.col(j);
      vectors->col(j).imag().setZero();
    }
  }
  return true;
}

bool NonsymmetricEigenvaluesSingle(const Eigen::MatrixXd& a, Eigen::VectorXcd& values) {
  const Eigen::Index n = a.rows();
  if (!FitsLapackInt(n) || a.cols() != n) return false;
  values.resize(n);
  if (n == 0) return true;
  Eigen::MatrixXf work = a.cast<float>();
  if (!work.allFinite()) return false;  // out of single precision's range
  Eigen::VectorXf re(n), im(n);
  const lapack_int info = LAPACKE_sgeev(LAPACK_COL_MAJOR, 'N', 'N', Int(n), work.data(), Int(n),
                                        re.data(), im.data(), nullptr, 1, nullptr, 1);
  if (info != 0) return false;
  for (Eigen::Index i = 0; i < n; ++i) values(i) = {re(i), im(i)};
  return true;
}

bool MatrixProduct(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, Eigen::MatrixXd& c) {
  if (a.cols() != b.rows() || !FitsLapackInt(a.rows()) || !FitsLapackInt(a.cols()) ||
      !FitsLapackInt(b.cols())) {
    return false;
  }
  c.resize(a.rows(), b.cols());
  if (c.size() == 0) return true;
  if (a.cols() == 0) {
    c.setZero();
    return true;
  }
  const lapack_int rows = Int(a.rows()), cols = Int(b.cols()), inner = Int(a.cols());
  const double one = 1.0, zero = 0.0;
  dgemm_("N", "N", &rows, &cols, &inner, &one, a.data(), &rows, b.data(), &inner, &zero, c.data(),
         &rows);
  return true;
}

}  // namespace dofc::modal
