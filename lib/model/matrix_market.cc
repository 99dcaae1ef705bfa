#include "model/matrix_market.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <istream>
#include <limits>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "model/input_error.hpp"
#include "model/memory_budget.hpp"

namespace dofc::model {
namespace {

constexpr std::string_view kBanner = "%%MatrixMarket";
constexpr std::string_view kSupported = "supported: 'coordinate real|integer general|symmetric'";
constexpr std::string_view kExpectedHeader =
    "'%%MatrixMarket matrix coordinate real|integer general|symmetric'";
constexpr std::int64_t kMaxIndex = std::numeric_limits<int>::max();
// Reading granularity for files and streams.
constexpr std::size_t kReadChunk = std::size_t{1} << 20;
// The writer hands its buffer to the sink once it holds this many bytes.
constexpr std::size_t kWriteChunk = std::size_t{1} << 22;
// Significant digits written for a value: enough for any double to read back exactly.
constexpr int kSignificantDigits = std::numeric_limits<double>::max_digits10;
// Room for one number: "-2.2250738585072014e-308" or a 64-bit integer, with margin.
constexpr std::ptrdiff_t kMaxNumberChars = 32;
// Room for one entry line: three numbers, two spaces and a newline.
constexpr std::size_t kMaxLineChars = 3 * kMaxNumberChars + 3;
// Longest line read (comments included): a longer one is not Matrix Market text (a binary file,
// /dev/zero), and is refused before it is buffered.
constexpr std::size_t kMaxLineBytes = std::size_t{8} << 20;
// Bytes read before the size line (header and comments), and after it per declared entry on
// top of that: a file beyond these never ends or is not what its size line says.
constexpr std::uint64_t kMaxPreambleBytes = std::uint64_t{16} << 20;
constexpr std::uint64_t kMaxBytesPerEntry = 256;

[[noreturn]] void Fail(const std::string& source, std::int64_t line, std::string_view what) {
  throw InputError(fmt::format("{}:{}: Matrix Market: {}", source, line, what));
}

// A line (or token) quoted in a message, shortened so that a garbage file gives a readable
// message.
std::string Quote(std::string_view text) {
  constexpr std::size_t kMaxShown = 60;
  if (text.size() <= kMaxShown) return fmt::format("'{}'", text);
  return fmt::format("'{}...'", text.substr(0, kMaxShown));
}

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view Trim(std::string_view text) {
  while (!text.empty() && IsSpace(text.front())) text.remove_prefix(1);
  while (!text.empty() && IsSpace(text.back())) text.remove_suffix(1);
  return text;
}

std::string Lower(std::string_view text) {
  std::string lower(text);
  for (char& c : lower) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return lower;
}

// Splits `line` at whitespace into at most kMax tokens; returns the number of tokens found, or
// kMax + 1 when there are more than kMax.
template <std::size_t kMax>
std::size_t Tokenize(std::string_view line, std::array<std::string_view, kMax>* tokens) {
  std::size_t count = 0;
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (true) {
    while (i < n && IsSpace(line[i])) ++i;
    if (i == n) return count;
    if (count == kMax) return kMax + 1;
    const std::size_t begin = i;
    while (i < n && !IsSpace(line[i])) ++i;
    (*tokens)[count++] = line.substr(begin, i - begin);
  }
}

// Drops a leading '+' (which std::from_chars refuses) when a digit or '.' follows.
std::string_view DropPlus(std::string_view token) {
  if (token.size() > 1 && token[0] == '+' && token[1] != '+' && token[1] != '-') {
    token.remove_prefix(1);
  }
  return token;
}

// Parses the whole token as a decimal integer.
bool ParseInt(std::string_view token, std::int64_t* value) {
  token = DropPlus(token);
  const char* last = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), last, *value);
  return ec == std::errc() && ptr == last;
}

