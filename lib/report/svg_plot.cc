#include "report/svg_plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace dofc::report {
namespace {

constexpr const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                    "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"};
constexpr double kLeft = 70, kRight = 20, kTop = 44, kBottom = 46;

std::string Color(const std::string& c, size_t i) {
  return c.empty() ? kPalette[i % (sizeof kPalette / sizeof kPalette[0])] : c;
}

std::string Num(double v) {
  if (v == 0) return "0";
  const double a = std::abs(v);
  if (a >= 1e5 || a < 1e-3) return fmt::format("{:.3g}", v);
  return fmt::format("{:.6g}", v);
}

// The frame: background, title, axis labels; returns the opening tags.
std::string Open(const PlotOptions& o) {
  return fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"{}\" class=\"figure\" width=\"{}\" "
      "height=\"{}\" viewBox=\"0 0 {} {}\" font-family=\"DejaVu Sans, sans-serif\" "
      "font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      "<text x=\"{}\" y=\"20\" font-size=\"14\" font-weight=\"bold\">{}</text>\n"
      "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n"
      "<text transform=\"translate(16,{}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n",
      Escape(o.id), o.width, o.height, o.width, o.height, kLeft, Escape(o.title),
      kLeft + (o.width - kLeft - kRight) / 2, o.height - 8, Escape(o.x_label),
      kTop + (o.height - kTop - kBottom) / 2, Escape(o.y_label));
}

struct Axes {
  double x0, x1, y0, y1;  // data range
  bool log_y;
  double w, h;            // plot area
  double X(double x) const { return kLeft + (x1 > x0 ? (x - x0) / (x1 - x0) : 0.5) * w; }
  double Y(double y) const {
    const double v = log_y ? std::log10(y) : y;
    return kTop + h - (y1 > y0 ? (v - y0) / (y1 - y0) : 0.5) * h;
  }
};

std::string Grid(const Axes& a, const std::vector<double>& xt, const std::vector<double>& yt) {
  std::string s = "<g class=\"axes\" stroke=\"#ccc\" stroke-width=\"1\">\n";
  for (double x : xt) {
    s += fmt::format("<line x1=\"{0:.1f}\" x2=\"{0:.1f}\" y1=\"{1:.1f}\" y2=\"{2:.1f}\"/>\n",
                     a.X(x), kTop, kTop + a.h);
  }
  for (double y : yt) {
    const double py = a.Y(a.log_y ? std::pow(10.0, y) : y);
    s += fmt::format("<line x1=\"{:.1f}\" x2=\"{:.1f}\" y1=\"{:.1f}\" y2=\"{:.1f}\"/>\n", kLeft,
                     kLeft + a.w, py, py);
  }
  s += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"none\" "
                   "stroke=\"#333\"/>\n</g>\n<g class=\"ticks\" fill=\"#333\">\n",
                   kLeft, kTop, a.w, a.h);
  for (double x : xt) {
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>\n", a.X(x),
                     kTop + a.h + 16, Num(x));
  }
  for (double y : yt) {
    const double v = a.log_y ? std::pow(10.0, y) : y;
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"end\">{}</text>\n", kLeft - 6,
                     a.Y(v) + 4, a.log_y ? fmt::format("1e{}", static_cast<int>(y)) : Num(v));
  }
  return s + "</g>\n";
}

std::string Legend(const PlotOptions& o, const std::vector<std::string>& names,
                   const std::vector<std::string>& colors) {
  std::string s = "<g class=\"legend\">\n";
  double x = o.width - kRight - 10;
  for (size_t i = names.size(); i-- > 0;) {
    const double w = 18 + 7.0 * static_cast<double>(names[i].size());
    x -= w;
    s += fmt::format("<rect x=\"{:.1f}\" y=\"26\" width=\"12\" height=\"12\" fill=\"{}\"/>"
                     "<text x=\"{:.1f}\" y=\"36\">{}</text>\n",
                     x, colors[i], x + 15, Escape(names[i]));
  }
  return s + "</g>\n";
}

}  // namespace

std::string LinePlotColor(size_t i) { return Color("", i); }

std::string Escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  // The 1-2-5 step nearest to the raw one (in ratio).
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (std::abs(std::log(m * mag / raw)) < std::abs(std::log(step / raw))) step = m * mag;
  }
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step) {
    t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  }
  return t;
}

std::vector<size_t> Decimate(const std::vector<double>& y, size_t max_points) {
  std::vector<size_t> keep;
  if (y.size() <= max_points || max_points < 4) {
    for (size_t i = 0; i < y.size(); ++i) keep.push_back(i);
    return keep;
  }
  const size_t buckets = max_points / 2;
  keep.push_back(0);
  for (size_t b = 0; b < buckets; ++b) {
    const size_t a = 1 + b * (y.size() - 2) / buckets;
    const size_t e = 1 + (b + 1) * (y.size() - 2) / buckets;
    if (a >= e) continue;
    size_t lo = a, hi = a;
    for (size_t i = a; i < e; ++i) {
      if (y[i] < y[lo]) lo = i;
      if (y[i] > y[hi]) hi = i;
    }
    keep.push_back(std::min(lo, hi));
    if (lo != hi) keep.push_back(std::max(lo, hi));
  }
  keep.push_back(y.size() - 1);
  return keep;
}

