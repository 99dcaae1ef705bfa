#pragma once

#include <iosfwd>
#include <string>

#include "model/structure.hpp"

namespace dofc::model {

/// Reads a Matrix Market file (https://math.nist.gov/MatrixMarket/formats.html) into a sparse
/// matrix stored in full (both triangles for `symmetric`).
///
/// Supported headers: `%%MatrixMarket matrix coordinate real|integer general|symmetric`.
/// Indices are 1-based. Duplicated entries are summed (the FE assembly convention).
/// Comment lines (`%`) and blank lines are skipped anywhere after the header.
///
/// @throws InputError naming the source and the 1-based line for: a missing or unsupported
///   header (`array`, `complex`, `hermitian`, `skew-symmetric`, `pattern`: say which and what is
///   supported), a malformed size line, an index out of range, a non-number, NaN or Inf, a
///   `symmetric` file with entries in both strict triangles (one triangle is expected, lower or
///   upper, and is mirrored), or fewer/more entries than declared. Reading is bounded: a line
///   longer than 8 MiB (binary data, /dev/zero), more than 16 MiB before the size line, or more
///   than 32 MiB + 256 bytes per declared entry in all is refused with the line reached; a size
///   line whose model would not fit in memory (model::CheckModelFitsMemory) is refused before
///   anything is allocated.
SparseMatrix ReadMatrixMarket(const std::string& path);

/// Same as ReadMatrixMarket(path), from a stream; `source_name` names it in messages.
SparseMatrix ReadMatrixMarket(std::istream& in, const std::string& source_name);

/// Writes `matrix` as `coordinate real symmetric` (lower triangle only) when `symmetric` is
/// true, else `coordinate real general`. Values are written with 17 significant digits so a
/// round trip is exact.
/// @throws std::runtime_error if the file cannot be written.
void WriteMatrixMarket(const std::string& path, const SparseMatrix& matrix, bool symmetric);

/// Same as WriteMatrixMarket(path, ...), to a stream.
void WriteMatrixMarket(std::ostream& out, const SparseMatrix& matrix, bool symmetric);

}  // namespace dofc::model
