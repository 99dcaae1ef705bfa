#include "testbed/trajectory_stream.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iterator>
#include <stdexcept>

namespace dofc::nodes {

std::string TrajectoryStream::Header(Eigen::Index modes, Eigen::Index pairs) {
  std::string out = "step,time_s,energy_J";
  for (Eigen::Index i = 1; i <= modes; ++i) out += fmt::format(",x{}_m_sqrt_kg", i);
  for (Eigen::Index i = 1; i <= modes; ++i) out += fmt::format(",v{}_m_sqrt_kg_per_s", i);
  for (Eigen::Index i = 1; i <= pairs; ++i) out += fmt::format(",u{}_N", i);
  return out + '\n';
}

uint64_t TrajectoryStream::MaxRowBytes(Eigen::Index modes, Eigen::Index pairs) {
  // "-1.2345678901234567e-308" is 24 characters; the step at most 20; a comma or '\n' each.
  return 21 + static_cast<uint64_t>(2 + 2 * modes + pairs) * 25;
}

const char* TrajectoryStream::StatusName(Status s) noexcept {
  switch (s) {
    case Status::kOk:
      return "ok";
    case Status::kCapped:
      return "capped";
    case Status::kDiskFull:
      return "disk_full";
    case Status::kError:
      return "error";
  }
  return "error";
}

TrajectoryStream::TrajectoryStream(Options options) : o_(std::move(options)) {
  if (o_.block_rows == 0) o_.block_rows = 1;
  if (o_.blocks < 2) o_.blocks = 2;
  fd_ = ::open(o_.path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw std::runtime_error(
        fmt::format("trajectory: cannot create '{}': {}", o_.path, std::strerror(errno)));
  }
  const size_t block_bytes = o_.block_rows * MaxRowBytes(o_.modes, o_.pairs);
  for (size_t i = 0; i < o_.blocks; ++i) {
    free_.emplace_back();
    free_.back().text.reserve(block_bytes);
  }
  current_ = std::move(free_.back());
  free_.pop_back();
  Block header{Header(o_.modes, o_.pairs), 0};
  if (!WriteBlock(header)) {
    const std::string why = error_;
    ::close(fd_);
    throw std::runtime_error(fmt::format("trajectory: cannot write the header: {}", why));
  }
  accepted_bytes_ = header.text.size();
  writer_ = std::thread([this] { WriterLoop(); });
}

TrajectoryStream::~TrajectoryStream() { Finish(); }

bool TrajectoryStream::WriteBlock(const Block& b) {
  const char* p = b.text.data();
  size_t left = b.text.size();
  while (left > 0) {
    const ssize_t w = ::write(fd_, p, left);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      const int err = w < 0 ? errno : ENOSPC;
      // Whole rows only: cut back what part of the block went out.
      const int cut = ::ftruncate(fd_, static_cast<off_t>(committed_bytes_));
      std::lock_guard<std::mutex> lock(mu_);
      status_ = err == ENOSPC || err == EFBIG || err == EDQUOT ? Status::kDiskFull : Status::kError;
      error_ = fmt::format("writing '{}' failed ({}): kept the {} whole rows before it{}", o_.path,
                           std::strerror(err), committed_rows_,
                           cut == 0 ? "" : "; cutting back the partial block failed too");
      return false;
    }
    p += w;
    left -= static_cast<size_t>(w);
  }
  std::lock_guard<std::mutex> lock(mu_);
  committed_bytes_ += b.text.size();
  committed_rows_ += b.rows;
  return true;
}

void TrajectoryStream::WriterLoop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    cv_.wait(lock, [&] { return !full_.empty() || finishing_; });
    if (full_.empty()) return;
    Block b = std::move(full_.front());
    full_.pop_front();
    const bool ok = status_ == Status::kOk;
    lock.unlock();
    if (ok) WriteBlock(b);
    b.text.clear();
    b.rows = 0;
    lock.lock();
    free_.push_back(std::move(b));
    cv_.notify_all();
  }
}