std::string LinePlot(const PlotOptions& o, const std::vector<Series>& series) {
  Axes a{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
         std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
         o.log_y, o.width - kLeft - kRight, o.height - kTop - kBottom};
  for (const Series& s : series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (o.log_y && !(s.y[i] > 0))) continue;
      const double v = o.log_y ? std::log10(s.y[i]) : s.y[i];
      a.x0 = std::min(a.x0, s.x[i]);
      a.x1 = std::max(a.x1, s.x[i]);
      a.y0 = std::min(a.y0, v);
      a.y1 = std::max(a.y1, v);
    }
  }
  if (!std::isfinite(a.x0)) {
    a.x0 = 0;
    a.x1 = 1;
    a.y0 = 0;
    a.y1 = 1;
  }
  if (o.log_y) {
    a.y0 = std::floor(a.y0);
    a.y1 = std::max(std::ceil(a.y1), a.y0 + 1);
  } else {
    const double pad = 0.05 * std::max(a.y1 - a.y0, 1e-300);
    a.y0 -= pad;
    a.y1 += pad;
  }
  std::vector<double> yt;
  if (o.log_y) {
    const int step = std::max(1, static_cast<int>(std::ceil((a.y1 - a.y0) / 8)));
    for (double d = a.y0; d <= a.y1 + 1e-9; d += step) yt.push_back(d);
  } else {
    yt = NiceTicks(a.y0, a.y1, 5);
  }
  std::string svg = Open(o);
  // The axes' mapping, so a reader can turn pixels back into data: x = x0 + (px - left) / w *
  // (x1 - x0); y (log10 of it on a log axis) = y0 + (top + h - py) / h * (y1 - y0).
  svg += fmt::format("<desc class=\"axes-map\" data-left=\"{}\" data-top=\"{}\" data-w=\"{}\" "
                     "data-h=\"{}\" data-x0=\"{}\" data-x1=\"{}\" data-y0=\"{}\" data-y1=\"{}\" "
                     "data-log-y=\"{}\">axes</desc>\n",
                     kLeft, kTop, a.w, a.h, a.x0, a.x1, a.y0, a.y1, o.log_y ? 1 : 0);
  svg += Grid(a, NiceTicks(a.x0, a.x1, 8), yt);
  std::vector<std::string> names, colors;
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const std::string color = Color(s.color, k);
    names.push_back(s.name);
    colors.push_back(color);
    std::vector<double> y;
    std::vector<size_t> valid;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (std::isfinite(s.y[i]) && std::isfinite(s.x[i]) && (!o.log_y || s.y[i] > 0)) {
        valid.push_back(i);
        y.push_back(s.y[i]);
      }
    }
    const std::vector<size_t> keep = Decimate(y, o.max_points);
    std::string points;
    for (size_t j : keep) {
      const size_t i = valid[j];
      points += fmt::format("{:.2f},{:.2f} ", a.X(s.x[i]), a.Y(s.y[i]));
    }
    const std::string first = valid.empty()
                                  ? std::string()
                                  : fmt::format(" data-x-first=\"{}\" data-y-first=\"{}\" "
                                                "data-x-last=\"{}\" data-y-last=\"{}\"",
                                                s.x[valid.front()], s.y[valid.front()],
                                                s.x[valid.back()], s.y[valid.back()]);
    svg += fmt::format(
        "<polyline class=\"series\" data-name=\"{}\" data-points=\"{}\" data-samples=\"{}\"{} "
        "fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" points=\"{}\"/>\n",
        Escape(s.name), keep.size(), valid.size(), first, color, s.line ? 1.5 : 0, points);
    if (s.markers) {
      for (size_t j : keep) {
        const size_t i = valid[j];
        svg += fmt::format("<circle class=\"marker\" cx=\"{:.2f}\" cy=\"{:.2f}\" r=\"3.5\" "
                           "fill=\"{}\"/>\n",
                           a.X(s.x[i]), a.Y(s.y[i]), color);
      }
    }
  }
  if (series.size() > 1) svg += Legend(o, names, colors);
  return svg + "</svg>\n";
}

