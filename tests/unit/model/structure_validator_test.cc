#include "model/structure_validator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <limits>
#include <random>

#include "model/chain.hpp"
#include "model/input_error.hpp"

namespace dofc::model {
namespace {

using ::testing::HasSubstr;

Structure FromDense(const Eigen::MatrixXd& m, const Eigen::MatrixXd& k) {
  Structure s;
  s.name = "test";
  s.source = "test.pbtxt";
  s.mass = m.sparseView();
  s.stiffness = k.sparseView();
  return s;
}

std::string ErrorOf(const Structure& s, const ValidationOptions& o = {}) {
  try {
    ValidateStructure(s, o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(StructureValidator, AcceptsThesisChains) {
  for (auto b : {ChainSpec::Boundary::kFixedFixed, ChainSpec::Boundary::kFixedFree,
                 ChainSpec::Boundary::kFreeFree}) {
    EXPECT_EQ(ErrorOf(MakeChain({10, {1.0}, {10.0}, b})), "");
  }
}

TEST(StructureValidator, DimensionMismatch) {
  EXPECT_THAT(ErrorOf(FromDense(Eigen::MatrixXd::Identity(3, 3), Eigen::MatrixXd::Identity(4, 4))),
              HasSubstr("dimension mismatch: K is 4x4 but M is 3x3"));
  Structure s = FromDense(Eigen::MatrixXd::Identity(3, 3), Eigen::MatrixXd::Identity(3, 3));
  s.damping = Eigen::MatrixXd::Identity(3, 2).sparseView();
  EXPECT_THAT(ErrorOf(s), HasSubstr("D is 3x2, expected a square matrix"));
}

TEST(StructureValidator, NamesWorstAsymmetricEntry) {
  Eigen::MatrixXd k = 4.0 * Eigen::MatrixXd::Identity(3, 3);
  k(0, 1) = -1.0;
  k(1, 0) = -1.0;
  k(2, 1) = -2.0;  // K(3,2) = -2 but K(2,3) = 0: worse than nothing else
  k(1, 2) = 0.0;
  EXPECT_THAT(ErrorOf(FromDense(Eigen::MatrixXd::Identity(3, 3), k)),
              HasSubstr("K is not symmetric: K(3,2) = -2 but K(2,3) = 0"));
}

TEST(StructureValidator, RefusesNonFinite) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Identity(2, 2);
  m(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(ErrorOf(FromDense(m, Eigen::MatrixXd::Identity(2, 2))),
              HasSubstr("M(2,2) = nan is not finite"));
}

TEST(StructureValidator, MassMustBePositiveDefinite) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Identity(2, 2);
  m(1, 1) = 0.0;
  EXPECT_THAT(ErrorOf(FromDense(m, Eigen::MatrixXd::Identity(2, 2))),
              HasSubstr("M is not positive definite: diagonal entry M(2,2) = 0"));
  Eigen::MatrixXd indefinite(2, 2);
  indefinite << 1, 2, 2, 1;  // eigenvalues 3 and -1
  EXPECT_THAT(ErrorOf(FromDense(indefinite, Eigen::MatrixXd::Identity(2, 2))),
              HasSubstr("M is not positive definite: smallest eigenvalue -1"));
}

TEST(StructureValidator, StiffnessAndDampingMustBeSemidefinite) {
  Eigen::MatrixXd k(2, 2);
  k << 1, 2, 2, 1;
  EXPECT_THAT(ErrorOf(FromDense(Eigen::MatrixXd::Identity(2, 2), k)),
              HasSubstr("K is not positive semidefinite: smallest eigenvalue -1"));
  Structure s = FromDense(Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(2, 2));
  Eigen::MatrixXd d(2, 2);
  d << 1, 0, 0, -0.5;
  s.damping = d.sparseView();
  s.damping_model.kind = DampingModel::Kind::kExplicit;
  EXPECT_THAT(ErrorOf(s),
              HasSubstr("D is not positive semidefinite: diagonal entry D(2,2) = -0.5"));
}

TEST(StructureValidator, LargerDenseUsesFactorisation) {
  // N above the exact-eigenvalue limit: the LDL^T pivot decides.
  const Eigen::Index n = kExactEigenLimit + 10;
  Eigen::MatrixXd k =
      Eigen::MatrixXd(MakeChain({n, {1.0}, {1.0}, ChainSpec::Boundary::kFixedFixed}).stiffness);
  k(0, n - 1) = k(n - 1, 0) = -3.0;  // makes K indefinite while keeping a positive diagonal
  EXPECT_THAT(ErrorOf(FromDense(Eigen::MatrixXd::Identity(n, n), k)),
              HasSubstr("K is not positive semidefinite: LDL^T pivot"));
}

// Issue 19: a diagonal M is decided by its diagonal (no dense eigen- or LDL^T factorisation),
// with the dense checks' tolerance: a mass below it is refused at every size as before.
TEST(StructureValidator, DiagonalMassKeepsTheDenseDecision) {
  for (Eigen::Index n : {Eigen::Index{20}, kExactEigenLimit + 10}) {
    const Structure chain = MakeChain({n, {1.0}, {1.0}, ChainSpec::Boundary::kFixedFixed});
    EXPECT_EQ(ErrorOf(chain), "");
    Structure tiny = chain;
    tiny.mass.coeffRef(3, 3) = 1e-20;  // positive, but below 1e-9 x the largest mass
    const std::string e = ErrorOf(tiny);
    EXPECT_THAT(e, HasSubstr("M is not positive definite"));
    EXPECT_THAT(
        e, HasSubstr(n <= kExactEigenLimit ? "smallest eigenvalue 1e-20" : "LDL^T pivot 1e-20"));
  }
}

// Issue 19: a sparse LDL^T of a shifted matrix decides definiteness when it proves it with a
// margin, and the dense checks decide otherwise: the decision stays the dense one's. Full
// (consistent-mass-like) M and K with a smallest eigenvalue placed around the tolerance
// (1e-9 x the largest diagonal entry), seeded random eigenvectors.
TEST(StructureValidator, SparseProofKeepsTheDenseDecision) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::Index n = 40;
  Eigen::MatrixXd x(n, n);
  for (Eigen::Index i = 0; i < n * n; ++i) x(i) = g(rng);
  const Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(x).householderQ();
  auto with_smallest = [&](double lambda_min) {
    Eigen::VectorXd l = Eigen::VectorXd::LinSpaced(n, 1.0, 2.0);
    l(0) = lambda_min;
    return Eigen::MatrixXd(q * l.asDiagonal() * q.transpose());
  };
  const Eigen::MatrixXd spd = with_smallest(1.0);
  for (double factor : {-3.0, 0.5, 0.99, 1.01, 1.6, 3.0, 1e3}) {
    SCOPED_TRACE(::testing::Message() << "lambda_min = " << factor << " x tolerance");
    const Eigen::MatrixXd a = with_smallest(factor * 1e-9 * 2.0);  // diagonal entries <= 2
    const double tol = 1e-9 * a.diagonal().cwiseAbs().maxCoeff();
    const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(a).eigenvalues()(0);
    const std::string m_error = ErrorOf(FromDense(a, spd));
    const std::string k_error = ErrorOf(FromDense(spd, a));
    EXPECT_EQ(m_error.empty(), lmin > tol) << m_error;
    EXPECT_EQ(k_error.empty(), lmin >= -tol) << k_error;
    if (!m_error.empty()) {
      EXPECT_THAT(m_error, HasSubstr("M is not positive definite"));
    }
  }
}

TEST(StructureValidator, ModalDampingRatiosMustBeNonNegative) {
  Structure s = MakeChain({3, {1.0}, {1.0}, ChainSpec::Boundary::kFixedFixed});
  s.damping_model.kind = DampingModel::Kind::kModal;
  s.damping_model.ratios = {0.01, -0.02};
  EXPECT_THAT(ErrorOf(s), HasSubstr("modal damping ratio 2 = -0.02 must be finite and >= 0"));
}

// A matrix with no stored entries (all zeros, pruned by sparseView) has an empty coeffs(): its
// maxCoeff() in the symmetry check was a SIGSEGV.
TEST(StructureValidator, MatricesWithNoStoredEntriesAreCheckedWithoutCrashing) {
  const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(2, 2);
  Structure s = FromDense(Eigen::MatrixXd::Identity(2, 2), zero);
  ASSERT_EQ(s.stiffness.nonZeros(), 0);
  EXPECT_EQ(ErrorOf(s), "") << "K = 0 is positive semidefinite";
  s.damping = SparseMatrix(2, 2);
  s.damping_model.kind = DampingModel::Kind::kExplicit;
  EXPECT_EQ(ErrorOf(s), "") << "D = 0 is positive semidefinite";
  EXPECT_EQ(ErrorOf(FromDense(zero, zero)),
            "Structure 'test.pbtxt': M is not positive definite: diagonal entry M(1,1) = 0; every "
            "DOF needs a positive mass (a massless DOF must be condensed out)");
}

// Found by the fuzzer: a stiffness of 1e308 lost mode 1 to rounding ("omega_1 = 0"), a mass of
// 4.9e-324 made the dense eigensolver fail (exit 1).
TEST(StructureValidator, EntriesOutsideTheNumericRangeAreRefused) {
  Eigen::MatrixXd k = Eigen::MatrixXd::Identity(2, 2);
  k(1, 1) = 1e308;
  EXPECT_EQ(ErrorOf(FromDense(Eigen::MatrixXd::Identity(2, 2), k)),
            "Structure 'test.pbtxt': K(2,2) = 1e+308 is outside [1e-100, 1e+100] in magnitude: "
            "products of such entries overflow or underflow and the modes are lost; check the "
            "units of the model or its export");
  EXPECT_THAT(ErrorOf(FromDense(4.9e-324 * Eigen::MatrixXd::Identity(2, 2),
                                Eigen::MatrixXd::Identity(2, 2))),
              HasSubstr("M(1,1) = 5e-324 is outside [1e-100, 1e+100]"));
}

TEST(DampingModel, RatioOfModeRepeatsTheLast) {
  DampingModel d;
  d.kind = DampingModel::Kind::kModal;
  d.ratios = {0.01, 0.02};
  EXPECT_DOUBLE_EQ(d.RatioOfMode(0), 0.01);
  EXPECT_DOUBLE_EQ(d.RatioOfMode(1), 0.02);
  EXPECT_DOUBLE_EQ(d.RatioOfMode(7), 0.02);
}

}  // namespace
}  // namespace dofc::model
