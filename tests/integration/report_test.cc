// The experiment seen: report.html of a real testbed run rendered by headless Chromium
// (Debian's chromium), every figure present with data, no console error, no network request;
// the plotted energy curve against report.json; the live status line under a pseudo-terminal
// (script(1)) and in plain (pipe) mode.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "chromium_layout.hpp"
#include "process_runner.hpp"
#include "testbed_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using dofc::testing::RunBinary;
using dofc::testing::RunDofc;
using nlohmann::json;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kScenario =
    std::string(dofc::testing::kEx21Scenario) +
    "run { mode: LOCKSTEP rate_hz: 100 duration_s: 8 }\n"
    "network { seed: 1 rule { from: \"sa-2\" to: \"sa-9\" loss: 0.1 }\n"
    "  partition { nodes: [\"sa-9\"] start_s: 3 end_s: 4 } }\n";

std::string Slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The attribute `name` of the first element matching `tag ... id="id"` in `html`.
std::string Element(const std::string& html, const std::string& id) {
  const auto at = html.find("id=\"" + id + "\"");
  if (at == std::string::npos) return "";
  const auto end = html.find("</svg>", at);
  return html.substr(at, end == std::string::npos ? std::string::npos : end - at);
}

double Attr(const std::string& element, const std::string& name) {
  const std::regex re(name + "=\"([^\"]+)\"");
  std::smatch m;
  if (!std::regex_search(element, m, re)) return NAN;
  return std::stod(m[1].str());
}

class ReportTest : public dofc::testing::TestbedFixture {
 protected:
  // A quiet testbed run of kScenario into Dir("run"); its report.json.
  json RunQuiet() {
    const fs::path scenario = dir_ / "s.pbtxt";
    std::ofstream(scenario) << kScenario;
    const auto run = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("run"), "--quiet"},
                             std::chrono::seconds(240));
    EXPECT_EQ(run.exit_code, 0) << run;
    return run.exit_code == 0 ? Read(dir_ / "run" / "report.json") : json();
  }
};

TEST_F(ReportTest, ChromiumRendersEveryFigureWithoutErrorsOrRequests) {
  const fs::path scenario = dir_ / "s.pbtxt";
  std::ofstream(scenario) << kScenario;
  const auto run = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("run")},
                           std::chrono::seconds(240));
  ASSERT_EQ(run.exit_code, 0) << run;
  const fs::path html = dir_ / "run" / "report.html";
  ASSERT_TRUE(fs::exists(html));
  const std::string source = Slurp(html);
  // Self-contained: no script, no external reference (the SVG namespace URI is not a fetch).
  EXPECT_THAT(source, Not(HasSubstr("<script")));
  EXPECT_THAT(std::regex_replace(source, std::regex("xmlns=\"http://www.w3.org/2000/svg\""), ""),
              Not(HasSubstr("http")));
  // Chromium with every network path dead: any request would fail and log a console error.
  const std::vector<std::string> common = {
      "--headless", "--no-sandbox", "--disable-gpu", "--enable-logging=stderr", "--v=0",
      "--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND",
      "--user-data-dir=" + Dir("chromium-profile")};
  auto args = common;
  args.insert(args.end(), {"--dump-dom", "file://" + html.string()});
  const auto dom = RunBinary("/usr/bin/chromium", args, std::chrono::seconds(120));
  ASSERT_EQ(dom.exit_code, 0) << dom.err;
  EXPECT_THAT(dom.err, Not(HasSubstr("CONSOLE"))) << dom.err;
  EXPECT_THAT(dom.err, Not(HasSubstr("Failed to load resource"))) << dom.err;
  EXPECT_THAT(dom.err, Not(HasSubstr("net::ERR"))) << dom.err;
  // Every figure in the rendered DOM, with data.
  for (const char* id : {"fig-energy", "fig-modes-same", "fig-mode-1", "fig-mode-2", "fig-forces"}) {
    const std::string e = Element(dom.out, id);
    ASSERT_FALSE(e.empty()) << id;
    EXPECT_GT(Attr(e, "data-points"), 100) << id;
  }
  for (const char* id : {"fig-latency", "fig-age"}) {
    const std::string e = Element(dom.out, id);
    ASSERT_FALSE(e.empty()) << id;
    EXPECT_THAT(e, HasSubstr("class=\"bar\"")) << id;
    EXPECT_TRUE(std::regex_search(e, std::regex("data-count=\"[1-9]"))) << id << " has no counts";
  }
  const std::string loss = Element(dom.out, "fig-loss");
  EXPECT_THAT(loss, HasSubstr("data-category=\"sa-2→sa-9 measurement\""));
  EXPECT_TRUE(std::regex_search(loss, std::regex("data-series=\"injected drops\" data-value=\"[1-9]")));
  const std::string timeline = Element(dom.out, "fig-timeline");
  EXPECT_THAT(timeline, HasSubstr("data-lane=\"epochs\""));
  EXPECT_THAT(timeline, HasSubstr("data-lane=\"network\""));  // the partition window
  EXPECT_THAT(dom.out, HasSubstr("id=\"damping\""));
  EXPECT_THAT(dom.out, HasSubstr("id=\"nodes\""));
  // A screenshot of the whole page: a real PNG of some size.
  args = common;
  args.insert(args.end(), {"--window-size=1200,6000", "--screenshot=" + Dir("shot.png"),
                           "file://" + html.string()});
  const auto shot = RunBinary("/usr/bin/chromium", args, std::chrono::seconds(120));
  ASSERT_EQ(shot.exit_code, 0) << shot.err;
  const std::string png = Slurp(dir_ / "shot.png");
  ASSERT_GT(png.size(), 50'000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  // As a reader sees it: no text leaves its figure or overlaps another; every series of
  // report.json drawn (issue 18). The screenshot stays in the artefact directory.
  const json layout = dofc::testing::CheckLayout(html, dofc::testing::ArtefactDir() / "report.png",
                                                 dir_ / "layout");
  ASSERT_TRUE(layout.is_object());
  EXPECT_TRUE(layout["problems"].empty()) << layout["problems"].dump(1);
  const json report = Read(dir_ / "run" / "report.json");
  const auto same = dofc::testing::DrawnSeries(dofc::testing::Figure(layout, "fig-modes-same"));
  EXPECT_EQ(same.size(), 10u);  // every simulated mode of the 10-mass beam
  for (const auto& m : report["modes"]) {
    EXPECT_TRUE(dofc::testing::Figure(layout, "fig-mode-" + m["mode"].dump()).is_object()) << m;
  }
  const auto forces = dofc::testing::DrawnSeries(dofc::testing::Figure(layout, "fig-forces"));
  for (const auto& s : report["stations"]) {
    EXPECT_NE(std::find(forces.begin(), forces.end(), "u at " + s.dump()), forces.end()) << s;
  }
  const json plant = Read(dir_ / "run" / "plant.json");
  const json latency = dofc::testing::Figure(layout, "fig-latency");
  if (plant["latency_histogram_us"].value("beyond_last_edge", 0) > 0) {
    EXPECT_EQ(latency["overflow_labels"].size(), 1u) << "the overflow bin carries a label";
  }
}

