// report.html, plot.html and sweep.html as a reader sees them (issue 18), from worst-case data
// made here (30 modes of tiny amplitude, a one-decade energy, a latency tail beyond the
// histogram, six links with long names, a crash run's faults and epochs, a sweep past the
// delay margin): rendered by headless Chromium, no text element leaves its figure or overlaps
// another, every series of the data has a drawn counterpart, the overflow bin is labelled.
// Screenshots: DOFC_ARTEFACT_DIR/<suite>/<test>/*.png.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "chromium_layout.hpp"
#include "report/html_report.hpp"
#include "testbed/sweep.hpp"
#include "testbed_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::CheckLayout;
using dofc::testing::DrawnSeries;
using dofc::testing::Figure;
using nlohmann::json;
using ::testing::Contains;
using ::testing::HasSubstr;
using ::testing::Not;

// A private temporary directory per test, kept when it fails.
class FiguresTest : public dofc::testing::TestbedFixture {};

// Every layout problem as one readable line each.
std::string Problems(const json& layout) {
  std::string s;
  for (const auto& p : layout["problems"]) s += p.dump() + "\n";
  return s;
}

// A crash run of a 30-mode structure with three pairs, as report.json and the trajectory give it.
dofc::report::RunData WorstCaseRun() {
  dofc::report::RunData d;
  const int modes = 30, steps = 2001;
  const double rate = 100.0;
  d.modal.assign(modes, {});
  d.force.assign(3, {});
  for (int k = 0; k < steps; ++k) {
    const double t = k / rate;
    d.time_s.push_back(t);
    // One decade of energy over the run: 2.0 -> 0.2 J.
    d.energy.push_back(2.0 * std::pow(10.0, -t / 20.0));
    for (int i = 0; i < modes; ++i) {
      // Tiny amplitudes give the widest tick labels (-1.23e-05).
      const double amp = 1.234e-5 / (1 + i);
      d.modal[i].push_back(amp * std::exp(-0.05 * t) * std::cos((1 + i) * 1.3 * t));
    }
    for (int j = 0; j < 3; ++j) d.force[j].push_back(-0.01 * (j + 1) * std::sin(2 * t));
  }
  std::vector<double> latency;
  for (int i = 0; i < 6000; ++i) latency.push_back(600 + (i % 97) * 3.0);
  // A tail beyond 1.2 x the 99.9th percentile: the histogram's last bin holds it.
  for (double v : {3500.0, 5000.0, 6000.0, 7010.0}) latency.push_back(v);
  d.plant = {{"latency_histogram_us", dofc::report::HistogramJson(latency)}};
  json modes_json = json::array();
  for (int m = 1; m <= 3; ++m) {
    modes_json.push_back({{"mode", m},
                          {"frequency", 1.3 * m},
                          {"continuous_damping_ratio", 0.05 / m},
                          {"predicted_damping_ratio", 0.049 / m},
                          {"measured_damping_ratio", m == 3 ? json(nullptr) : json(0.04 / m)},
                          {"measured_note", "the record does not excite this mode"}});
  }
  json links = json::array();
  for (const char* from : {"sa-2", "sa-9", "sa-15"}) {
    for (const char* topic : {"dofc/measurement", "dofc/command"}) {
      links.push_back({{"from", from},
                       {"to", std::string(topic) == "dofc/command" ? "plant" : "sa-15"},
                       {"topic", topic},
                       {"injected_dropped", {{"total", 12}}},
                       {"not_arrived", 3},
                       {"delayed", 200}});
    }
  }
  d.report = {
      {"scenario", "worst-case-30-modes"},
      {"stations", {2, 9, 15}},
      {"design",
       {{"added_damping", {0.05, 0.025, 0.01}},
        {"rate_diag", json::array()},
        {"displacement_diag", json::array()}}},
      {"certificate", {{"basis", "Theorem 2.1 on the physical 30x30 matrices"}}},
      {"loop",
       {{"mode", "lockstep"},
        {"rate_hz", rate},
        {"steps", steps - 1},
        {"latency_us", {{"p50", 750.0}, {"p99", 3400.0}, {"max", 7010.0}, {"samples", 6040}}},
        {"late", 4},
        {"missing", 7},
        {"held", 2},
        {"too_old", 0},
        {"events", json::array({{{"step", 1200}, {"event", "watchdog"}, {"station", 9}}})}}},
      {"energy", {{"initial", 2.0}, {"final", 0.2}}},
      {"verdict",
       {{"observed", "decaying"},
        {"predicted_stable", true},
        {"agrees", true},
        {"reason", "energy decayed"}}},
      {"modes", modes_json},
      {"measured_method", "envelope"},
      {"modes_method", "synthetic"},
      {"network",
       {{"links", links},
        {"command_age_steps", {{"histogram", {0, 1200, 3000, 40, 2}}, {"p50", 2}}}}},
      {"epochs",
       {{{"epoch", 1}, {"first_step", 0}, {"stations", {2, 9, 15}}},
        {{"epoch", 2}, {"first_step", 512}, {"stations", {2, 15}}},
        {{"epoch", 3}, {"first_step", 905}, {"stations", {2, 9, 15}}}}},
      {"faults",
       {{{"event", "kill"}, {"node", "sa-9"}, {"step", 400}},
        {{"event", "restart"}, {"node", "sa-9"}, {"step", 800}},
        {{"event", "link_down"}, {"node", "sa-15"}, {"step", 410}}}},
      {"fault_windows", {{{"what", "partition sa-15"}, {"start_s", 4.1}, {"end_s", 5.0}}}},
      {"nodes", json::array()}};
  return d;
}

