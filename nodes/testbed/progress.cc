#include "testbed/progress.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>

namespace dofc::nodes {

Progress::Progress(std::FILE* out, Verbosity verbosity, std::string label, int64_t steps,
                   double rate_hz)
    : out_(out),
      verbosity_(verbosity),
      tty_(isatty(fileno(out)) == 1),
      label_(std::move(label)),
      steps_(std::max<int64_t>(steps, 1)),
      rate_hz_(rate_hz),
      last_print_(std::chrono::steady_clock::now() - std::chrono::seconds(10)),
      rate_since_(std::chrono::steady_clock::now()) {}

std::string Progress::Line() const {
  const double frac = std::clamp(static_cast<double>(step_) / static_cast<double>(steps_), 0.0, 1.0);
  const int filled = static_cast<int>(frac * 20);
  const double e = live_.value("e", 0.0);
  return fmt::format(
      "[{}] t {:.2f}/{:.2f} s [{}{}] {:3.0f}%  {:.0f} Hz  latency p50 {:.0f} us p99 {:.0f} us  "
      "late {} missing {}  epoch {}  E/E0 {:.3g}",
      label_, static_cast<double>(step_) / rate_hz_, static_cast<double>(steps_) / rate_hz_,
      std::string(static_cast<size_t>(filled), '#'), std::string(static_cast<size_t>(20 - filled), '.'),
      100 * frac, achieved_hz_, live_.value("lat50", 0.0), live_.value("lat99", 0.0),
      live_.value("late", 0), live_.value("missing", 0), epoch_, e0_ > 0 ? e / e0_ : 0.0);
}

void Progress::Update(int64_t step, uint32_t epoch, const nlohmann::json& live) {
  if (verbosity_ == Verbosity::kQuiet) return;
  const auto now = std::chrono::steady_clock::now();
  if (step < step_) return;
  step_ = step;
  epoch_ = epoch;
  if (live.is_object()) {
    live_ = live;
    if (e0_ == 0.0 && live.contains("e")) e0_ = live["e"].get<double>();
  }
  const double since = std::chrono::duration<double>(now - rate_since_).count();
  if (since >= 0.5) {
    achieved_hz_ = static_cast<double>(step_ - rate_step_) / since;
    rate_step_ = step_;
    rate_since_ = now;
  }
  const double quiet_s = std::chrono::duration<double>(now - last_print_).count();
  bool due = false;
  if (tty_) {
    due = quiet_s >= 0.1;
  } else {
    const int decile = static_cast<int>(10 * step_ / steps_);
    due = decile > last_decile_ || (verbosity_ == Verbosity::kVerbose && quiet_s >= 1.0);
    if (decile > last_decile_) last_decile_ = decile;
  }
  if (!due) return;
  last_print_ = now;
  printed_ = true;
  if (tty_) {
    std::fprintf(out_, "\r%s\x1b[K", Line().c_str());
  } else {
    std::fprintf(out_, "%s\n", Line().c_str());
  }
  std::fflush(out_);
}

void Progress::Finish(int64_t step) {
  if (verbosity_ == Verbosity::kQuiet || !printed_) return;
  step_ = std::max(step_, step);
  if (tty_) {
    std::fprintf(out_, "\r%s\x1b[K\n", Line().c_str());
  } else {
    std::fprintf(out_, "%s\n", Line().c_str());
  }
  std::fflush(out_);
}

void Progress::Note(const std::string& what) const {
  if (verbosity_ == Verbosity::kQuiet) return;
  std::fprintf(out_, "%s: %s\n", label_.c_str(), what.c_str());
  std::fflush(out_);
}

}  // namespace dofc::nodes