// Decimal order of magnitude of a syntactically valid floating-point token that
// std::from_chars reported out of range: negative means underflow, otherwise overflow.
std::int64_t DecimalMagnitude(std::string_view token) {
  std::size_t i = 0;
  if (i < token.size() && (token[i] == '-' || token[i] == '+')) ++i;
  std::int64_t integer_digits = 0;  // Significant digits before the point.
  std::int64_t leading_zeros = 0;   // Zeros right after the point when integer_digits == 0.
  bool seen_nonzero = false;
  for (; i < token.size() && token[i] >= '0' && token[i] <= '9'; ++i) {
    if (token[i] != '0') seen_nonzero = true;
    if (seen_nonzero) ++integer_digits;
  }
  if (i < token.size() && token[i] == '.') {
    for (++i; i < token.size() && token[i] >= '0' && token[i] <= '9'; ++i) {
      if (!seen_nonzero && token[i] == '0') ++leading_zeros;
      if (token[i] != '0') seen_nonzero = true;
    }
  }
  std::int64_t exponent = 0;
  if (i < token.size() && (token[i] == 'e' || token[i] == 'E')) {
    std::string_view digits = DropPlus(token.substr(i + 1));
    const char* last = digits.data() + digits.size();
    if (std::from_chars(digits.data(), last, exponent).ec != std::errc()) {
      // An exponent too large for int64 has a sign that decides alone.
      exponent = (!digits.empty() && digits[0] == '-') ? std::numeric_limits<std::int32_t>::min()
                                                       : std::numeric_limits<std::int32_t>::max();
    }
  }
  return integer_digits > 0 ? integer_digits - 1 + exponent : -leading_zeros - 1 + exponent;
}

enum class ValueStatus { kOk, kNotANumber, kNotFinite };

// Parses the whole token as a double. Values too small for a double become (signed) zero;
// values too large, NaN and Inf are kNotFinite.
ValueStatus ParseDouble(std::string_view token, double* value) {
  token = DropPlus(token);
  const char* last = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), last, *value);
  if (ptr != last) return ValueStatus::kNotANumber;
  if (ec == std::errc::result_out_of_range) {
    if (DecimalMagnitude(token) >= 0) return ValueStatus::kNotFinite;
    *value = token[0] == '-' ? -0.0 : 0.0;
    return ValueStatus::kOk;
  }
  if (ec != std::errc()) return ValueStatus::kNotANumber;
  return std::isfinite(*value) ? ValueStatus::kOk : ValueStatus::kNotFinite;
}

// Reads the input chunk by chunk and hands out its lines, keeping the 1-based number of the
// current line. Parsing from a reused buffer instead of a copy of the whole input keeps large
// files cheap in memory and page faults.
class LineReader {
 public:
  // `read(buffer, size)` fills up to `size` bytes and returns how many, 0 at the end.
  using ReadFunction = std::function<std::size_t(char*, std::size_t)>;

  // `size_hint`: the input's size in bytes if known (0: not known). The buffer starts at that
  // (at least 4 KiB, at most kReadChunk) and grows only for a line longer than it: a small file
  // does not fault in a 1 MiB buffer (about 1 ms per file on a VM whose page faults are slow).
  LineReader(ReadFunction read, std::string source, std::size_t size_hint)
      : read_(std::move(read)),
        source_(std::move(source)),
        buffer_(size_hint == 0 ? kReadChunk
                               : std::clamp<std::size_t>(size_hint + 1, 4096, kReadChunk)) {}

  // Refuses to read more than `bytes` in total (from the start of the input).
  void set_byte_limit(std::uint64_t bytes, std::string why) {
    byte_limit_ = bytes;
    limit_reason_ = std::move(why);
  }

  // Sets `*line` to the next line (without its '\n') and returns true, or returns false at the
  // end of the input. `*line` stays valid until the next call.
  bool Next(std::string_view* line) {
    while (true) {
      const char* begin = buffer_.data() + begin_;
      const auto* newline = static_cast<const char*>(std::memchr(begin, '\n', end_ - begin_));
      if (newline != nullptr) {
        *line = std::string_view(begin, static_cast<std::size_t>(newline - begin));
        begin_ += line->size() + 1;
        ++line_number_;
        last_line_terminated_ = true;
        return true;
      }
      if (at_end_) {
        if (begin_ == end_) return false;
        *line = std::string_view(begin, end_ - begin_);
        begin_ = end_;
        ++line_number_;
        last_line_terminated_ = false;
        return true;
      }
      Refill();
    }
  }

