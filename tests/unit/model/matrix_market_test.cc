#include "model/matrix_market.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <streambuf>
#include <string>
#include <vector>

#include "model/input_error.hpp"

namespace dofc::model {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

constexpr char kSource[] = "K.mtx";

SparseMatrix Read(const std::string& text) {
  std::istringstream in(text);
  return ReadMatrixMarket(in, kSource);
}

// The message of the InputError that reading `text` throws, or a marker if it throws none.
std::string ReadError(const std::string& text) {
  try {
    Read(text);
  } catch (const InputError& error) {
    return error.what();
  }
  return "<no InputError thrown>";
}

std::string Write(const SparseMatrix& matrix, bool symmetric) {
  std::ostringstream out;
  WriteMatrixMarket(out, matrix, symmetric);
  return out.str();
}

SparseMatrix FromTriplets(Eigen::Index rows, Eigen::Index cols,
                          const std::vector<Eigen::Triplet<double, int>>& triplets) {
  SparseMatrix matrix(rows, cols);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  return matrix;
}

// Same shape, same pattern and bit-identical values (so -0.0 differs from 0.0).
void ExpectIdentical(const SparseMatrix& actual, const SparseMatrix& expected) {
  ASSERT_EQ(actual.rows(), expected.rows());
  ASSERT_EQ(actual.cols(), expected.cols());
  ASSERT_EQ(actual.nonZeros(), expected.nonZeros());
  for (Eigen::Index col = 0; col < expected.outerSize(); ++col) {
    SparseMatrix::InnerIterator a(actual, col);
    for (SparseMatrix::InnerIterator e(expected, col); e; ++e, ++a) {
      ASSERT_TRUE(a) << "column " << col;
      ASSERT_EQ(a.row(), e.row()) << "column " << col;
      EXPECT_EQ(std::bit_cast<std::uint64_t>(a.value()), std::bit_cast<std::uint64_t>(e.value()))
          << "(" << e.row() << ", " << col << "): " << a.value() << " vs " << e.value();
    }
    EXPECT_FALSE(a) << "column " << col;
  }
}

// A random size x size matrix with about `per_column` entries per column and values spread
// over many orders of magnitude; symmetric (both triangles stored) if asked.
SparseMatrix RandomMatrix(int size, int per_column, bool symmetric, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> index(0, size - 1);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-300, 300);
  std::vector<Eigen::Triplet<double, int>> triplets;
  for (int col = 0; col < size; ++col) {
    for (int k = 0; k < per_column; ++k) {
      const int row = index(rng);
      if (symmetric && row == col) continue;
      const double value = std::ldexp(mantissa(rng), exponent(rng));
      triplets.emplace_back(row, col, value);
      if (symmetric) triplets.emplace_back(col, row, value);
    }
    triplets.emplace_back(col, col, 1.0 / (col + 3.0));
  }
  // A few values that are hard to print exactly.
  triplets.emplace_back(0, 0, std::numeric_limits<double>::denorm_min());
  triplets.emplace_back(1, 1, std::numeric_limits<double>::max() / 4);
  triplets.emplace_back(2, 2, 0.1);
  return FromTriplets(size, size, triplets);
}

// ---------------------------------------------------------------------------------------------
// Reading.

TEST(ReadMatrixMarketTest, SymmetricLowerTriangleIsMirrored) {
  const SparseMatrix m = Read(
      "%%MatrixMarket matrix coordinate real symmetric\n"
      "3 3 4\n"
      "1 1 4.0\n"
      "2 1 -1.5\n"
      "3 2 0.25\n"
      "3 3 2e1\n");
  ExpectIdentical(
      m, FromTriplets(
             3, 3,
             {{0, 0, 4.0}, {1, 0, -1.5}, {0, 1, -1.5}, {2, 1, 0.25}, {1, 2, 0.25}, {2, 2, 20.0}}));
}