void ExpectEverySeriesDrawn(const json& layout, const dofc::report::RunData& d) {
  const json same = Figure(layout, "fig-modes-same");
  ASSERT_TRUE(same.is_object());
  const auto drawn = DrawnSeries(same);
  for (size_t i = 1; i <= d.modal.size(); ++i) {
    EXPECT_THAT(drawn, Contains("x" + std::to_string(i))) << "mode " << i << " not drawn";
  }
  // The controlled modes of report.json each have their own-scale figure.
  for (const auto& m : d.report["modes"]) {
    EXPECT_TRUE(Figure(layout, "fig-mode-" + m["mode"].dump()).is_object()) << m;
  }
  const auto forces = DrawnSeries(Figure(layout, "fig-forces"));
  for (const auto& s : d.report["stations"]) {
    EXPECT_THAT(forces, Contains("u at " + s.dump()));
  }
  EXPECT_EQ(DrawnSeries(Figure(layout, "fig-energy")).size(), 1u);
  // Links: one bar per link and series.
  const json loss = Figure(layout, "fig-loss");
  const json links = d.report["network"].value("links", json::array());
  if (!links.empty()) {
    ASSERT_TRUE(loss.is_object());
    EXPECT_EQ(loss["bars"].size(), 3 * links.size());
  }
  // Every epoch, fault and window is an event of the timeline.
  const json timeline = Figure(layout, "fig-timeline");
  ASSERT_TRUE(timeline.is_object());
  size_t epochs = 0, faults = 0;
  for (const auto& lane : timeline["events"]) {
    epochs += lane == "epochs";
    faults += lane == "faults";
  }
  EXPECT_EQ(epochs, d.report.value("epochs", json::array()).size());
  EXPECT_EQ(faults, d.report.value("faults", json::array()).size());
  // The age histogram's bars.
  const json age = Figure(layout, "fig-age");
  ASSERT_TRUE(age.is_object());
  EXPECT_EQ(age["bars"].size(), d.report["network"]["command_age_steps"]["histogram"].size());
}

TEST_F(FiguresTest, ReportOfACrashRunWithThirtyModesIsCompleteAndLegible) {
  const dofc::report::RunData d = WorstCaseRun();
  const fs::path html = dir_ / "report.html";
  dofc::report::WriteHtmlReport(d, html.string());
  const json layout = CheckLayout(html, dofc::testing::ArtefactDir() / "report.png", dir_ / "work");
  ASSERT_TRUE(layout.is_object());
  EXPECT_TRUE(layout["problems"].empty()) << Problems(layout);
  ExpectEverySeriesDrawn(layout, d);
  // The latency tail beyond the last bin is labelled with its count and the maximum.
  const json latency = Figure(layout, "fig-latency");
  ASSERT_TRUE(latency.is_object());
  const double beyond = d.plant["latency_histogram_us"]["beyond_last_edge"];
  ASSERT_GT(beyond, 0);
  EXPECT_EQ(latency["overflow_bars"], 1);
  ASSERT_EQ(latency["overflow_labels"].size(), 1u);
  EXPECT_THAT(latency["overflow_labels"][0].get<std::string>(),
              HasSubstr(fmt::format("+ {:.0f} beyond", beyond)));
  EXPECT_THAT(latency["overflow_labels"][0].get<std::string>(), HasSubstr("max 7010"));
  // One decade of energy still gets labels between the decades.
  EXPECT_GE(Figure(layout, "fig-energy")["texts"].get<int>(), 10);
  // Only modes 1-10 have their own scale, and the page says so.
  std::ifstream f(html);
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_THAT(ss.str(), HasSubstr("Modes 1–10 of 30 on their own scale"));
  EXPECT_THAT(ss.str(), HasSubstr("id=\"damping-note\""));  // crash: prediction undegraded
  EXPECT_THAT(ss.str(), HasSubstr("added damping ratios 0.05, 0.025, 0.01"));
  EXPECT_THAT(ss.str(), Not(HasSubstr("{&quot;")));  // no raw JSON in the tables
  EXPECT_THAT(ss.str(), Not(HasSubstr("<th></th>")));
}