  // Like Next, skipping comment lines ('%' first) and blank lines.
  bool NextContent(std::string_view* line) {
    while (Next(line)) {
      std::size_t i = 0;
      while (i < line->size() && IsSpace((*line)[i])) ++i;
      if (i < line->size() && (*line)[i] != '%') return true;
    }
    return false;
  }

  // Number of the line last returned by Next.
  std::int64_t line_number() const { return line_number_; }

  // Number of the line at which the input ends: one past the last line if that ends with a
  // newline (or if the input is empty).
  std::int64_t end_line_number() const { return line_number_ + (last_line_terminated_ ? 1 : 0); }

 private:
  // Moves the partial line to the front of the buffer (growing it for a line longer than the
  // buffer) and reads more after it.
  void Refill() {
    const std::size_t partial = end_ - begin_;
    if (begin_ > 0) std::memmove(buffer_.data(), buffer_.data() + begin_, partial);
    begin_ = 0;
    end_ = partial;
    if (end_ >= kMaxLineBytes) {
      Fail(source_, line_number_ + 1,
           fmt::format("line {} is longer than {} bytes; this is not a Matrix Market text file "
                       "(binary data, or a file without newlines)",
                       line_number_ + 1, kMaxLineBytes));
    }
    if (end_ == buffer_.size()) buffer_.resize(2 * buffer_.size());
    const std::size_t got = read_(buffer_.data() + end_, buffer_.size() - end_);
    if (got == 0) at_end_ = true;
    end_ += got;
    bytes_read_ += got;
    if (bytes_read_ > byte_limit_) {
      Fail(source_, line_number_ + 1,
           fmt::format("the input goes on beyond {} bytes, more than {}; the file never ends "
                       "or is not a Matrix Market file",
                       byte_limit_, limit_reason_));
    }
  }

  ReadFunction read_;
  std::string source_;
  std::uint64_t bytes_read_ = 0;
  std::uint64_t byte_limit_ = kMaxPreambleBytes;
  std::string limit_reason_ = fmt::format(
      "a header, comments and size line may take ({} bytes)", kMaxPreambleBytes);
  std::vector<char> buffer_;
  std::size_t begin_ = 0;  // Start of the unread data in buffer_.
  std::size_t end_ = 0;    // End of the valid data in buffer_.
  bool at_end_ = false;
  std::int64_t line_number_ = 0;
  bool last_line_terminated_ = true;
};

struct Header {
  bool integer = false;
  bool symmetric = false;
};

Header ParseHeader(LineReader* reader, const std::string& source) {
  std::string_view line;
  if (!reader->Next(&line)) {
    Fail(source, 1, fmt::format("the input is empty; expected the header {}", kExpectedHeader));
  }
  // Skip a UTF-8 byte order mark some editors write.
  constexpr std::string_view kBom = "\xEF\xBB\xBF";
  if (line.substr(0, kBom.size()) == kBom) line.remove_prefix(kBom.size());
  const std::int64_t n = reader->line_number();
  std::array<std::string_view, 5> tokens;
  const std::size_t count = Tokenize(line, &tokens);
  if (count == 0 || Lower(tokens[0]) != Lower(kBanner)) {
    Fail(source, n,
         fmt::format("missing header, the first line is {}; the file must start with {}",
                     Quote(Trim(line)), kExpectedHeader));
  }
  if (count != 5) {
    Fail(source, n,
         fmt::format("malformed header {}; expected {}", Quote(Trim(line)), kExpectedHeader));
  }
  const std::string object = Lower(tokens[1]);
  const std::string format = Lower(tokens[2]);
  const std::string field = Lower(tokens[3]);
  const std::string symmetry = Lower(tokens[4]);
  if (object != "matrix") {
    Fail(source, n, fmt::format("unsupported header {} object; {}", Quote(tokens[1]), kSupported));
  }
  if (format == "array") {
    Fail(source, n,
         fmt::format("unsupported header {} (dense) format; {}", Quote(tokens[2]), kSupported));
  }
  if (format != "coordinate") {
    Fail(source, n, fmt::format("unsupported header {} format; {}", Quote(tokens[2]), kSupported));
  }
  Header header;
  if (field == "integer") {
    header.integer = true;
  } else if (field == "pattern") {
    Fail(source, n,
         fmt::format("unsupported header {} field (no values); {}", Quote(tokens[3]), kSupported));
  } else if (field != "real") {
    Fail(source, n, fmt::format("unsupported header {} field; {}", Quote(tokens[3]), kSupported));
  }
  if (symmetry == "symmetric") {
    header.symmetric = true;
  } else if (symmetry != "general") {
    Fail(source, n,
         fmt::format("unsupported header {} symmetry; {}", Quote(tokens[4]), kSupported));
  }
  return header;
}

