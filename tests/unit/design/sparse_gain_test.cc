// Communication-aware gains: the graph from a spec and the structure, and the best PSD gain on
// it against closed forms (full law; the 2-pair decentralized law as a 2-variable NNLS).
#include "design/sparse_gain.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "design/gain_synthesis.hpp"
#include "model/chain.hpp"
#include "model/input_error.hpp"

namespace dofc::design {
namespace {

using ::testing::HasSubstr;

struct Beam {
  model::Structure s;
  modal::ModalBasis basis;
  explicit Beam(Eigen::Index dof) {
    s = model::MakeChain({dof, {1.0}, {10.0}, model::ChainSpec::Boundary::kFixedFixed});
    s.damping_model.kind = model::DampingModel::Kind::kModal;
    s.damping_model.ratios = {0.005};
    basis = modal::ComputeModes(s, dof);
  }
  Eigen::MatrixXd Theta(const std::vector<int>& stations) const {
    return StationRows(basis, stations).leftCols(static_cast<Eigen::Index>(stations.size()));
  }
  Eigen::VectorXd Target(const std::vector<double>& xi) const {
    Eigen::VectorXd t(static_cast<Eigen::Index>(xi.size()));
    for (Eigen::Index i = 0; i < t.size(); ++i) {
      t(i) = 2.0 * xi[static_cast<size_t>(i)] * basis.omega_rad_s(i);
    }
    return t;
  }
};

void ExpectOnPatternAndPsd(const SparseGain& g, const CommunicationGraph& graph) {
  const Eigen::Index n = g.c.rows();
  EXPECT_EQ((g.c - g.c.transpose()).cwiseAbs().maxCoeff(), 0.0);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      if (!graph.Allowed(static_cast<int>(i), static_cast<int>(j))) {
        EXPECT_EQ(g.c(i, j), 0.0) << i << "," << j;
      }
    }
  }
  const double lmin =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(g.c, Eigen::EigenvaluesOnly).eigenvalues()(0);
  EXPECT_GE(lmin, -1e-12 * g.c.norm());
}

TEST(CommunicationGraph, NeighborsFollowTheStiffnessGraph) {
  const Beam b(30);
  const std::vector<int> st{3, 8, 14, 20, 27};
  const auto g1 = MakeCommunicationGraph("neighbors:1", b.s, st, "--communication");
  // 3's nearest is 8 (5 springs away); 8's is 3 (5 < 6); 14 is 6 from both 8 and 20: the tie
  // goes to the lower station, 8; 20's is 14 (6 < 7); 27's is 20.
  EXPECT_EQ(g1.edges, (std::vector<std::pair<int, int>>{{0, 1}, {1, 2}, {2, 3}, {3, 4}}));
  EXPECT_EQ(g1.messages_per_step(), 8);
  const auto full = MakeCommunicationGraph("full", b.s, st, "x");
  EXPECT_TRUE(full.full());
  EXPECT_EQ(full.messages_per_step(), 20);
  EXPECT_TRUE(MakeCommunicationGraph("decentralized", b.s, st, "x").edges.empty());
  const auto e = MakeCommunicationGraph("edges:3-27,14-8", b.s, st, "x");
  EXPECT_EQ(e.edges, (std::vector<std::pair<int, int>>{{0, 4}, {1, 2}}));
}

// Degraded mode keeps the graph: the survivors' spec holds exactly the edges between them,
// and building it again gives the same edges over the survivors.
TEST(CommunicationGraph, RestrictedSpecKeepsTheEdgesBetweenSurvivors) {
  const Beam b(30);
  const std::vector<int> st{3, 8, 14, 20, 27};
  const auto g1 = MakeCommunicationGraph("neighbors:1", b.s, st, "x");
  EXPECT_EQ(RestrictedSpec(g1, st, {3, 8, 20, 27}), "edges:3-8,20-27");
  const std::vector<int> live{3, 8, 20, 27};
  const auto again = MakeCommunicationGraph(RestrictedSpec(g1, st, live), b.s, live, "x");
  EXPECT_EQ(again.edges, (std::vector<std::pair<int, int>>{{0, 1}, {2, 3}}));
  EXPECT_EQ(RestrictedSpec(g1, st, {3, 14, 27}), "decentralized");
  EXPECT_EQ(RestrictedSpec(MakeCommunicationGraph("full", b.s, st, "x"), st, {8, 14}), "full");
}