TEST(ReadMatrixMarketTest, SymmetricUpperTriangleIsMirrored) {
  const SparseMatrix m = Read(
      "%%MatrixMarket matrix coordinate real symmetric\n"
      "3 3 3\n"
      "1 2 -1.5\n"
      "2 3 0.25\n"
      "2 2 7\n");
  ExpectIdentical(
      m, FromTriplets(3, 3, {{1, 0, -1.5}, {0, 1, -1.5}, {2, 1, 0.25}, {1, 2, 0.25}, {1, 1, 7.0}}));
}

TEST(ReadMatrixMarketTest, GeneralKeepsEntriesAsGivenAndAllowsNonSquare) {
  const SparseMatrix m = Read(
      "%%MatrixMarket matrix coordinate real general\n"
      "2 3 3\n"
      "1 3 1.0\n"
      "2 1 -2.0\n"
      "1 1 3.5\n");
  ExpectIdentical(m, FromTriplets(2, 3, {{0, 2, 1.0}, {1, 0, -2.0}, {0, 0, 3.5}}));
}

TEST(ReadMatrixMarketTest, IntegerField) {
  const SparseMatrix m = Read(
      "%%MatrixMarket matrix coordinate integer symmetric\n"
      "2 2 3\n"
      "1 1 12\n"
      "2 1 -3\n"
      "2 2 +5\n");
  ExpectIdentical(m, FromTriplets(2, 2, {{0, 0, 12.0}, {1, 0, -3.0}, {0, 1, -3.0}, {1, 1, 5.0}}));
}

TEST(ReadMatrixMarketTest, DuplicatesAreSummed) {
  const SparseMatrix general = Read(
      "%%MatrixMarket matrix coordinate real general\n"
      "2 2 4\n"
      "1 1 1.0\n"
      "1 1 2.0\n"
      "2 1 0.5\n"
      "2 1 0.25\n");
  ExpectIdentical(general, FromTriplets(2, 2, {{0, 0, 3.0}, {1, 0, 0.75}}));

  const SparseMatrix symmetric = Read(
      "%%MatrixMarket matrix coordinate real symmetric\n"
      "2 2 3\n"
      "2 1 1.0\n"
      "2 1 2.0\n"
      "2 2 4.0\n");
  ExpectIdentical(symmetric, FromTriplets(2, 2, {{1, 0, 3.0}, {0, 1, 3.0}, {1, 1, 4.0}}));
}

// The reader's own compression (a stable counting sort by column) gives exactly what Eigen's
// setFromTriplets gives, bit for bit: entries in shuffled order, duplicates (summed in the
// file's order, which decides the rounding), explicit zeros, empty columns, both symmetries.
TEST(ReadMatrixMarketTest, ShuffledEntriesWithDuplicatesMatchSetFromTriplets) {
  std::mt19937 rng(19);
  std::uniform_int_distribution<int> index(0, 39);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  for (const bool symmetric : {false, true}) {
    SCOPED_TRACE(symmetric ? "symmetric" : "general");
    std::vector<Eigen::Triplet<double, int>> triplets;
    std::string body;
    constexpr int kEntries = 600;
    for (int k = 0; k < kEntries; ++k) {
      int row = index(rng) % 37;  // rows and columns 37..39 stay empty
      int col = index(rng) % 37;
      if (symmetric && row < col) std::swap(row, col);
      const double v = k % 50 == 0 ? 0.0 : value(rng) * std::pow(10.0, index(rng) % 7 - 3);
      body += fmt::format("{} {} {:.17g}\n", row + 1, col + 1, v);
      triplets.emplace_back(row, col, v);
      if (symmetric && row != col) triplets.emplace_back(col, row, v);
    }
    SparseMatrix expected(40, 40);
    expected.setFromTriplets(triplets.begin(), triplets.end());
    ExpectIdentical(Read(fmt::format("%%MatrixMarket matrix coordinate real {}\n40 40 {}\n{}",
                                     symmetric ? "symmetric" : "general", kEntries, body)),
                    expected);
  }
}