struct Size {
  std::int64_t rows = 0;
  std::int64_t cols = 0;
  std::int64_t entries = 0;
};

Size ParseSizeLine(LineReader* reader, const std::string& source, const Header& header) {
  std::string_view line;
  if (!reader->NextContent(&line)) {
    Fail(source, reader->end_line_number(),
         "the input ends before the size line; add a line 'rows cols entries' after the header");
  }
  const std::int64_t n = reader->line_number();
  std::array<std::string_view, 3> tokens;
  Size size;
  if (Tokenize(line, &tokens) != 3 || !ParseInt(tokens[0], &size.rows) ||
      !ParseInt(tokens[1], &size.cols) || !ParseInt(tokens[2], &size.entries) || size.rows < 0 ||
      size.cols < 0 || size.entries < 0) {
    Fail(source, n,
         fmt::format("expected 'rows cols entries' on the size line, got {}; give three "
                     "non-negative integers",
                     Quote(Trim(line))));
  }
  if (size.rows > kMaxIndex || size.cols > kMaxIndex || size.entries > kMaxIndex) {
    Fail(source, n,
         fmt::format("size {} x {} with {} entries exceeds the supported maximum {}", size.rows,
                     size.cols, size.entries, kMaxIndex));
  }
  if (header.symmetric && size.rows != size.cols) {
    Fail(source, n,
         fmt::format("a symmetric matrix must be square, the size line gives {} x {}; declare "
                     "'general' or fix the size line",
                     size.rows, size.cols));
  }
  return size;
}

// Parses one 1-based index token; `what` is "row" or "column".
int ParseIndex(std::string_view token, std::int64_t limit, std::string_view what,
               const std::string& source, std::int64_t line) {
  std::int64_t index = 0;
  const bool parsed = ParseInt(token, &index);
  if (!parsed) {
    // Digits too many for int64 are an index out of range, anything else is not an index.
    const std::string_view digits = DropPlus(token);
    const std::size_t first = !digits.empty() && digits[0] == '-' ? 1 : 0;
    if (digits.size() == first || !std::all_of(digits.begin() + first, digits.end(),
                                               [](char c) { return c >= '0' && c <= '9'; })) {
      Fail(source, line,
           fmt::format("{} index {} is not an integer; indices are 1-based integers", what,
                       Quote(token)));
    }
  }
  if (!parsed || index < 1 || index > limit) {
    Fail(source, line,
         fmt::format("{} index {} out of range 1..{}; indices are 1-based and bounded by the "
                     "size line",
                     what, parsed ? fmt::to_string(index) : std::string(token), limit));
  }
  return static_cast<int>(index - 1);
}

// The entries read, in the order of the file, compressed into a column-major matrix at the end:
// what Eigen's setFromTriplets computes (duplicates summed in the order of the file, each column's
// rows ascending), with one scatter instead of its two (into a row-major copy, then transposed).
class Entries {
 public:
  void Reserve(std::size_t count) {
    rows_.reserve(count);
    cols_.reserve(count);
    values_.reserve(count);
  }

