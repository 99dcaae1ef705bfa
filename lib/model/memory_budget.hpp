#pragma once

#include <cstdint>
#include <string>

namespace dofc::model {

/// Structures up to this many DOF are analysed densely (ModalOptions::dense_limit's default).
inline constexpr int64_t kDenseModelLimit = 2000;

/// Bytes a structural model of `dof` DOF with `stored_entries` stored matrix entries (M, K and D
/// together, both triangles) is estimated to need from reading it to its modal analysis and
/// plant: for dof <= kDenseModelLimit the dense path (about 24 N x N doubles: dense copies of
/// M and K, the eigensolver's workspace and eigenvectors, the exact plant's matrices); above,
/// the sparse path (triplets, compressed matrices and a Cholesky factor: ~100 bytes per entry;
/// a Lanczos basis and modal vectors: ~600 bytes per DOF). An estimate, not a bound: it is
/// meant to refuse models that cannot fit before anything is allocated.
double EstimateModelBytes(int64_t dof, int64_t stored_entries);

/// The memory a model may take [bytes]: half of the smaller of the physical memory and this
/// process's address-space limit (RLIMIT_AS), the other half being left to the program itself,
/// DDS and the results.
double ModelMemoryBudgetBytes();

/// Refuses a model whose estimate exceeds the budget, before it is allocated.
/// @param where "file:line" (or "Command line") of the declaration of the size.
/// @throws InputError "{where}: N = 1e+08 DOF ({entries} stored entries) needs ~X GB as a sparse
///   model, more than the Y GB this process may use (half of ...); use a smaller model".
void CheckModelFitsMemory(int64_t dof, int64_t stored_entries, const std::string& where);

}  // namespace dofc::model