TEST(ReadMatrixMarketTest, CommentsBlankLinesAndWhitespaceAreSkipped) {
  const SparseMatrix m = Read(
      "%%MatrixMarket matrix coordinate real general\r\n"
      "% a comment\r\n"
      "\r\n"
      "%another one\n"
      "   \t\n"
      "  2   2\t2  \r\n"
      "% between entries\n"
      "\n"
      "\t1 1   +1.25e0\r\n"
      "   % indented comment\n"
      "2 2 -.5\n"
      "\n"
      "% trailing comment\n"
      "\n");
  ExpectIdentical(m, FromTriplets(2, 2, {{0, 0, 1.25}, {1, 1, -0.5}}));
}

TEST(ReadMatrixMarketTest, LastLineWithoutNewline) {
  const SparseMatrix m = Read("%%MatrixMarket matrix coordinate real general\n1 1 1\n1 1 9");
  ExpectIdentical(m, FromTriplets(1, 1, {{0, 0, 9.0}}));
}

TEST(ReadMatrixMarketTest, HeaderKeywordsAreCaseInsensitive) {
  const SparseMatrix m = Read("%%matrixmarket MATRIX Coordinate REAL Symmetric\n2 2 1\n2 1 3\n");
  ExpectIdentical(m, FromTriplets(2, 2, {{1, 0, 3.0}, {0, 1, 3.0}}));
}

TEST(ReadMatrixMarketTest, EmptyMatrix) {
  const SparseMatrix m = Read("%%MatrixMarket matrix coordinate real general\n4 4 0\n");
  EXPECT_EQ(m.rows(), 4);
  EXPECT_EQ(m.cols(), 4);
  EXPECT_EQ(m.nonZeros(), 0);
}

TEST(ReadMatrixMarketTest, ValueBelowDoubleRangeBecomesZero) {
  const SparseMatrix m =
      Read("%%MatrixMarket matrix coordinate real general\n1 2 2\n1 1 1e-400\n1 2 -4.9e-324\n");
  ExpectIdentical(m, FromTriplets(1, 2, {{0, 0, 0.0}, {0, 1, -4.9e-324}}));
}

// The reader works through the input in chunks of about 1 MiB: lines cross chunk boundaries,
// and a line longer than a chunk must still be read whole.
TEST(ReadMatrixMarketTest, InputLargerThanAChunk) {
  constexpr int kEntries = 200000;  // About 4 MiB of text.
  std::string text = "%%MatrixMarket matrix coordinate real general\n";
  text += "% " + std::string(3 << 20, 'c') + "\n";  // A 3 MiB comment line.
  text += "1000 1000 " + std::to_string(kEntries) + "\n";
  std::vector<Eigen::Triplet<double, int>> expected;
  for (int k = 0; k < kEntries; ++k) {
    const int row = k % 1000;
    const int col = (k / 1000) % 1000;
    const double value = 1.0 / (k + 1.0);
    text += std::to_string(row + 1) + " " + std::to_string(col + 1) + " " +
            fmt::format("{:.17g}", value) + "\n";
    expected.emplace_back(row, col, value);
  }
  ExpectIdentical(Read(text), FromTriplets(1000, 1000, expected));

  // Line numbers stay right across chunks: header, comment, size line, then the entries.
  EXPECT_THAT(ReadError(text + "1001 1 1\n"),
              HasSubstr(fmt::format("K.mtx:{}: Matrix Market: more entries than the {} declared",
                                    kEntries + 4, kEntries)));
  const std::string::size_type last_line = text.rfind('\n', text.size() - 2) + 1;
  EXPECT_THAT(ReadError(text.substr(0, last_line) + "1001 1 1\n"),
              HasSubstr(fmt::format("K.mtx:{}: Matrix Market: row index 1001 out of range 1..1000",
                                    kEntries + 3)));
}

// ---------------------------------------------------------------------------------------------
// Reading errors: every message names the source and the line.