TEST(CommunicationGraph, BadSpecsNameTheOriginAndTheStations) {
  const Beam b(10);
  try {
    MakeCommunicationGraph("edges:2-7", b.s, {2, 9}, "s.pbtxt:4: design.communication");
    FAIL();
  } catch (const model::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("s.pbtxt:4: design.communication: communication "
                                    "'edges:2-7': station 7 carries no pair"));
    EXPECT_THAT(e.what(), HasSubstr("(2, 9)"));
  }
  EXPECT_THROW(MakeCommunicationGraph("neighbors:0", b.s, {2, 9}, "x"), model::InputError);
  EXPECT_THROW(MakeCommunicationGraph("neighbors:2", b.s, {2, 9}, "x"), model::InputError);
  EXPECT_THROW(MakeCommunicationGraph("ring", b.s, {2, 9}, "x"), model::InputError);
  EXPECT_THROW(MakeCommunicationGraph("edges:2-2", b.s, {2, 9}, "x"), model::InputError);
}

TEST(SparseGain, FullGraphIsTheThesisLawExactly) {
  const Beam b(10);
  const std::vector<int> st{2, 9};
  const Gains g = SynthesizeGains(b.basis, st, b.Target({0.05, 0.025}), Eigen::VectorXd(), 1e8);
  const auto graph = MakeCommunicationGraph("full", b.s, st, "x");
  const SparseGain s = SynthesizeSparseGain(b.Theta(st), b.Target({0.05, 0.025}), graph);
  EXPECT_LT((s.c - g.rate).cwiseAbs().maxCoeff(), 1e-12 * g.rate.cwiseAbs().maxCoeff());
  EXPECT_LT(s.objective, 1e-12);
}

TEST(SparseGain, DecentralizedExample21IsTheTwoVariableNnls) {
  // min ||W (Theta^T diag(c) Theta - L) W||_F, c >= 0: a 2-variable non-negative least squares,
  // solved here in closed form (normal equations, then the faces c1 = 0 or c2 = 0).
  const Beam b(10);
  const std::vector<int> st{2, 9};
  const Eigen::MatrixXd th = b.Theta(st);
  const Eigen::VectorXd t = b.Target({0.05, 0.025});
  const Eigen::MatrixXd wt = t.cwiseSqrt().cwiseInverse().asDiagonal() * th.transpose();
  Eigen::MatrixXd a(4, 2);
  for (int k = 0; k < 2; ++k) {
    const Eigen::MatrixXd e = wt.col(k) * wt.col(k).transpose();
    a.col(k) = Eigen::Map<const Eigen::VectorXd>(e.data(), 4);
  }
  const Eigen::Vector4d l(1, 0, 0, 1);
  Eigen::Vector2d best = (a.transpose() * a).ldlt().solve(a.transpose() * l);
  auto cost = [&](const Eigen::Vector2d& c) { return (a * c - l).norm(); };
  if (best.minCoeff() < 0) {
    const Eigen::Vector2d f1(std::max(0.0, a.col(0).dot(l) / a.col(0).squaredNorm()), 0.0);
    const Eigen::Vector2d f2(0.0, std::max(0.0, a.col(1).dot(l) / a.col(1).squaredNorm()));
    best = cost(f1) < cost(f2) ? f1 : f2;
  }
  const auto graph = MakeCommunicationGraph("decentralized", b.s, st, "x");
  const SparseGain s = SynthesizeSparseGain(th, t, graph);
  ASSERT_TRUE(s.converged) << s.iterations;
  ExpectOnPatternAndPsd(s, graph);
  EXPECT_NEAR(s.c(0, 0), best(0), 1e-7 * best.norm());
  EXPECT_NEAR(s.c(1, 1), best(1), 1e-7 * best.norm());
  EXPECT_NEAR(s.objective, cost(best), 1e-9);
  EXPECT_LE(s.objective, s.objective_projected + 1e-12);
}

TEST(SparseGain, NeighborGainsOnSixteenPairsBeatTheProjectedBaseline) {
  const Beam b(64);
  std::vector<int> st;
  for (int i = 0; i < 16; ++i) st.push_back(2 + 4 * i);
  std::vector<double> xi(16, 0.03);
  for (const char* spec : {"neighbors:1", "neighbors:2", "decentralized"}) {
    const auto graph = MakeCommunicationGraph(spec, b.s, st, "x");
    const SparseGain s = SynthesizeSparseGain(b.Theta(st), b.Target(xi), graph);
    EXPECT_TRUE(s.converged) << spec << ": " << s.iterations << " iterations";
    ExpectOnPatternAndPsd(s, graph);
    EXPECT_LE(s.objective, s.objective_projected + 1e-9) << spec;
  }
  // More edges, a closer match.
  const auto one = SynthesizeSparseGain(b.Theta(st), b.Target(xi),
                                        MakeCommunicationGraph("neighbors:1", b.s, st, "x"));
  const auto two = SynthesizeSparseGain(b.Theta(st), b.Target(xi),
                                        MakeCommunicationGraph("neighbors:2", b.s, st, "x"));
  EXPECT_LE(two.objective, one.objective + 1e-9);
}

}  // namespace
}  // namespace dofc::design
