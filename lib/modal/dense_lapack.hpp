#pragma once

#include <Eigen/Core>

namespace dofc::modal {

/// Thin wrappers around the LAPACK drivers (through LAPACKE, linked against the system's
/// liblapack.so.3 / libblas.so.3: on Debian with libopenblas-dev, OpenBLAS) that the dense
/// modal and closed-loop analyses use. Each returns false when the driver reports a failure
/// (info != 0); outputs are then unspecified. Matrices are column-major Eigen matrices.

/// All eigenpairs of the symmetric tridiagonal matrix with diagonal `d` (n) and sub-diagonal
/// `e` (n - 1), by MRRR (dstemr), O(n^2): eigenvalues ascending, orthonormal eigenvectors in
/// the columns of `vectors` (n x n).
bool TridiagonalEigen(const Eigen::VectorXd& d, const Eigen::VectorXd& e, Eigen::VectorXd& values,
                      Eigen::MatrixXd& vectors);

/// All eigenpairs of the symmetric matrix `a` (only its lower triangle is read), by divide and
/// conquer (dsyevd): eigenvalues ascending, orthonormal eigenvectors. `a` is overwritten by the
/// eigenvectors (pass by value to keep the input).
bool SymmetricEigen(Eigen::MatrixXd& a, Eigen::VectorXd& values);

/// All eigenpairs of K x = lambda M x, K symmetric, M symmetric positive definite (lower
/// triangles read), by dsygvd (what scipy.linalg.eigh(K, M) calls): eigenvalues ascending,
/// M-orthonormal eigenvectors overwrite `k`; `m` is overwritten by its Cholesky factor.
bool GeneralizedSymmetricEigen(Eigen::MatrixXd& k, Eigen::MatrixXd& m, Eigen::VectorXd& values);

/// Eigenvalues of the general real square matrix `a` (n x n) by dgeev (balancing, Hessenberg
/// reduction, multishift QR with aggressive early deflation), and its right eigenvectors when
/// `vectors` is not null: column j of `*vectors` (n x n, complex) belongs to `values(j)`, has
/// Euclidean norm 1 and its largest entry real (LAPACK's normalisation); a conjugate pair of
/// eigenvalues gets conjugate vectors. `a` is overwritten.
bool NonsymmetricEigen(Eigen::MatrixXd& a, Eigen::VectorXcd& values,
                       Eigen::MatrixXcd* vectors = nullptr);

/// Eigenvalues of `a` (n x n) by sgeev, in single precision (about twice as fast as dgeev, each
/// value accurate to about 1e-7 |a|): the start values for a refinement in double precision.
/// A conjugate pair is stored as LAPACK stores it, Im > 0 first; a real value has Im exactly 0.
/// Returns false when sgeev fails or an entry of `a` does not fit in a float.
bool NonsymmetricEigenvaluesSingle(const Eigen::MatrixXd& a, Eigen::VectorXcd& values);

/// c = a b by the system BLAS's dgemm (what the dense solvers above run on). Returns false when
/// the sizes disagree (a.cols() != b.rows()) or do not fit LAPACK's integers; c is then unchanged.
/// `c` must not alias `a` or `b`.
bool MatrixProduct(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, Eigen::MatrixXd& c);

}  // namespace dofc::modal