TEST_F(ReportTest, PlottedEnergyCurveIsTheReportsEnergy) {
  const json report = RunQuiet();
  ASSERT_FALSE(report.is_null());
  const std::string fig = Element(Slurp(dir_ / "run" / "report.html"), "fig-energy");
  ASSERT_FALSE(fig.empty());
  const double e0 = report["energy"]["initial"], e1 = report["energy"]["final"];
  EXPECT_DOUBLE_EQ(Attr(fig, "data-y-first"), e0);
  EXPECT_DOUBLE_EQ(Attr(fig, "data-y-last"), e1);
  // Pixels back to data through the axes' mapping: the first and last points of the drawn
  // curve are the report's energies to drawing precision (0.01 px on a 210 px log axis).
  const double top = Attr(fig, "data-top"), h = Attr(fig, "data-h");
  const double y0 = Attr(fig, "data-y0"), y1 = Attr(fig, "data-y1");
  EXPECT_EQ(Attr(fig, "data-log-y"), 1);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(fig, m, std::regex("class=\"series\"[^>]* points=\"([^\"]+)\"")));
  std::vector<double> ys;
  std::istringstream points(m[1].str());
  for (std::string xy; points >> xy;) ys.push_back(std::stod(xy.substr(xy.find(',') + 1)));
  ASSERT_GT(ys.size(), 100u);
  auto energy_at = [&](double py) { return std::pow(10.0, y0 + (top + h - py) / h * (y1 - y0)); };
  EXPECT_NEAR(energy_at(ys.front()), e0, 1e-3 * e0);
  EXPECT_NEAR(energy_at(ys.back()), e1, 1e-3 * e1);
  // The whole trajectory was 801 steps; the curve keeps every one below the decimation limit.
  EXPECT_EQ(Attr(fig, "data-samples"), 801);
}

