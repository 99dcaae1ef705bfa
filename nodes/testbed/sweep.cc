#include "testbed/sweep.hpp"

#include "design/design_command.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "model/input_error.hpp"
#include "report/svg_plot.hpp"

namespace dofc::nodes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

double ParseValue(std::string v, const std::string& flag, const std::string& text, bool unit_ms) {
  double scale = 1.0;
  if (unit_ms) {
    if (v.size() > 2 && v.compare(v.size() - 2, 2, "ms") == 0) {
      v.resize(v.size() - 2);
    } else if (v.size() > 1 && v.back() == 's') {
      v.pop_back();
      scale = 1e3;
    }
  }
  size_t used = 0;
  double x = 0.0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size() || !std::isfinite(x)) {
    throw model::InputError(fmt::format("sweep: {} '{}': '{}' is not a number{}", flag, text, v,
                                        unit_ms ? " (with optional unit ms or s)" : ""));
  }
  return x * scale;
}

// The links the swept rule acts on, in words (not JSON).
std::string LinkText(const json& link) {
  auto part = [&link](const char* key, const char* any) {
    const std::string v = link.value(key, std::string());
    return v.empty() ? std::string(any) : v;
  };
  return fmt::format("from {} to {}, topic {}", part("from", "any node"), part("to", "any node"),
                     part("topic", "any loop topic"));
}

bool PredictedUnstable(const json& point) {
  const json rho = point.value("sampled_spectral_radius", json());
  return rho.is_number() && rho.get<double>() >= 1.0;
}

}  // namespace

std::string SweepHtml(const json& sweep, const std::vector<double>& delays,
                      const std::vector<double>& losses) {
  std::string body;
  auto figure = [&](const std::string& id, const std::string& title, const std::string& x_label,
                    bool by_delay, double fixed) {
    std::vector<report::Series> series;
    size_t modes = 0;
    for (const auto& p : sweep["points"]) modes = std::max(modes, p.value("modes", json::array()).size());
    // The predicted delay margin: the first swept delay whose sampled loop is unstable.
    double first_unstable = NAN, last_stable = NAN, rho_at = NAN;
    for (size_t m = 0; m < modes; ++m) {
      std::vector<double> x, predicted, x_measured, measured;
      for (const auto& p : sweep["points"]) {
        if ((by_delay ? p["loss"].get<double>() : p["delay_ms"].get<double>()) != fixed) continue;
        if (!p.contains("modes") || p["modes"].size() <= m) continue;
        x.push_back(by_delay ? p["delay_ms"].get<double>() : p["loss"].get<double>());
        predicted.push_back(p["modes"][m]["predicted_damping_ratio"].get<double>());
        if (m == 0 && by_delay) {
          if (PredictedUnstable(p)) {
            if (!(x.back() >= first_unstable)) {
              first_unstable = x.back();
              rho_at = p["sampled_spectral_radius"].get<double>();
            }
          } else if (!(x.back() <= last_stable)) {
            last_stable = x.back();
          }
        }
        // A null measurement (not determinable) is no point of the measured series.
        const auto& got = p["modes"][m]["measured_damping_ratio"];
        if (got.is_number()) {
          x_measured.push_back(x.back());
          measured.push_back(got.get<double>());
        }
      }
      const std::string color = report::LinePlotColor(m);
      // Predicted: a line; measured: open markers, no line (the same colour per mode).
      series.push_back(report::Line(fmt::format("mode {} predicted", m + 1), x, predicted, color));
      report::Series pts =
          report::Line(fmt::format("mode {} measured", m + 1), x_measured, measured, color);
      pts.markers = true;
      pts.line = false;
      series.push_back(pts);
    }
    report::PlotOptions o = report::Plot(id, title, x_label, "damping ratio");
    if (std::isfinite(first_unstable)) {
      o.markers.push_back(
          {first_unstable,
           fmt::format("predicted unstable from {:g} ms (|z| = {:.4g}){}", first_unstable, rho_at,
                       std::isfinite(last_stable) ? fmt::format("; stable at {:g} ms", last_stable)
                                                  : std::string()),
           "#b71c1c"});
    } else if (by_delay && std::isfinite(last_stable)) {
      o.caption = fmt::format("predicted stable at every swept delay (up to {:g} ms)", last_stable);
    }
    body += report::LinePlot(o, series);
  };
  for (double p : losses) {
    figure(fmt::format("fig-sweep-delay-loss{:g}", p),
           fmt::format("Damping versus delay (loss {:g})", p), "added delay [ms]", true, p);
  }
  if (losses.size() > 1) {
    for (double d : delays) {
      figure(fmt::format("fig-sweep-loss-delay{:g}", d),
             fmt::format("Damping versus loss (delay {:g} ms)", d), "loss probability", false, d);
    }
  }
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>dofc sweep"
         "</title><style>body{font-family:'DejaVu Sans',sans-serif;margin:24px}</style></head>"
         "<body>\n<h1>dofc testbed sweep</h1>\n<p>" +
         report::Escape(sweep.value("prediction", std::string())) + "; swept rule on the links " +
         report::Escape(LinkText(sweep.value("link", json::object()))) +
         ". Lines: predicted; open circles: measured.</p>\n" + body + "</body></html>\n";
}