TEST(ReadMatrixMarketErrorTest, EmptyInput) {
  EXPECT_THAT(ReadError(""), HasSubstr("K.mtx:1: Matrix Market: the input is empty"));
}

TEST(ReadMatrixMarketErrorTest, MissingHeader) {
  EXPECT_THAT(ReadError("3 3 1\n1 1 1\n"),
              HasSubstr("K.mtx:1: Matrix Market: missing header, the first line is '3 3 1'; the "
                        "file must start with '%%MatrixMarket matrix coordinate"));
}

TEST(ReadMatrixMarketErrorTest, MalformedHeader) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real\n1 1 1\n1 1 1\n"),
              HasSubstr("K.mtx:1: Matrix Market: malformed header '%%MatrixMarket matrix "
                        "coordinate real'; expected '%%MatrixMarket matrix coordinate "
                        "real|integer general|symmetric'"));
}

TEST(ReadMatrixMarketErrorTest, ArrayFormat) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix array real general\n2 2\n1\n2\n3\n4\n"),
              HasSubstr("K.mtx:1: Matrix Market: unsupported header 'array' (dense) format; "
                        "supported: 'coordinate real|integer general|symmetric'"));
  // The word is named as written.
  EXPECT_THAT(ReadError("%%MatrixMarket matrix ARRAY real general\n"),
              HasSubstr("K.mtx:1: Matrix Market: unsupported header 'ARRAY' (dense) format"));
}

TEST(ReadMatrixMarketErrorTest, UnknownFormat) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix sparse real general\n"),
              HasSubstr("K.mtx:1: Matrix Market: unsupported header 'sparse' format; supported: "
                        "'coordinate real|integer general|symmetric'"));
}

TEST(ReadMatrixMarketErrorTest, NotAMatrixObject) {
  EXPECT_THAT(ReadError("%%MatrixMarket vector coordinate real general\n"),
              HasSubstr("K.mtx:1: Matrix Market: unsupported header 'vector' object; supported: "
                        "'coordinate real|integer general|symmetric'"));
}

TEST(ReadMatrixMarketErrorTest, ComplexField) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate complex general\n1 1 1\n1 1 1 0\n"),
              HasSubstr("K.mtx:1: Matrix Market: unsupported header 'complex' field; supported: "
                        "'coordinate real|integer general|symmetric'"));
}

TEST(ReadMatrixMarketErrorTest, PatternField) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate pattern general\n1 1 1\n1 1\n"),
              HasSubstr("K.mtx:1: Matrix Market: unsupported header 'pattern' field (no "
                        "values); supported: 'coordinate real|integer general|symmetric'"));
}

TEST(ReadMatrixMarketErrorTest, HermitianSymmetry) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real hermitian\n"),
              HasSubstr("K.mtx:1: Matrix Market: unsupported header 'hermitian' symmetry; "
                        "supported: 'coordinate real|integer general|symmetric'"));
}

TEST(ReadMatrixMarketErrorTest, SkewSymmetricSymmetry) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real skew-symmetric\n"),
              HasSubstr("K.mtx:1: Matrix Market: unsupported header 'skew-symmetric' symmetry; "
                        "supported: 'coordinate real|integer general|symmetric'"));
}

TEST(ReadMatrixMarketErrorTest, MalformedSizeLine) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n% comment\nx y\n"),
              HasSubstr("K.mtx:3: Matrix Market: expected 'rows cols entries' on the size line, "
                        "got 'x y'; give three non-negative integers"));
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n3 3\n"),
              HasSubstr("K.mtx:2: Matrix Market: expected 'rows cols entries' on the size line, "
                        "got '3 3'"));
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n3 3 1 1\n"),
              HasSubstr("K.mtx:2: Matrix Market: expected 'rows cols entries' on the size line, "
                        "got '3 3 1 1'"));
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n3 -3 1\n"),
              HasSubstr("K.mtx:2: Matrix Market: expected 'rows cols entries' on the size line, "
                        "got '3 -3 1'"));
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n3 3.0 1\n"),
              HasSubstr("K.mtx:2: Matrix Market: expected 'rows cols entries' on the size line, "
                        "got '3 3.0 1'"));
}

