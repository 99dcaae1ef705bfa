#pragma once

#include <optional>
#include <string>
#include <vector>

#include "design/certificate.hpp"
#include "design/closed_loop.hpp"
#include "design/communication_graph.hpp"
#include "design/gain_synthesis.hpp"
#include "design/location.hpp"
#include "design/sparse_gain.hpp"
#include "modal/modal_analysis.hpp"
#include "model/structure.hpp"
#include "model/structure_validator.hpp"

namespace dofc::design {

/// Default bound on the condition number of Theta_I (DesignProblem::max_condition).
inline constexpr double kDefaultMaxCondition = 1e6;

/// Everything a DOFC design needs. Exactly one of `stations` / `place` is given, and exactly one
/// of `added_damping` / `rate_diag`.
struct DesignProblem {
  model::Structure structure;
  std::vector<int> stations;  ///< 1-based DOF indices of the n S/A pairs.
  Eigen::Index place = 0;     ///< Or: let `criterion` place this many pairs.
  /// Placement criterion; default conditioning (small gains). The thesis' row-minima criterion
  /// can pick stations whose Theta_I is nearly singular (huge gains that no sampled loop flies).
  Criterion criterion = Criterion::kConditioning;
  std::vector<double> added_damping;      ///< xi-bar_i: Lambda*_i = 2 xi-bar_i omega_i.
  std::vector<double> rate_diag;          ///< Lambda*_i given directly [1/s].
  std::vector<double> displacement_diag;  ///< Omega-bar_i [1/s^2]; empty: C2 = 0.
  /// Modes computed beyond the n controlled ones (sparse solver; -1: max(n, 10)). Dense
  /// structures always get all modes.
  Eigen::Index residual_modes = -1;
  ClosedLoopOptions closed_loop;
  modal::ModalOptions modal;
  model::ValidationOptions validation;
  /// Refuse Theta_I with a larger condition number: ||C1|| grows as cond^2 / ||Theta_I||^2, and
  /// beyond 1e6 Theta_I is numerically degenerate. Designs below it can still be too stiff for
  /// the loop rate: the sampled certificate (sampled_certificate.hpp) decides that. Default 1e6.
  double max_condition = kDefaultMaxCondition;
  /// Where the numbers came from, for messages ("scenario ex21.pbtxt", "--stations").
  /// Which pairs exchange measurements (MakeCommunicationGraph): "full" (default: the thesis
  /// law), "decentralized", "neighbors:K", "edges:I-J,...". Not full: C1 (and C2) are the best
  /// PSD gains on the graph (SynthesizeSparseGain).
  std::string communication = "full";
  std::string communication_origin = "--communication";
  std::string stations_origin = "stations";
  std::string targets_origin = "added damping";
};

struct DesignResult {
  std::vector<int> stations;
  bool placed = false;  ///< Stations chosen by `criterion`, not given.
  modal::ModalBasis basis;
  Gains gains;
  Certificate certificate;
  ClosedLoop closed_loop;
  ClosedLoop open_loop;  ///< Same model without feedback, for comparison.
  Eigen::VectorXd controllability;  ///< c_j for every mode of the basis.
  Eigen::VectorXd row_minima;       ///< min_j |Phi_ij| per station (over the basis' modes).
  double location_index = 0.0;      ///< J of the chosen stations.
  CommunicationGraph communication;  ///< The graph the gains respect.
  /// With a graph that is not full: how closely the sparse gains meet the targets, and the
  /// closed loops of the full and the decentralized law for comparison.
  std::optional<SparseGain> rate_sparse, displacement_sparse;
  std::optional<ClosedLoop> full_law, decentralized_law;
  std::vector<PlacementScore> placements;  ///< What each criterion would choose.
  /// Wall time of each phase [s]; `total` is validation to the end of RunDesign.
  double elapsed_validate_s = 0.0;     ///< Structure and problem checks.
  double elapsed_modal_s = 0.0;        ///< Modal analysis.
  double elapsed_placement_s = 0.0;    ///< Both criteria's placements (run even with stations).
  double elapsed_gains_s = 0.0;        ///< C1/C2 (and the sparse gains of a graph).
  double elapsed_closed_loop_s = 0.0;  ///< Closed loops (also full and decentralized law).
  double elapsed_open_loop_s = 0.0;    ///< The same model without feedback.
  double elapsed_certificate_s = 0.0;  ///< Theorem 2.1, controllability, location index.
  double elapsed_total_s = 0.0;
};

/// Validates the problem (throws model::InputError before computing anything substantial), runs
/// the modal analysis, places the pairs if asked, synthesises C1/C2, checks Theorem 2.1 and
/// computes the closed-loop poles.
DesignResult RunDesign(const DesignProblem& problem);

/// The checks RunDesign starts with that need no modes: stations, counts, targets.
/// @throws model::InputError.
void ValidateProblem(const DesignProblem& problem);

}  // namespace dofc::design
