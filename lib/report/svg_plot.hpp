#pragma once

#include <string>
#include <utility>
#include <vector>

namespace dofc::report {

/// One data series of a line plot.
struct Series {
  std::string name;        ///< Legend text.
  std::vector<double> x;   ///< Same length as y.
  std::vector<double> y;
  std::string color;       ///< CSS colour; empty: the palette's next.
  bool markers = false;    ///< Circles at the points (no line when `line` is false).
  bool line = true;        ///< Polyline through the points.
};

/// A line series (no markers) of colour `color` (empty: the palette's).
inline Series Line(std::string name, std::vector<double> x, std::vector<double> y,
                   std::string color = "") {
  Series s;
  s.name = std::move(name);
  s.x = std::move(x);
  s.y = std::move(y);
  s.color = std::move(color);
  return s;
}

/// A vertical line across the plot area at x, labelled (e.g. the predicted delay margin).
struct VerticalMarker {
  double x = 0.0;
  std::string label;
  std::string color = "#555";
};

/// Looks of one figure. Every figure of a report uses the same fonts, palette and margins; the
/// left margin grows with the widest tick label and the top one with the legend's rows, so no
/// text leaves the figure or overlaps another.
struct PlotOptions {
  std::string id;          ///< Element id of the <svg> (tests find figures by it).
  std::string title;
  std::string x_label;     ///< With unit, e.g. "time [s]".
  std::string y_label;
  bool log_y = false;      ///< Decades on the y axis; non-positive values are left out.
  double width = 760;      ///< [px]
  double height = 300;     ///< [px]
  /// Longer series are decimated to this many points by keeping each bucket's minimum and
  /// maximum (in order), so envelopes and peaks survive. Default 1600.
  size_t max_points = 1600;
  std::vector<VerticalMarker> markers;  ///< LinePlot only.
  /// A line under the title (what is shown, e.g. "modes 1-10 of 30"); empty: none.
  std::string caption;
};

/// Options with id, title and axis labels, the rest default.
inline PlotOptions Plot(std::string id, std::string title, std::string x_label,
                        std::string y_label, double height = 300, bool log_y = false) {
  PlotOptions o;
  o.id = std::move(id);
  o.title = std::move(title);
  o.x_label = std::move(x_label);
  o.y_label = std::move(y_label);
  o.height = height;
  o.log_y = log_y;
  return o;
}

/// A line/marker plot as one self-contained <svg> element: axes with "nice" ticks, labels,
/// legend, and per series a <polyline class="series" data-name=… data-points=…> whose first and
/// last points also carry their data values (data-x-first, data-y-first, data-x-last,
/// data-y-last) so a reader can check the plot against the numbers.
std::string LinePlot(const PlotOptions& options, const std::vector<Series>& series);

/// A histogram: `counts[i]` over [edges[i], edges[i+1]) (edges.size() == counts.size() + 1),
/// bars as <rect class="bar" data-count=…>. `overflow` > 0: the last bin also holds that many
/// values beyond the last edge; the bar is marked (data-overflow) and labelled with a
/// <text class="overflow-label"> naming the count and `overflow_note` (e.g. the maximum).
std::string Histogram(const PlotOptions& options, const std::vector<double>& edges,
                      const std::vector<double>& counts, const std::string& color = "",
                      double overflow = 0.0, const std::string& overflow_note = "");

/// Grouped bars: one group per category, one bar per series (series[j].y[i] is the value of
/// series j in category i; x is ignored), legend; <rect class="bar" data-value=…>.
std::string BarChart(const PlotOptions& options, const std::vector<std::string>& categories,
                     const std::vector<Series>& series);

/// Events on a horizontal axis (e.g. steps): a marker and a label per event, in lanes.
struct TimelineEvent {
  double at = 0.0;
  std::string lane;   ///< Row ("faults", "epochs", "watchdog" ...).
  std::string label;
};
std::string Timeline(const PlotOptions& options, double begin, double end,
                     const std::vector<TimelineEvent>& events);

/// The palette's colour number i (figures that pair series by colour, e.g. predicted/measured).
std::string LinePlotColor(size_t i);

/// Escapes &, <, >, " for HTML/SVG text and attributes.
std::string Escape(const std::string& text);

/// The width [px] a text of `chars` characters takes at `font_px` in DejaVu Sans, rounded up
/// (the layout's estimate: 0.64 em a character, the width of DejaVu's digits and capitals).
double TextWidth(size_t chars, double font_px = 12.0);
/// Characters of a UTF-8 string (what TextWidth counts).
size_t Utf8Length(const std::string& text);

/// Tick positions for [lo, hi]: about `target` round numbers (1, 2, 5 x 10^k).
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

/// Keeps at most `max_points` of (x, y), bucket minima and maxima in order; returns indices.
std::vector<size_t> Decimate(const std::vector<double>& y, size_t max_points);

}  // namespace dofc::report