TEST(ReadMatrixMarketErrorTest, MissingSizeLine) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n% only a comment\n"),
              HasSubstr("K.mtx:3: Matrix Market: the input ends before the size line"));
}

TEST(ReadMatrixMarketErrorTest, SizeTooLarge) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n3000000000 3 1\n"),
              HasSubstr("K.mtx:2: Matrix Market: size 3000000000 x 3 with 1 entries exceeds the "
                        "supported maximum 2147483647"));
}

// A size line of 1e9 x 1e9 was std::bad_alloc (exit 1) when the matrix was allocated.
TEST(ReadMatrixMarketErrorTest, SizeThatCannotFitInMemoryIsRefusedBeforeAllocation) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real symmetric\n% c\n"
                        "1000000000 1000000000 3\n1 1 1\n"),
              HasSubstr("K.mtx:3: Matrix Market size line: N = 1e+09 DOF (6 stored entries) "
                        "needs ~559 GB as a sparse model"));
}

// An input streambuf that never ends: `pattern` repeated forever (/dev/zero with "\0").
class EndlessBuffer : public std::streambuf {
 public:
  EndlessBuffer(std::string head, std::string pattern) : head_(std::move(head)) {
    while (block_.size() < 4096) block_ += pattern;
  }

 protected:
  std::streamsize xsgetn(char* s, std::streamsize n) override {
    std::streamsize done = 0;
    while (done < n) {
      const std::string& from = head_.empty() ? block_ : head_;
      const auto k = std::min<std::streamsize>(n - done, static_cast<std::streamsize>(from.size()));
      std::copy_n(from.data(), k, s + done);
      done += k;
      if (!head_.empty()) head_.erase(0, static_cast<size_t>(k));
    }
    read_ += done;
    return done;
  }

 public:
  std::streamsize read() const { return read_; }

 private:
  std::string head_;
  std::string block_;
  std::streamsize read_ = 0;
};

std::string EndlessError(EndlessBuffer& buffer) {
  std::istream in(&buffer);
  try {
    ReadMatrixMarket(in, kSource);
  } catch (const InputError& error) {
    return error.what();
  }
  return "<no InputError thrown>";
}

// /dev/zero as a matrix file read 3 GB into one line before std::bad_alloc.
TEST(ReadMatrixMarketErrorTest, LineWithoutEndIsRefusedAtTheLineLimit) {
  EndlessBuffer zeros("", std::string(1, '\0'));
  EXPECT_EQ(EndlessError(zeros),
            "K.mtx:1: Matrix Market: line 1 is longer than 8388608 bytes; this is not a Matrix "
            "Market text file (binary data, or a file without newlines)");
  EXPECT_LE(zeros.read(), 9 << 20) << "bounded reading";
}

TEST(ReadMatrixMarketErrorTest, EndlessCommentsAreRefusedAtTheSizeLimits) {
  EndlessBuffer before_size("%%MatrixMarket matrix coordinate real general\n", "% more\n");
  EXPECT_THAT(EndlessError(before_size),
              HasSubstr("Matrix Market: the input goes on beyond 16777216 bytes, more than a "
                        "header, comments and size line may take (16777216 bytes); the file never "
                        "ends or is not a Matrix Market file"));
  EndlessBuffer after_size("%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1\n",
                           "% more\n");
  EXPECT_THAT(EndlessError(after_size),
              HasSubstr("more than 2 declared entries may take (256 bytes per entry line and "
                        "16777216 bytes of comments)"));
  EXPECT_LE(after_size.read(), 40 << 20) << "bounded reading";
}

