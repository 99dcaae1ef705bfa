// The SVG figures: decimation keeps the envelope, ticks are round, text is escaped, and every
// figure carries the data attributes the report tests read.
#include "report/svg_plot.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <regex>

namespace dofc::report {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(SvgPlot, DecimationKeepsEndsPeaksAndOrder) {
  std::vector<double> y(100000);
  for (size_t i = 0; i < y.size(); ++i) y[i] = std::sin(0.001 * static_cast<double>(i));
  y[54321] = 7.0;  // a spike
  y[12345] = -9.0;
  const auto keep = Decimate(y, 1000);
  EXPECT_LE(keep.size(), 1002u);
  EXPECT_EQ(keep.front(), 0u);
  EXPECT_EQ(keep.back(), y.size() - 1);
  EXPECT_TRUE(std::is_sorted(keep.begin(), keep.end()));
  EXPECT_NE(std::find(keep.begin(), keep.end(), 54321u), keep.end());
  EXPECT_NE(std::find(keep.begin(), keep.end(), 12345u), keep.end());
  EXPECT_EQ(Decimate({1, 2, 3}, 1000).size(), 3u);
}

TEST(SvgPlot, NiceTicksAreRoundAndCoverTheRange) {
  EXPECT_EQ(NiceTicks(0, 10, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  const auto t = NiceTicks(-0.37, 0.92, 6);
  EXPECT_DOUBLE_EQ(t.front(), -0.2);
  EXPECT_DOUBLE_EQ(t.back(), 0.8);
  EXPECT_EQ(NiceTicks(3, 3).size(), 1u);
}

TEST(SvgPlot, LinePlotCarriesIdsDataAndEscapedText) {
  Series a = Line("E<1>", {0, 1, 2, 3}, {4, 3, 2, 1});
  Series b = Line("neg", {0, 1, 2}, {-1, 0, 1});
  PlotOptions o = Plot("fig-x", "A & B", "t [s]", "y", 200, /*log_y=*/true);
  const std::string svg = LinePlot(o, {a, b});
  EXPECT_THAT(svg, HasSubstr("id=\"fig-x\""));
  EXPECT_THAT(svg, HasSubstr("A &amp; B"));
  EXPECT_THAT(svg, HasSubstr("data-name=\"E&lt;1&gt;\" data-points=\"4\""));
  EXPECT_THAT(svg, HasSubstr("data-y-first=\"4\""));
  EXPECT_THAT(svg, HasSubstr("data-y-last=\"1\""));
  // Log axis: the non-positive values of `neg` are left out.
  EXPECT_THAT(svg, HasSubstr("data-name=\"neg\" data-points=\"1\""));
  EXPECT_THAT(svg, HasSubstr("class=\"legend\""));
  EXPECT_THAT(svg, HasSubstr("data-log-y=\"1\""));
}

TEST(SvgPlot, HistogramBarsAndBarChartValues) {
  const std::string h = Histogram(Plot("fig-h", "h", "x", "n"), {0, 1, 2, 3}, {5, 0, 2});
  EXPECT_EQ(Count(h, "class=\"bar\""), 3);
  EXPECT_THAT(h, HasSubstr("data-count=\"5\""));
  const std::string b = BarChart(Plot("fig-b", "b", "", "n"), {"l1", "l2"},
                                 {Line("s1", {}, {1, 2}), Line("s2", {}, {3, 4})});
  EXPECT_EQ(Count(b, "class=\"bar\""), 4);
  EXPECT_THAT(b, HasSubstr("data-category=\"l2\" data-series=\"s2\" data-value=\"4\""));
  const std::string t = Timeline(Plot("fig-t", "t", "step", ""), 0, 100,
                                 {{10, "faults", "crash sa-2"}, {50, "epochs", "epoch 2"}});
  EXPECT_EQ(Count(t, "class=\"event\""), 2);
  EXPECT_THAT(t, HasSubstr("data-lane=\"faults\""));
  EXPECT_THAT(t, Not(HasSubstr("nan")));
}

}  // namespace
}  // namespace dofc::report