void TrajectoryStream::Handoff() noexcept {
  std::unique_lock<std::mutex> lock(mu_);
  full_.push_back(std::move(current_));
  if (free_.empty()) {
    ++stalls_;
    cv_.notify_all();
    cv_.wait(lock, [&] { return !free_.empty(); });
  }
  current_ = std::move(free_.back());
  free_.pop_back();
  cv_.notify_all();
}

TrajectoryStream::Status TrajectoryStream::Append(int64_t step, double time_s, double energy_j,
                                                  const Eigen::VectorXd& state,
                                                  const Eigen::VectorXd& force) noexcept {
  if (local_ != Status::kOk) return local_;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (status_ != Status::kOk) return local_ = status_;
  }
  const size_t before = current_.text.size();
  try {
    auto out = std::back_inserter(current_.text);
    fmt::format_to(out, "{},{:.17g},{:.17g}", step, time_s, energy_j);
    for (Eigen::Index i = 0; i < 2 * o_.modes; ++i) fmt::format_to(out, ",{:.17g}", state(i));
    for (Eigen::Index i = 0; i < o_.pairs; ++i) {
      fmt::format_to(out, ",{:.17g}", i < force.size() ? force(i) : 0.0);
    }
    current_.text += '\n';
  } catch (...) {
    current_.text.resize(before);
    std::lock_guard<std::mutex> lock(mu_);
    error_ = fmt::format("formatting row {} of '{}' failed", rows_, o_.path);
    return local_ = status_ = Status::kError;
  }
  const uint64_t row_bytes = current_.text.size() - before;
  if (o_.max_bytes > 0 && accepted_bytes_ + row_bytes > o_.max_bytes) {
    current_.text.resize(before);
    std::lock_guard<std::mutex> lock(mu_);
    error_ = fmt::format("'{}' reached its cap of {} bytes (trajectory.max_size_mb) after {} rows",
                         o_.path, o_.max_bytes, rows_);
    return local_ = Status::kCapped;
  }
  accepted_bytes_ += row_bytes;
  ++rows_;
  last_step_ = step;
  if (++current_.rows >= static_cast<int64_t>(o_.block_rows)) Handoff();
  return Status::kOk;
}

TrajectoryStream::Status TrajectoryStream::Finish() noexcept {
  if (finished_) return status();
  finished_ = true;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (current_.rows > 0) full_.push_back(std::move(current_));
    finishing_ = true;
  }
  cv_.notify_all();
  if (writer_.joinable()) writer_.join();
  if (fd_ >= 0) {
    if (::close(fd_) != 0) {
      std::lock_guard<std::mutex> lock(mu_);
      if (status_ == Status::kOk) {
        status_ = Status::kError;
        error_ = fmt::format("closing '{}' failed: {}", o_.path, std::strerror(errno));
      }
    }
    fd_ = -1;
  }
  return status();
}

TrajectoryStream::Status TrajectoryStream::status() const noexcept {
  std::lock_guard<std::mutex> lock(mu_);
  return status_ != Status::kOk ? status_ : local_;
}

int64_t TrajectoryStream::rows_written() const noexcept {
  std::lock_guard<std::mutex> lock(mu_);
  return committed_rows_;
}

uint64_t TrajectoryStream::bytes_written() const noexcept {
  std::lock_guard<std::mutex> lock(mu_);
  return committed_bytes_;
}

TrajectoryFileSummary TrajectoryStream::Summary() const {
  std::string why = error();
  return {.path = "trajectory.csv",
          .status = StatusName(status()),
          .rows = rows_written(),
          .bytes = bytes_written(),
          .last_step = last_step_,
          .max_bytes = o_.max_bytes > 0 ? std::optional<uint64_t>(o_.max_bytes) : std::nullopt,
          .stalls = stalls_,
          .error = why.empty() ? std::nullopt : std::optional<std::string>(std::move(why))};
}

std::string TrajectoryStream::error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return error_;
}

}  // namespace dofc::nodes