TEST(ReadMatrixMarketErrorTest, DevZeroAsAFile) {
  try {
    ReadMatrixMarket("/dev/zero");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), StartsWith("/dev/zero:1: Matrix Market: line 1 is longer than"));
  }
}

TEST(ReadMatrixMarketErrorTest, SymmetricNotSquare) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real symmetric\n3 4 1\n1 1 1\n"),
              HasSubstr("K.mtx:2: Matrix Market: a symmetric matrix must be square, the size "
                        "line gives 3 x 4; declare 'general' or fix the size line"));
}

TEST(ReadMatrixMarketErrorTest, RowIndexOutOfRange) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n"
                        "%\n%\n%\n"
                        "10 10 3\n"
                        "1 1 1\n"
                        "12 1 1\n"
                        "2 2 1\n"),
              HasSubstr("K.mtx:7: Matrix Market: row index 12 out of range 1..10; indices are "
                        "1-based"));
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n10 10 1\n0 1 1\n"),
              HasSubstr("K.mtx:3: Matrix Market: row index 0 out of range 1..10"));
  EXPECT_THAT(
      ReadError("%%MatrixMarket matrix coordinate real general\n10 10 1\n"
                "99999999999999999999 1 1\n"),
      HasSubstr("K.mtx:3: Matrix Market: row index 99999999999999999999 out of range 1..10"));
}

TEST(ReadMatrixMarketErrorTest, ColumnIndexOutOfRange) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n10 4 1\n1 5 1\n"),
              HasSubstr("K.mtx:3: Matrix Market: column index 5 out of range 1..4"));
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n10 4 1\n1 -1 1\n"),
              HasSubstr("K.mtx:3: Matrix Market: column index -1 out of range 1..4"));
}

TEST(ReadMatrixMarketErrorTest, IndexNotAnInteger) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n3 3 1\na 1 1\n"),
              HasSubstr("K.mtx:3: Matrix Market: row index 'a' is not an integer"));
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n3 3 1\n1 1.0 1\n"),
              HasSubstr("K.mtx:3: Matrix Market: column index '1.0' is not an integer"));
}

TEST(ReadMatrixMarketErrorTest, ValueNotFinite) {
  const std::string head = "%%MatrixMarket matrix coordinate real general\n3 3 3\n1 1 1\n2 2 2\n";
  EXPECT_THAT(ReadError(head + "3 3 nan\n"),
              HasSubstr("K.mtx:5: Matrix Market: value 'nan' is not finite; entries must be "
                        "finite real numbers"));
  EXPECT_THAT(ReadError(head + "3 3 -inf\n"),
              HasSubstr("K.mtx:5: Matrix Market: value '-inf' is not finite"));
  EXPECT_THAT(ReadError(head + "3 3 Infinity\n"),
              HasSubstr("K.mtx:5: Matrix Market: value 'Infinity' is not finite"));
  EXPECT_THAT(ReadError(head + "3 3 1e400\n"),
              HasSubstr("K.mtx:5: Matrix Market: value '1e400' is not finite"));
}

TEST(ReadMatrixMarketErrorTest, ValueNotANumber) {
  const std::string head = "%%MatrixMarket matrix coordinate real general\n3 3 1\n";
  EXPECT_THAT(ReadError(head + "1 1 abc\n"),
              HasSubstr("K.mtx:3: Matrix Market: value 'abc' is not a number"));
  EXPECT_THAT(ReadError(head + "1 1 1.0D+00\n"),
              HasSubstr("K.mtx:3: Matrix Market: value '1.0D+00' is not a number"));
  EXPECT_THAT(ReadError(head + "1 1 1,5\n"),
              HasSubstr("K.mtx:3: Matrix Market: value '1,5' is not a number"));
}

TEST(ReadMatrixMarketErrorTest, IntegerFieldValueNotAnInteger) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate integer general\n3 3 1\n1 1 1.5\n"),
              HasSubstr("K.mtx:3: Matrix Market: value '1.5' is not an integer; the header "
                        "declares field 'integer'"));
}