  void Add(int row, int col, double value) {
    rows_.push_back(row);
    cols_.push_back(col);
    values_.push_back(value);
  }

  SparseMatrix Compress(int rows, int cols) {
    SparseMatrix matrix(rows, cols);
    const std::size_t count = values_.size();
    matrix.resizeNonZeros(static_cast<Eigen::Index>(count));
    int* outer = matrix.outerIndexPtr();
    int* inner = matrix.innerIndexPtr();
    double* value = matrix.valuePtr();
    // Column starts by counting, then a stable scatter: each column keeps the file's order.
    std::vector<int> start(static_cast<std::size_t>(cols) + 1, 0);
    for (const int c : cols_) ++start[static_cast<std::size_t>(c) + 1];
    for (std::size_t c = 0; c < static_cast<std::size_t>(cols); ++c) start[c + 1] += start[c];
    {
      std::vector<int> next(start.begin(), start.end() - 1);
      for (std::size_t k = 0; k < count; ++k) {
        const auto at = static_cast<std::size_t>(next[static_cast<std::size_t>(cols_[k])]++);
        inner[at] = rows_[k];
        value[at] = values_[k];
      }
    }
    std::vector<int>().swap(rows_);
    std::vector<int>().swap(cols_);
    std::vector<double>().swap(values_);
    // Rows ascending in every column (files written column by column already are: then this
    // only checks), duplicates summed into the first in the file's order, compacted in place.
    std::vector<std::pair<int, double>> column;
    std::size_t kept = 0;
    for (std::size_t c = 0; c < static_cast<std::size_t>(cols); ++c) {
      const auto begin = static_cast<std::size_t>(start[c]);
      const auto end = static_cast<std::size_t>(start[c + 1]);
      if (!std::is_sorted(inner + begin, inner + end)) {
        column.clear();
        for (std::size_t k = begin; k < end; ++k) column.emplace_back(inner[k], value[k]);
        std::stable_sort(column.begin(), column.end(),
                         [](const auto& a, const auto& b) { return a.first < b.first; });
        for (std::size_t k = begin; k < end; ++k) {
          inner[k] = column[k - begin].first;
          value[k] = column[k - begin].second;
        }
      }
      const std::size_t first = kept;
      outer[c] = static_cast<int>(first);
      for (std::size_t k = begin; k < end; ++k) {
        if (kept > first && inner[kept - 1] == inner[k]) {
          value[kept - 1] += value[k];
        } else {
          inner[kept] = inner[k];
          value[kept] = value[k];
          ++kept;
        }
      }
    }
    outer[cols] = static_cast<int>(kept);
    matrix.data().resize(static_cast<Eigen::Index>(kept));
    return matrix;
  }

 private:
  std::vector<int> rows_;
  std::vector<int> cols_;
  std::vector<double> values_;
};