TEST_F(ReportTest, StatusLineRedrawsOnATerminalAndPrintsPlainLinesInALog) {
  const fs::path scenario = dir_ / "s.pbtxt";
  std::ofstream(scenario) << kScenario;
  // A pseudo-terminal through script(1): one line redrawn in place (\r ... ESC[K).
  const std::string cmd = std::string(DOFC_BINARY) + " testbed run " + scenario.string() +
                          " --out " + Dir("tty") + " --duration 4";
  const auto tty = RunBinary("/usr/bin/script", {"-qfec", cmd, "/dev/null"},
                             std::chrono::seconds(240));
  ASSERT_EQ(tty.exit_code, 0) << tty;
  EXPECT_THAT(tty.out, HasSubstr("\r[ex21"));
  EXPECT_THAT(tty.out, HasSubstr("\x1b[K"));
  EXPECT_THAT(tty.out, HasSubstr("] t 4.00/4.00s 100%"));
  // Not a terminal: plain lines, one per 10 % at most, no carriage returns.
  const auto plain = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("plain"),
                              "--duration", "4"},
                             std::chrono::seconds(240));
  ASSERT_EQ(plain.exit_code, 0) << plain;
  EXPECT_THAT(plain.err, Not(HasSubstr("\r")));
  EXPECT_THAT(plain.err, Not(HasSubstr("\x1b[")));
  int lines = 0;
  std::istringstream in(plain.err);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("[ex21", 0) == 0 && line.find("] t ") != std::string::npos) {
      ++lines;
      EXPECT_LE(line.size(), 80u) << line;  // an 80-column terminal does not wrap it
      EXPECT_THAT(line, HasSubstr(" lat "));
      EXPECT_THAT(line, HasSubstr(" late "));
      EXPECT_THAT(line, HasSubstr(" ep 1 "));
    }
  }
  EXPECT_GE(lines, 2);
  EXPECT_LE(lines, 12);
  // --quiet: none.
  const auto quiet = RunDofc({"testbed", "run", scenario.string(), "--out", Dir("quiet"),
                              "--duration", "2", "--quiet"},
                             std::chrono::seconds(240));
  ASSERT_EQ(quiet.exit_code, 0) << quiet;
  EXPECT_THAT(quiet.err, Not(HasSubstr("] t ")));
}

TEST_F(ReportTest, PlotDrawsTheSameFiguresFromTheRunsRecording) {
  const json report = RunQuiet();
  ASSERT_FALSE(report.is_null());
  const auto plot = RunDofc({"plot", (dir_ / "run" / "recording.mcap").string(), "--out",
                             Dir("plots")});
  ASSERT_EQ(plot.exit_code, 0) << plot;
  EXPECT_THAT(plot.out, HasSubstr("801 plant states, 1600 commands, 1 epochs"));
  const std::string html = Slurp(dir_ / "plots" / "plot.html");
  const std::string energy = Element(html, "fig-energy");
  EXPECT_DOUBLE_EQ(Attr(energy, "data-y-first"), report["energy"]["initial"].get<double>());
  EXPECT_DOUBLE_EQ(Attr(energy, "data-y-last"), report["energy"]["final"].get<double>());
  EXPECT_EQ(Attr(energy, "data-samples"), 801);
  for (const char* id : {"fig-modes-same", "fig-mode-1", "fig-forces"}) {
    EXPECT_GT(Attr(Element(html, id), "data-points"), 100) << id;
  }
  EXPECT_TRUE(std::regex_search(Element(html, "fig-latency"), std::regex("data-count=\"[1-9]")));
  EXPECT_TRUE(std::regex_search(Element(html, "fig-age"), std::regex("data-count=\"[1-9]")));
  EXPECT_THAT(Element(html, "fig-timeline"), HasSubstr("epoch 1"));
  // The plot's run table: latency from the recording (p50 / p99 / max), never "0" for none;
  // and no internal temp-file path on the terminal.
  EXPECT_THAT(plot.err, Not(HasSubstr("/tmp/dofc-plot-")));
  EXPECT_THAT(plot.out, Not(HasSubstr("/tmp/dofc-plot-")));
  EXPECT_THAT(html, Not(HasSubstr("<td>0 / 0 / 0</td>")));
  const json layout = dofc::testing::CheckLayout(
      dir_ / "plots" / "plot.html", dofc::testing::ArtefactDir() / "plot.png", dir_ / "layout");
  ASSERT_TRUE(layout.is_object());
  EXPECT_TRUE(layout["problems"].empty()) << layout["problems"].dump(1);
  EXPECT_EQ(dofc::testing::DrawnSeries(dofc::testing::Figure(layout, "fig-modes-same")).size(),
            10u);
  // Not a recording: a clear error, nothing written.
  std::ofstream(dir_ / "not.mcap") << "hello";
  const auto bad = RunDofc({"plot", (dir_ / "not.mcap").string(), "--out", Dir("bad")});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_THAT(bad.err, HasSubstr("not.mcap"));
  EXPECT_FALSE(fs::exists(dir_ / "bad" / "plot.html"));
}

}  // namespace