TEST_F(FiguresTest, ReportWithoutLatencySamplesSaysNotApplicable) {
  dofc::report::RunData d = WorstCaseRun();
  d.report["loop"]["latency_us"] = {{"p50", 0.0}, {"p99", 0.0}, {"max", 0.0}, {"samples", 0}};
  d.plant = {{"latency_histogram_us", dofc::report::HistogramJson({})}};
  d.report["network"].erase("links");
  const fs::path html = dir_ / "report.html";
  dofc::report::WriteHtmlReport(d, html.string());
  std::ifstream f(html);
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_THAT(ss.str(), HasSubstr("<td>n/a / n/a / n/a</td>"));
  EXPECT_THAT(ss.str(), HasSubstr("id=\"fig-loss\" class=\"no-figure\""));
  const json layout = CheckLayout(html, dofc::testing::ArtefactDir() / "report.png", dir_ / "work");
  ASSERT_TRUE(layout.is_object());
  EXPECT_TRUE(layout["problems"].empty()) << Problems(layout);
}

TEST_F(FiguresTest, SweepShowsPredictedLinesMeasuredMarkersAndTheMargin) {
  json points = json::array();
  const std::vector<double> delays{0, 10, 20, 30, 40, 50}, losses{0, 0.1};
  for (double loss : losses) {
    for (double d : delays) {
      json modes = json::array();
      for (int m = 1; m <= 3; ++m) {
        modes.push_back({{"mode", m},
                         {"frequency", 1.3 * m},
                         {"predicted_damping_ratio", 0.05 / m - d * 0.0011},
                         {"measured_damping_ratio", 0.05 / m - d * 0.0012 + loss * 0.01}});
      }
      points.push_back({{"delay_ms", d},
                        {"loss", loss},
                        {"modes", modes},
                        {"sampled_spectral_radius", d >= 40 ? 1.0015 + d * 1e-4 : 0.999}});
    }
  }
  const json sweep = {{"link", {{"from", ""}, {"to", "plant"}, {"topic", ""}}},
                      {"prediction", "sampled loop with the constant delays"},
                      {"points", points}};
  const fs::path html = dir_ / "sweep.html";
  const std::string page = dofc::nodes::SweepHtml(sweep, delays, losses);
  std::ofstream(html) << page;
  EXPECT_THAT(page, HasSubstr("links from any node to plant, topic any loop topic"));
  EXPECT_THAT(page, Not(HasSubstr("{\"")));
  const json layout = CheckLayout(html, dofc::testing::ArtefactDir() / "sweep.png", dir_ / "work");
  ASSERT_TRUE(layout.is_object());
  EXPECT_TRUE(layout["problems"].empty()) << Problems(layout);
  for (double loss : losses) {
    const json fig = Figure(layout, fmt::format("fig-sweep-delay-loss{:g}", loss));
    ASSERT_TRUE(fig.is_object()) << loss;
    EXPECT_EQ(fig["vmarkers"], 1) << "the predicted margin is marked";
    for (int m = 1; m <= 3; ++m) {
      bool line = false, markers = false;
      for (const auto& s : fig["series"]) {
        if (s["name"] == fmt::format("mode {} predicted", m)) line = s["style"] == "line";
        if (s["name"] == fmt::format("mode {} measured", m)) markers = s["style"] == "markers";
      }
      EXPECT_TRUE(line && markers) << "mode " << m << ": predicted a line, measured markers";
      EXPECT_EQ(fig["markers"].value(fmt::format("mode {} measured", m), 0), 6);
    }
  }
  for (double d : delays) {
    EXPECT_TRUE(Figure(layout, fmt::format("fig-sweep-loss-delay{:g}", d)).is_object()) << d;
  }
}

}  // namespace