// Parses the input `reader` delivers; `size_hint` is its size in bytes if known, else 0.
SparseMatrix Parse(LineReader* reader, std::size_t size_hint, const std::string& source) {
  const Header header = ParseHeader(reader, source);
  const Size size = ParseSizeLine(reader, source, header);
  const std::int64_t size_line = reader->line_number();
  CheckModelFitsMemory(std::max(size.rows, size.cols),
                       size.entries * (header.symmetric ? 2 : 1),
                       fmt::format("{}:{}: Matrix Market size line", source, size_line));
  reader->set_byte_limit(
      kMaxPreambleBytes * 2 + static_cast<std::uint64_t>(size.entries) * kMaxBytesPerEntry,
      fmt::format("{} declared entries may take ({} bytes per entry line and {} bytes of "
                  "comments)",
                  size.entries, kMaxBytesPerEntry, kMaxPreambleBytes));

  Entries entries;
  // Do not trust a huge declared count: an entry line takes at least 6 bytes ("1 1 1\n").
  const std::int64_t plausible =
      std::max<std::int64_t>(static_cast<std::int64_t>(size_hint / 6 + 1), std::int64_t{1} << 16);
  entries.Reserve(static_cast<std::size_t>(std::min(size.entries, plausible)) *
                  (header.symmetric ? 2 : 1));

  // Line of the first entry in each strict triangle, 0 if none yet.
  std::int64_t first_lower_line = 0;
  std::int64_t first_upper_line = 0;
  std::array<std::string_view, 3> tokens;
  std::string_view line;
  std::int64_t read = 0;
  while (read < size.entries) {
    if (!reader->NextContent(&line)) {
      Fail(source, reader->end_line_number(),
           fmt::format("file ends after {} of {} declared entries; add the missing entries or "
                       "fix the size line",
                       read, size.entries));
    }
    const std::int64_t n = reader->line_number();
    if (Tokenize(line, &tokens) != 3) {
      Fail(source, n,
           fmt::format("expected 'row col value' on an entry line, got {}; give two 1-based "
                       "indices and one value per line",
                       Quote(Trim(line))));
    }
    const int row = ParseIndex(tokens[0], size.rows, "row", source, n);
    const int col = ParseIndex(tokens[1], size.cols, "column", source, n);
    double value = 0.0;
    if (header.integer) {
      std::int64_t integer = 0;
      if (!ParseInt(tokens[2], &integer)) {
        Fail(source, n,
             fmt::format("value {} is not an integer; the header declares field 'integer', use "
                         "'real' for other numbers",
                         Quote(tokens[2])));
      }
      value = static_cast<double>(integer);
    } else {
      switch (ParseDouble(tokens[2], &value)) {
        case ValueStatus::kOk:
          break;
        case ValueStatus::kNotANumber:
          Fail(source, n,
               fmt::format("value {} is not a number; write a decimal number such as -1.5e3",
                           Quote(tokens[2])));
        case ValueStatus::kNotFinite:
          Fail(source, n,
               fmt::format("value {} is not finite; entries must be finite real numbers",
                           Quote(tokens[2])));
      }
    }
    entries.Add(row, col, value);
    if (header.symmetric && row != col) {
      std::int64_t& first_here = row > col ? first_lower_line : first_upper_line;
      const std::int64_t first_other = row > col ? first_upper_line : first_lower_line;
      if (first_here == 0) {
        first_here = n;
        if (first_other != 0) {
          Fail(source, n,
               fmt::format("symmetric file has entries in both triangles: ({}, {}) is in the {} "
                           "triangle, line {} in the {}; give one triangle only (lower or "
                           "upper) or declare 'general'",
                           row + 1, col + 1, row > col ? "lower" : "upper", first_other,
                           row > col ? "upper" : "lower"));
        }
      }
      entries.Add(col, row, value);
    }
    ++read;
  }
  if (reader->NextContent(&line)) {
    Fail(source, reader->line_number(),
         fmt::format("more entries than the {} declared; fix the size line or remove the extra "
                     "lines",
                     size.entries));
  }

  return entries.Compress(static_cast<int>(size.rows), static_cast<int>(size.cols));
}

// Appends `value` in decimal at `out`, which has room for it; returns the end.
template <typename T>
char* AppendNumber(char* out, T value) {
  return std::to_chars(out, out + kMaxNumberChars, value).ptr;
}

