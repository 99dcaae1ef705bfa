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

namespace {

// A latency [us] from the plant's live status, or "n/a" when there is no sample (no command
// reached the plant for its own step yet, e.g. under a delay rule): never a made-up 0.
std::string Latency(const dofc_wire_NodeProgress& live, double us) {
  if (live.latency_samples == 0 || !(us > 0.0)) return "n/a";
  return fmt::format("{:.0f}", us);
}

}  // namespace

std::string Progress::Line() const {
  const double frac =
      std::clamp(static_cast<double>(step_) / static_cast<double>(steps_), 0.0, 1.0);
  const double e = live_.energy;
  const std::string p50 = Latency(live_, live_.latency_p50_us);
  const std::string p99 = Latency(live_, live_.latency_p99_us);
  // Fits 80 columns: the scenario label gets what the numbers leave (cut with '~').
  const std::string body = fmt::format(
      "t {:.2f}/{:.2f}s {:3.0f}% {}Hz lat {} late {} miss {} ep {} E/E0 {}",
      static_cast<double>(step_) / rate_hz_, static_cast<double>(steps_) / rate_hz_, 100 * frac,
      achieved_hz_ > 0.0 ? fmt::format("{:.0f}", achieved_hz_) : std::string("--"),
      p50 == "n/a" && p99 == "n/a" ? std::string("n/a") : p50 + "/" + p99 + "us", live_.late,
      live_.missing, epoch_, e0_ > 0 ? fmt::format("{:.2g}", e / e0_) : std::string("n/a"));
  constexpr size_t kColumns = 80;
  std::string label = label_;
  const size_t room = body.size() + 3 < kColumns ? kColumns - body.size() - 3 : 0;
  if (label.size() > room) label = room >= 2 ? label.substr(0, room - 1) + "~" : "";
  std::string line = label.empty() ? body : "[" + label + "] " + body;
  if (line.size() > kColumns) line.resize(kColumns);
  return line;
}

void Progress::Update(int64_t step, uint32_t epoch, const dofc_wire_NodeProgress& live) {
  if (verbosity_ == Verbosity::kQuiet) return;
  const auto now = std::chrono::steady_clock::now();
  if (step < step_) return;
  step_ = step;
  epoch_ = epoch;
  live_ = live;
  if (e0_ == 0.0) e0_ = live.energy;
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