namespace {

void WriteSweepHtml(const json& sweep, const std::vector<double>& delays,
                    const std::vector<double>& losses, const std::string& path) {
  std::ofstream(path) << SweepHtml(sweep, delays, losses);
}

}  // namespace

std::vector<double> ParseSweepRange(const std::string& text, const std::string& flag,
                                    bool unit_ms) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t i = 0; i <= text.size(); ++i) {
    if (i == text.size() || text[i] == ':') {
      parts.push_back(text.substr(start, i - start));
      start = i + 1;
    }
  }
  if (parts.size() == 1) return {ParseValue(parts[0], flag, text, unit_ms)};
  if (parts.size() != 3) {
    throw model::InputError(fmt::format(
        "sweep: {} '{}': got {} fields, expected FROM:TO:STEP or one value", flag, text,
        parts.size()));
  }
  const double a = ParseValue(parts[0], flag, text, unit_ms);
  const double b = ParseValue(parts[1], flag, text, unit_ms);
  const double step = ParseValue(parts[2], flag, text, unit_ms);
  if (!(step > 0.0) || !(b >= a)) {
    throw model::InputError(fmt::format(
        "sweep: {} '{}': got from {} to {} step {}, expected step > 0 and to >= from", flag,
        text, a, b, step));
  }
  const auto count = static_cast<int64_t>(std::floor((b - a) / step + 1e-9)) + 1;
  if (count > 1000) {
    throw model::InputError(
        fmt::format("sweep: {} '{}': {} points; at most 1000", flag, text, count));
  }
  std::vector<double> v;
  for (int64_t i = 0; i < count; ++i) v.push_back(a + static_cast<double>(i) * step);
  return v;
}