// Formats `matrix` and hands the text to `sink(data, size)` in chunks.
template <typename Sink>
void Format(const SparseMatrix& matrix, bool symmetric, Sink&& sink) {
  if (symmetric && matrix.rows() != matrix.cols()) {
    throw std::runtime_error(
        fmt::format("Matrix Market: cannot write a {} x {} matrix as symmetric; it must be square",
                    matrix.rows(), matrix.cols()));
  }
  Eigen::Index entries = 0;
  for (Eigen::Index col = 0; col < matrix.outerSize(); ++col) {
    for (SparseMatrix::InnerIterator it(matrix, col); it; ++it) {
      if (!symmetric || it.row() >= it.col()) ++entries;
    }
  }
  std::string buffer =
      fmt::format("%%MatrixMarket matrix coordinate real {}\n% written by dofc\n{} {} {}\n",
                  symmetric ? "symmetric" : "general", matrix.rows(), matrix.cols(), entries);
  std::size_t size = buffer.size();
  buffer.resize(kWriteChunk + kMaxLineChars);
  for (Eigen::Index col = 0; col < matrix.outerSize(); ++col) {
    for (SparseMatrix::InnerIterator it(matrix, col); it; ++it) {
      if (symmetric && it.row() < it.col()) continue;
      // Same text as fmt "{} {} {:.17g}\n" (std::to_chars with a precision prints like printf
      // "%.17g"), about twice as fast.
      char* out = buffer.data() + size;
      out = AppendNumber(out, it.row() + 1);
      *out++ = ' ';
      out = AppendNumber(out, it.col() + 1);
      *out++ = ' ';
      out = std::to_chars(out, out + kMaxNumberChars, it.value(), std::chars_format::general,
                          kSignificantDigits)
                .ptr;
      *out++ = '\n';
      size = static_cast<std::size_t>(out - buffer.data());
      if (size >= kWriteChunk) {
        sink(buffer.data(), size);
        size = 0;
      }
    }
  }
  sink(buffer.data(), size);
}

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

}  // namespace

SparseMatrix ReadMatrixMarket(const std::string& path) {
  File file(std::fopen(path.c_str(), "rb"));
  if (file == nullptr) {
    throw InputError(
        fmt::format("Matrix Market: cannot open '{}': {}", path, std::strerror(errno)));
  }
  std::error_code error;
  const std::uintmax_t file_size = std::filesystem::file_size(path, error);
  const std::size_t bytes = error ? 0 : static_cast<std::size_t>(file_size);
  LineReader reader(
      [&file, &path](char* buffer, std::size_t size) {
        const std::size_t got = std::fread(buffer, 1, size, file.get());
        if (got == 0 && std::ferror(file.get()) != 0) {
          throw InputError(
              fmt::format("Matrix Market: cannot read '{}': {}", path, std::strerror(errno)));
        }
        return got;
      },
      path, bytes);
  return Parse(&reader, bytes, path);
}

SparseMatrix ReadMatrixMarket(std::istream& in, const std::string& source_name) {
  std::streambuf* buf = in.rdbuf();
  if (buf == nullptr || !in.good()) {
    throw InputError(fmt::format("Matrix Market: cannot read '{}'", source_name));
  }
  // The stream buffer directly: no formatted extraction and no failbit exceptions at the end.
  LineReader reader(
      [buf](char* buffer, std::size_t size) {
        return static_cast<std::size_t>(buf->sgetn(buffer, static_cast<std::streamsize>(size)));
      },
      source_name, 0);
  const std::streamsize available = buf->in_avail();
  return Parse(&reader, available > 0 ? static_cast<std::size_t>(available) : 0, source_name);
}

void WriteMatrixMarket(const std::string& path, const SparseMatrix& matrix, bool symmetric) {
  File file(std::fopen(path.c_str(), "wb"));
  if (file == nullptr) {
    throw std::runtime_error(
        fmt::format("Matrix Market: cannot open '{}' for writing: {}", path, std::strerror(errno)));
  }
  const auto fail = [&path]() {
    throw std::runtime_error(
        fmt::format("Matrix Market: cannot write '{}': {}", path, std::strerror(errno)));
  };
  Format(matrix, symmetric, [&](const char* data, std::size_t size) {
    if (std::fwrite(data, 1, size, file.get()) != size) fail();
  });
  if (std::fclose(file.release()) != 0) fail();
}

void WriteMatrixMarket(std::ostream& out, const SparseMatrix& matrix, bool symmetric) {
  Format(matrix, symmetric, [&out](const char* data, std::size_t size) {
    out.write(data, static_cast<std::streamsize>(size));
    if (!out) throw std::runtime_error("Matrix Market: writing to the output stream failed");
  });
}

}  // namespace dofc::model