TEST(ReadMatrixMarketErrorTest, EntryLineWithWrongTokenCount) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n3 3 2\n1 1 1\n2 2\n"),
              HasSubstr("K.mtx:4: Matrix Market: expected 'row col value' on an entry line, got "
                        "'2 2'"));
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n3 3 1\n1 1 1 0\n"),
              HasSubstr("K.mtx:3: Matrix Market: expected 'row col value' on an entry line, got "
                        "'1 1 1 0'"));
}

TEST(ReadMatrixMarketErrorTest, SymmetricWithBothTriangles) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real symmetric\n"
                        "3 3 4\n"
                        "1 1 1\n"
                        "2 1 1\n"
                        "3 3 1\n"
                        "2 3 1\n"),
              HasSubstr("K.mtx:6: Matrix Market: symmetric file has entries in both triangles: "
                        "(2, 3) is in the upper triangle, line 4 in the lower; give one triangle "
                        "only (lower or upper) or declare 'general'"));
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real symmetric\n"
                        "3 3 2\n"
                        "1 3 1\n"
                        "3 2 1\n"),
              HasSubstr("K.mtx:4: Matrix Market: symmetric file has entries in both triangles: "
                        "(3, 2) is in the lower triangle, line 3 in the upper"));
}

TEST(ReadMatrixMarketErrorTest, FewerEntriesThanDeclared) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n"
                        "10 10 8\n"
                        "1 1 1\n2 2 1\n3 3 1\n4 4 1\n5 5 1\n6 6 1\n"),
              HasSubstr("K.mtx:9: Matrix Market: file ends after 6 of 8 declared entries; add "
                        "the missing entries or fix the size line"));
  // Without a final newline the input ends on the last line.
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n10 10 2\n1 1 1"),
              HasSubstr("K.mtx:3: Matrix Market: file ends after 1 of 2 declared entries"));
}

TEST(ReadMatrixMarketErrorTest, MoreEntriesThanDeclared) {
  EXPECT_THAT(ReadError("%%MatrixMarket matrix coordinate real general\n"
                        "3 3 2\n"
                        "1 1 1\n"
                        "2 2 1\n"
                        "% comment\n"
                        "3 3 1\n"),
              HasSubstr("K.mtx:6: Matrix Market: more entries than the 2 declared; fix the size "
                        "line or remove the extra lines"));
}

TEST(ReadMatrixMarketErrorTest, FileCannotBeOpened) {
  try {
    ReadMatrixMarket("/nonexistent-dofc-dir/K.mtx");
    FAIL() << "no InputError thrown";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("Matrix Market: cannot open "
                                        "'/nonexistent-dofc-dir/K.mtx': No such file or "
                                        "directory"));
  }
}

// ---------------------------------------------------------------------------------------------
// Writing.

TEST(WriteMatrixMarketTest, SymmetricWritesLowerTriangleOnly) {
  const SparseMatrix m = FromTriplets(3, 3,
                                      {{0, 0, 4.0},
                                       {1, 0, -1.0},
                                       {0, 1, -1.0},
                                       {1, 1, 4.0},
                                       {2, 1, 0.1},
                                       {1, 2, 0.1},
                                       {2, 2, 2.0}});
  EXPECT_EQ(Write(m, /*symmetric=*/true),
            "%%MatrixMarket matrix coordinate real symmetric\n"
            "% written by dofc\n"
            "3 3 5\n"
            "1 1 4\n"
            "2 1 -1\n"
            "2 2 4\n"
            "3 2 0.10000000000000001\n"
            "3 3 2\n");
}

TEST(WriteMatrixMarketTest, GeneralWritesAllEntries) {
  const SparseMatrix m = FromTriplets(2, 3, {{0, 0, 1.5}, {1, 0, -2e-300}, {0, 2, 1e20}});
  EXPECT_EQ(Write(m, /*symmetric=*/false),
            "%%MatrixMarket matrix coordinate real general\n"
            "% written by dofc\n"
            "2 3 3\n"
            "1 1 1.5\n"
            "2 1 -2.0000000000000001e-300\n"
            "1 3 1e+20\n");
}