int RunSweep(const SweepOptions& o) {
  const std::vector<double> delays_ms = ParseSweepRange(o.delay, "--delay", true);
  const std::vector<double> losses = ParseSweepRange(o.loss, "--loss", false);
  for (double d : delays_ms) {
    if (d < 0) throw model::InputError(fmt::format("sweep: --delay '{}': {} ms < 0", o.delay, d));
  }
  for (double p : losses) {
    if (p < 0 || p > 1) {
      throw model::InputError(
          fmt::format("sweep: --loss '{}': {} is not a probability in [0, 1]", o.loss, p));
    }
  }
  const fs::path root = o.base.out_dir.empty() ? fs::path("sweep") : fs::path(o.base.out_dir);
  fs::create_directories(root);
  json points = json::array();
  std::ofstream csv(root / "sweep.csv");
  // Units in the column names; `predicted` says whether the sampled loop of the point (its
  // constant delays) is stable, so a point past the delay margin is never just "ok".
  csv << "delay_ms,loss,mode,frequency_rad_s,predicted_damping_ratio,measured_damping_ratio,"
         "energy_initial_J,energy_final_J,sampled_spectral_radius,predicted,status\n";
  int failures = 0;
  std::cout << fmt::format("{:>9} {:>6} {:>5} {:>11} {:>10} {:>10} {:>11}\n", "delay_ms",
                           "loss", "mode", "freq_rad_s", "predicted", "measured",
                           "E_end/E_0");
  for (double d : delays_ms) {
    for (double p : losses) {
      LauncherOptions lo = o.base;
      lo.quiet = true;
      lo.label = fmt::format("delay {:g} ms loss {:g}", d, p);
      lo.out_dir = (root / fmt::format("delay{:g}ms_loss{:g}", d, p)).string();
      transport::LinkRule rule;
      rule.from = o.from;
      rule.to = o.to;
      rule.topic = o.topic;
      rule.delay_ms = d;
      rule.loss = p;
      rule.origin = fmt::format("sweep point delay {} ms loss {}", d, p);
      if (d > 0 || p > 0) lo.extra_rules.push_back(rule);
      const int rc = RunTestbed(lo);
      json point = {{"delay_ms", d}, {"loss", p}, {"out", lo.out_dir}, {"exit_code", rc}};
      // Exit 4 (diverged or interlocked) is a result past the delay margin, not a failure.
      if ((rc != 0 && rc != kExitInterlocked) ||
          !fs::exists(fs::path(lo.out_dir) / "report.json")) {
        ++failures;
        points.push_back(point);
        csv << fmt::format("{},{},,,,,,,,,failed ({})\n", d, p, rc);
        continue;
      }
      const json r = json::parse(std::ifstream(fs::path(lo.out_dir) / "report.json"));
      point["modes"] = r["modes"];
      point["energy"] = r["energy"];
      point["sampled_spectral_radius"] = r["sampled_spectral_radius"];
      point["loop_delay_steps"] = r["loop_delay_steps"];
      point["injected"] = r["network"]["injected"];
      point["verdict"] = r["verdict"];
      points.push_back(point);
      const bool unstable = PredictedUnstable(point);
      // The observed verdict, marked when the prediction says the loop is unstable.
      const std::string observed =
          r["verdict"]["observed"].get<std::string>() + (unstable ? " (predicted unstable)" : "");
      const json rho = r["sampled_spectral_radius"];
      const double e0 = r["energy"]["initial"].get<double>();
      const double e1 = r["energy"]["final"].get<double>();
      for (const auto& m : r["modes"]) {
        const auto& measured = m["measured_damping_ratio"];
        const std::string got =
            measured.is_number() ? fmt::format("{}", measured.get<double>()) : "";
        csv << fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", d, p, m["mode"].get<int>(),
                           m["frequency"].get<double>(), m["predicted_damping_ratio"].get<double>(),
                           got, e0, e1, rho.is_number() ? fmt::format("{}", rho.get<double>()) : "",
                           unstable ? "unstable" : "stable", observed);
        std::cout << fmt::format(
            "{:>9g} {:>6g} {:>5} {:>11.4f} {:>10.5f} {:>10} {:>11.3e} {}\n", d, p,
            m["mode"].get<int>(), m["frequency"].get<double>(),
            m["predicted_damping_ratio"].get<double>(),
            measured.is_number() ? fmt::format("{:.5f}", measured.get<double>()) : "n/a",
            e0 > 0 ? e1 / e0 : 0.0, observed);
      }
    }
  }
  const json sweep = {
      {"scenario", o.base.scenario},
      {"link", {{"from", o.from}, {"to", o.to}, {"topic", o.topic}}},
      {"prediction",
       "sampled loop with the constant delays (per term); loss is not in the prediction"},
      {"points", points}};
  std::ofstream(root / "sweep.json") << sweep.dump(2) << '\n';
  WriteSweepHtml(sweep, delays_ms, losses, (root / "sweep.html").string());
  std::cout << fmt::format("dofc testbed sweep: {} points, {} failed; {}\n", points.size(),
                           failures, (root / "sweep.json").string());
  return failures == 0 ? 0 : 1;
}

}  // namespace dofc::nodes
