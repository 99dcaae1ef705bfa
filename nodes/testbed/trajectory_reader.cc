#include "testbed/trajectory_reader.hpp"

#include <fmt/format.h>

#include <cctype>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <vector>

namespace dofc::nodes {
namespace {

bool IsColumn(const std::string& cell, char prefix) {
  return cell.size() >= 2 && cell[0] == prefix && std::isdigit(static_cast<unsigned char>(cell[1]));
}

}  // namespace

TrajectoryReader::TrajectoryReader(std::string path) : path_(std::move(path)) {
  std::ifstream f(path_);
  if (!f) throw std::runtime_error(fmt::format("trajectory: cannot read '{}'", path_));
  std::string header;
  if (!std::getline(f, header) || header.rfind("step,", 0) != 0) {
    throw std::runtime_error(
        fmt::format("trajectory: {}:1: expected the header 'step,time_s,energy_J,...', got '{}'",
                    path_, header.substr(0, 60)));
  }
  size_t begin = 0;
  while (begin <= header.size()) {
    size_t end = header.find(',', begin);
    if (end == std::string::npos) end = header.size();
    const std::string cell = header.substr(begin, end - begin);
    if (IsColumn(cell, 'x')) ++modes_;
    if (IsColumn(cell, 'u')) ++pairs_;
    begin = end + 1;
  }
}

int64_t TrajectoryReader::CountRows() const {
  std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path_.c_str(), "rb"), &std::fclose);
  if (!f) throw std::runtime_error(fmt::format("trajectory: cannot read '{}'", path_));
  std::vector<char> buf(1 << 16);
  int64_t lines = 0;
  size_t got = 0;
  while ((got = std::fread(buf.data(), 1, buf.size(), f.get())) > 0) {
    for (size_t i = 0; i < got; ++i) lines += buf[i] == '\n';
  }
  return std::max<int64_t>(0, lines - 1);  // the header
}

int64_t TrajectoryReader::ForEachRow(
    const std::function<void(int64_t, std::span<const double>)>& row) {
  std::ifstream f(path_);
  if (!f) throw std::runtime_error(fmt::format("trajectory: cannot read '{}'", path_));
  std::string line;
  std::getline(f, line);
  partial_rows_ = 0;
  std::vector<double> cells(width());
  int64_t k = 0;
  for (int64_t line_number = 2; std::getline(f, line); ++line_number) {
    if (f.eof()) {  // no '\n' after it: a row cut by a kill
      partial_rows_ = line.empty() ? 0 : 1;
      break;
    }
    size_t n = 0, begin = 0;
    while (begin <= line.size()) {
      size_t end = line.find(',', begin);
      if (end == std::string::npos) end = line.size();
      if (n >= cells.size()) {
        throw std::runtime_error(fmt::format("trajectory: {}:{}: more than the header's {} cells",
                                             path_, line_number, cells.size()));
      }
      // from_chars: exact (the writer's 17 digits come back bit for bit, subnormals, inf and
      // nan included) and several times faster than strtod; an overflow is an error.
      double v = 0.0;
      const char* first = line.data() + begin;
      const char* last = line.data() + end;
      const auto [stop, ec] = std::from_chars(first, last, v);
      if (end == begin || ec != std::errc() || stop != last) {
        throw std::runtime_error(fmt::format("trajectory: {}:{}: '{}' is not a number", path_,
                                             line_number, line.substr(begin, end - begin)));
      }
      cells[n++] = v;
      begin = end + 1;
    }
    if (n != cells.size()) {
      throw std::runtime_error(fmt::format("trajectory: {}:{}: {} cells, the header has {}", path_,
                                           line_number, n, cells.size()));
    }
    row(k++, cells);
  }
  return k;
}

}  // namespace dofc::nodes