TEST(WriteMatrixMarketTest, SymmetricNonSquareThrows) {
  const SparseMatrix m(2, 3);
  EXPECT_THROW(Write(m, /*symmetric=*/true), std::runtime_error);
}

TEST(WriteMatrixMarketTest, UnopenablePathThrowsNamingIt) {
  const SparseMatrix m = FromTriplets(1, 1, {{0, 0, 1.0}});
  try {
    WriteMatrixMarket("/nonexistent-dofc-dir/out.mtx", m, false);
    FAIL() << "no std::runtime_error thrown";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("'/nonexistent-dofc-dir/out.mtx'"));
  }
}

TEST(MatrixMarketRoundTripTest, GeneralIsExact) {
  const SparseMatrix m = RandomMatrix(200, 5, /*symmetric=*/false, 12345);
  ExpectIdentical(Read(Write(m, /*symmetric=*/false)), m);
}

TEST(MatrixMarketRoundTripTest, SymmetricIsExact) {
  const SparseMatrix m = RandomMatrix(200, 5, /*symmetric=*/true, 67890);
  ExpectIdentical(Read(Write(m, /*symmetric=*/true)), m);
}

TEST(MatrixMarketRoundTripTest, NegativeZeroAndExtremesAreExact) {
  const SparseMatrix m = FromTriplets(2, 2,
                                      {{0, 0, -0.0},
                                       {1, 0, std::numeric_limits<double>::lowest()},
                                       {0, 1, std::numeric_limits<double>::min()},
                                       {1, 1, std::numeric_limits<double>::denorm_min()}});
  ExpectIdentical(Read(Write(m, /*symmetric=*/false)), m);
}

// Through real files in a fresh temporary directory.
class MatrixMarketFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string dir_template = "/tmp/dofc_matrix_market_test_XXXXXX";
    ASSERT_NE(mkdtemp(dir_template.data()), nullptr);
    dir_ = dir_template;
  }
  void TearDown() override {
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }

  std::filesystem::path dir_;
};

TEST_F(MatrixMarketFileTest, RoundTripThroughFileIsExact) {
  const SparseMatrix m = RandomMatrix(500, 4, /*symmetric=*/true, 2024);
  const std::string path = (dir_ / "K.mtx").string();
  WriteMatrixMarket(path, m, /*symmetric=*/true);
  ExpectIdentical(ReadMatrixMarket(path), m);

  std::ifstream in(path);
  std::string first_line;
  std::getline(in, first_line);
  EXPECT_EQ(first_line, "%%MatrixMarket matrix coordinate real symmetric");
}

TEST_F(MatrixMarketFileTest, LargeRoundTripThroughFileAndStreamIsExact) {
  const SparseMatrix m = RandomMatrix(20000, 6, /*symmetric=*/false, 99);
  const std::string path = (dir_ / "D.mtx").string();
  WriteMatrixMarket(path, m, /*symmetric=*/false);
  ASSERT_GT(std::filesystem::file_size(path), std::uintmax_t{2} << 20);
  ExpectIdentical(ReadMatrixMarket(path), m);
  std::ifstream in(path, std::ios::binary);
  ExpectIdentical(ReadMatrixMarket(in, path), m);
}

TEST_F(MatrixMarketFileTest, ErrorsNameThePath) {
  const std::string path = (dir_ / "bad.mtx").string();
  {
    std::ofstream out(path);
    out << "%%MatrixMarket matrix coordinate real general\n2 2 1\n3 1 1\n";
  }
  try {
    ReadMatrixMarket(path);
    FAIL() << "no InputError thrown";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(),
                StartsWith(path + ":3: Matrix Market: row index 3 out of range 1..2"));
  }
}

}  // namespace
}  // namespace dofc::model