std::string Histogram(const PlotOptions& o, const std::vector<double>& edges,
                      const std::vector<double>& counts, const std::string& color) {
  Axes a{edges.empty() ? 0 : edges.front(), edges.empty() ? 1 : edges.back(), 0, 1, false,
         o.width - kLeft - kRight, o.height - kTop - kBottom};
  double top = 0;
  for (double c : counts) top = std::max(top, c);
  a.y1 = top > 0 ? top * 1.08 : 1;
  std::string svg = Open(o) + Grid(a, NiceTicks(a.x0, a.x1, 8), NiceTicks(0, a.y1, 5));
  for (size_t i = 0; i < counts.size() && i + 1 < edges.size(); ++i) {
    const double x0 = a.X(edges[i]), x1 = a.X(edges[i + 1]);
    const double y = a.Y(counts[i]);
    svg += fmt::format("<rect class=\"bar\" data-count=\"{}\" data-from=\"{}\" data-to=\"{}\" "
                       "x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" "
                       "fill=\"{}\"/>\n",
                       counts[i], edges[i], edges[i + 1], x0 + 0.5, y,
                       std::max(0.5, x1 - x0 - 1), kTop + a.h - y, Color(color, 0));
  }
  return svg + "</svg>\n";
}

std::string BarChart(const PlotOptions& o, const std::vector<std::string>& categories,
                     const std::vector<Series>& series) {
  Axes a{0, static_cast<double>(std::max<size_t>(categories.size(), 1)), 0, 1, false,
         o.width - kLeft - kRight, o.height - kTop - kBottom - 30};
  double top = 0;
  for (const Series& s : series) {
    for (double v : s.y) top = std::max(top, v);
  }
  a.y1 = top > 0 ? top * 1.1 : 1;
  std::string svg = Open(o) + Grid(a, {}, NiceTicks(0, a.y1, 5));
  const double group = a.w / std::max<double>(1, static_cast<double>(categories.size()));
  const double bar = 0.8 * group / std::max<double>(1, static_cast<double>(series.size()));
  std::vector<std::string> names, colors;
  for (size_t j = 0; j < series.size(); ++j) {
    names.push_back(series[j].name);
    colors.push_back(Color(series[j].color, j));
  }
  for (size_t i = 0; i < categories.size(); ++i) {
    const double gx = kLeft + static_cast<double>(i) * group;
    for (size_t j = 0; j < series.size(); ++j) {
      const double v = i < series[j].y.size() ? series[j].y[i] : 0.0;
      const double y = a.Y(v);
      svg += fmt::format("<rect class=\"bar\" data-category=\"{}\" data-series=\"{}\" "
                         "data-value=\"{}\" x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" "
                         "height=\"{:.2f}\" fill=\"{}\"/>\n",
                         Escape(categories[i]), Escape(series[j].name), v,
                         gx + 0.1 * group + static_cast<double>(j) * bar, y, bar,
                         kTop + a.h - y, colors[j]);
    }
    svg += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" text-anchor=\"end\" "
                       "transform=\"rotate(-30 {:.1f} {:.1f})\">{}</text>\n",
                       gx + group / 2, kTop + a.h + 14, gx + group / 2, kTop + a.h + 14,
                       Escape(categories[i]));
  }
  if (!series.empty()) svg += Legend(o, names, colors);
  return svg + "</svg>\n";
}

std::string Timeline(const PlotOptions& o, double begin, double end,
                     const std::vector<TimelineEvent>& events) {
  std::vector<std::string> lanes;
  for (const auto& e : events) {
    if (std::find(lanes.begin(), lanes.end(), e.lane) == lanes.end()) lanes.push_back(e.lane);
  }
  Axes a{begin, end > begin ? end : begin + 1, 0, 1, false, o.width - kLeft - kRight,
         o.height - kTop - kBottom};
  std::string svg = Open(o) + Grid(a, NiceTicks(a.x0, a.x1, 8), {});
  const double lane_h = a.h / std::max<double>(1, static_cast<double>(lanes.size()));
  for (size_t l = 0; l < lanes.size(); ++l) {
    svg += fmt::format("<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\" font-size=\"11\">{}"
                       "</text>\n",
                       kLeft - 6, kTop + (static_cast<double>(l) + 0.5) * lane_h + 4,
                       Escape(lanes[l]));
  }
  for (size_t k = 0; k < events.size(); ++k) {
    const auto& e = events[k];
    const auto l = static_cast<double>(
        std::find(lanes.begin(), lanes.end(), e.lane) - lanes.begin());
    const double x = a.X(e.at), y = kTop + (l + 0.5) * lane_h;
    svg += fmt::format("<g class=\"event\" data-at=\"{}\" data-lane=\"{}\"><line x1=\"{:.1f}\" "
                       "x2=\"{:.1f}\" y1=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\"/>"
                       "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"4\" fill=\"{}\"/>"
                       "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\">{}</text></g>\n",
                       e.at, Escape(e.lane), x, x, y - lane_h * 0.4, y + lane_h * 0.4,
                       Color("", static_cast<size_t>(l)), x, y, Color("", static_cast<size_t>(l)),
                       x + 5, y - 6 - 10.0 * static_cast<double>(k % 2), Escape(e.label));
  }
  return svg + "</svg>\n";
}

}  // namespace dofc::report
