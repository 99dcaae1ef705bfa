#include "report/svg_plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace dofc::report {
namespace {

constexpr const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                                    "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"};
constexpr double kMinLeft = 70, kMinRight = 20, kMinTop = 44, kBottom = 46;
constexpr double kLegendRow = 16;

std::string Color(const std::string& c, size_t i) {
  return c.empty() ? kPalette[i % (sizeof kPalette / sizeof kPalette[0])] : c;
}

std::string Num(double v) {
  if (v == 0) return "0";
  const double a = std::abs(v);
  if (a >= 1e5 || a < 1e-3) return fmt::format("{:.3g}", v);
  return fmt::format("{:.6g}", v);
}

// Where the plot area sits in the figure: margins that fit the title, caption and legend rows
// above, the widest y tick label at the left and the last x tick label at the right.
struct Frame {
  double width = 760, height = 300;
  double left = kMinLeft, right = kMinRight, top = kMinTop, bottom = kBottom;
  double w() const { return width - left - right; }
  double h() const { return height - top - bottom; }
};

// A legend laid out left to right from the plot's left edge, wrapping into rows; `top` is where
// its first row starts.
struct LegendLayout {
  std::vector<std::pair<double, double>> at;  // x, row top per entry
  double bottom = 0;
};
LegendLayout LayoutLegend(const std::vector<std::string>& names, double x0, double x_max,
                          double top) {
  LegendLayout l;
  double x = x0, y = top;
  for (const auto& name : names) {
    const double w = 15 + TextWidth(Utf8Length(name)) + 14;
    if (x > x0 && x + w > x_max) {
      x = x0;
      y += kLegendRow;
    }
    l.at.push_back({x, y});
    x += w;
  }
  l.bottom = names.empty() ? top : y + kLegendRow;
  return l;
}

std::string LegendSvg(const LegendLayout& l, const std::vector<std::string>& names,
                      const std::vector<std::string>& colors,
                      const std::vector<std::string>& styles) {
  std::string s = "<g class=\"legend\">\n";
  for (size_t i = 0; i < names.size(); ++i) {
    const auto [x, y] = l.at[i];
    const std::string& style = i < styles.size() ? styles[i] : std::string("box");
    if (style == "line") {
      s += fmt::format(
          "<line x1=\"{:.1f}\" x2=\"{:.1f}\" y1=\"{:.1f}\" y2=\"{:.1f}\" "
          "stroke=\"{}\" stroke-width=\"2\"/>",
          x, x + 12, y + 6, y + 6, colors[i]);
    } else if (style == "marker") {
      s += fmt::format(
          "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3.5\" fill=\"white\" "
          "stroke=\"{}\" stroke-width=\"1.5\"/>",
          x + 6, y + 6, colors[i]);
    } else {
      s += fmt::format(
          "<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"12\" height=\"12\" "
          "fill=\"{}\"/>",
          x, y, colors[i]);
    }
    s += fmt::format("<text class=\"legend-entry\" x=\"{:.1f}\" y=\"{:.1f}\">{}</text>\n", x + 15,
                     y + 10, Escape(names[i]));
  }
  return s + "</g>\n";
}

// The frame: background, title (shrunk to fit), caption, axis labels; the opening tags.
std::string Open(const PlotOptions& o, const Frame& f) {
  const size_t title_chars = std::max<size_t>(Utf8Length(o.title), 1);
  double title_px = 14;
  while (title_px > 9 && TextWidth(title_chars, title_px) > f.width - 20) title_px -= 1;
  std::string s = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"{}\" class=\"figure\" width=\"{}\" "
      "height=\"{}\" viewBox=\"0 0 {} {}\" font-family=\"DejaVu Sans, sans-serif\" "
      "font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      "<text class=\"title\" x=\"10\" y=\"20\" font-size=\"{}\" font-weight=\"bold\">{}</text>\n",
      Escape(o.id), f.width, f.height, f.width, f.height, title_px, Escape(o.title));
  if (!o.caption.empty()) {
    s += fmt::format(
        "<text class=\"caption\" x=\"10\" y=\"36\" font-size=\"11\" "
        "fill=\"#444\">{}</text>\n",
        Escape(o.caption));
  }
  if (!o.x_label.empty()) {
    s += fmt::format(
        "<text class=\"axis-label\" x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
        f.left + f.w() / 2, f.height - 8, Escape(o.x_label));
  }
  if (!o.y_label.empty()) {
    // Rotated along the plot area's height; smaller when it would be longer than that.
    double px = 12;
    while (px > 8 && TextWidth(Utf8Length(o.y_label), px) > f.h() + f.top - 24) px -= 1;
    s += fmt::format(
        "<text class=\"axis-label\" transform=\"translate(16,{}) rotate(-90)\" "
        "text-anchor=\"middle\" font-size=\"{}\">{}</text>\n",
        f.top + f.h() / 2, px, Escape(o.y_label));
  }
  return s;
}

// Where the legend starts: under the title (and caption).
double LegendTop(const PlotOptions& o) { return o.caption.empty() ? 28 : 42; }

struct Axes {
  double x0, x1, y0, y1;  // data range
  bool log_y;
  double w, h;            // plot area
  double left = kMinLeft, top = kMinTop;
  double X(double x) const { return left + (x1 > x0 ? (x - x0) / (x1 - x0) : 0.5) * w; }
  double Y(double y) const {
    const double v = log_y ? std::log10(y) : y;
    return top + h - (y1 > y0 ? (v - y0) / (y1 - y0) : 0.5) * h;
  }
};

// A tick: its position (log10 of the value on a log axis) and its label.
struct Tick {
  double at;
  std::string label;
};

std::vector<Tick> LinearTicks(double lo, double hi, int target) {
  std::vector<Tick> t;
  for (double v : NiceTicks(lo, hi, target)) t.push_back({v, Num(v)});
  return t;
}

// Decades, with 2 and 5 between them when the axis spans at most two decades.
std::vector<Tick> LogTicks(double lo, double hi) {
  std::vector<Tick> t;
  const int step = std::max(1, static_cast<int>(std::ceil((hi - lo) / 8)));
  for (double d = lo; d <= hi + 1e-9; d += step) {
    t.push_back({d, fmt::format("1e{}", static_cast<int>(std::lround(d)))});
    if (hi - lo <= 2.0 + 1e-9 && d + 1 <= hi + 1e-9) {
      for (int m : {2, 5}) {
        t.push_back({d + std::log10(m), fmt::format("{}e{}", m, static_cast<int>(std::lround(d)))});
      }
    }
  }
  return t;
}

double WidestLabel(const std::vector<Tick>& ticks) {
  double w = 0;
  for (const auto& t : ticks) w = std::max(w, TextWidth(Utf8Length(t.label)));
  return w;
}

// y ticks that stay at least 18 px apart on a plot area `h` high.
std::vector<Tick> FitYTicks(const Axes& a, int target) {
  if (a.log_y) {
    std::vector<Tick> t = LogTicks(a.y0, a.y1);
    const double span = std::max(a.y1 - a.y0, 1e-300);
    std::vector<Tick> kept;
    double last = -1e300;
    std::sort(t.begin(), t.end(), [](const Tick& x, const Tick& y) { return x.at < y.at; });
    for (const auto& tick : t) {
      const double px = (tick.at - a.y0) / span * a.h;
      const bool decade = tick.label.rfind("1e", 0) == 0;
      if (px - last >= 18 || (decade && kept.empty())) {
        kept.push_back(tick);
        last = px;
      }
    }
    return kept;
  }
  for (int n = target; n >= 1; --n) {
    std::vector<Tick> t = LinearTicks(a.y0, a.y1, n);
    const double span = std::max(a.y1 - a.y0, 1e-300);
    bool ok = true;
    for (size_t i = 1; i < t.size(); ++i) ok = ok && (t[i].at - t[i - 1].at) / span * a.h >= 18;
    if (ok || n == 1) return t;
  }
  return {};
}

// x ticks whose labels do not touch (each label's width plus 12 px between centres).
std::vector<Tick> FitXTicks(double x0, double x1, double w, int target) {
  for (int n = target; n >= 1; --n) {
    std::vector<Tick> t = LinearTicks(x0, x1, n);
    const double span = std::max(x1 - x0, 1e-300);
    bool ok = true;
    for (size_t i = 1; i < t.size(); ++i) {
      const double gap = (t[i].at - t[i - 1].at) / span * w;
      ok = ok &&
           gap >=
               (TextWidth(Utf8Length(t[i].label)) + TextWidth(Utf8Length(t[i - 1].label))) / 2 + 12;
    }
    if (ok || n == 1) return t;
  }
  return {};
}

// Margins for y tick labels at the left and the x tick labels' overhang at the right.
void FitMargins(Frame& f, const std::vector<Tick>& yt, double last_x_label_w) {
  f.left = std::max(kMinLeft, 30 + WidestLabel(yt));
  f.right = std::max(kMinRight, last_x_label_w / 2 + 6);
}

std::string Grid(const Axes& a, const std::vector<Tick>& xt, const std::vector<Tick>& yt) {
  std::string s = "<g class=\"axes\" stroke=\"#ccc\" stroke-width=\"1\">\n";
  for (const auto& x : xt) {
    s += fmt::format("<line x1=\"{0:.1f}\" x2=\"{0:.1f}\" y1=\"{1:.1f}\" y2=\"{2:.1f}\"/>\n",
                     a.X(x.at), a.top, a.top + a.h);
  }
  for (const auto& y : yt) {
    const double py = a.Y(a.log_y ? std::pow(10.0, y.at) : y.at);
    s += fmt::format("<line x1=\"{:.1f}\" x2=\"{:.1f}\" y1=\"{:.1f}\" y2=\"{:.1f}\"/>\n", a.left,
                     a.left + a.w, py, py);
  }
  s += fmt::format(
      "<rect x=\"{}\" y=\"{}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"none\" "
      "stroke=\"#333\"/>\n</g>\n<g class=\"ticks\" fill=\"#333\">\n",
      a.left, a.top, a.w, a.h);
  for (const auto& x : xt) {
    // Low enough that the first one clears the lowest y tick label at the corner.
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"middle\">{}</text>\n",
                     a.X(x.at), a.top + a.h + 20, Escape(x.label));
  }
  for (const auto& y : yt) {
    const double v = a.log_y ? std::pow(10.0, y.at) : y.at;
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" text-anchor=\"end\">{}</text>\n", a.left - 6,
                     a.Y(v) + 4, Escape(y.label));
  }
  return s + "</g>\n";
}

}  // namespace

double TextWidth(size_t chars, double font_px) {
  return std::ceil(0.64 * font_px * static_cast<double>(chars));
}

size_t Utf8Length(const std::string& text) {
  size_t n = 0;
  for (unsigned char c : text) n += (c & 0xC0) != 0x80 ? 1 : 0;
  return n;
}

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
  Frame f;
  f.width = o.width;
  f.height = o.height;
  Axes a{std::numeric_limits<double>::infinity(),
         -std::numeric_limits<double>::infinity(),
         std::numeric_limits<double>::infinity(),
         -std::numeric_limits<double>::infinity(),
         o.log_y,
         0,
         0};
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
  for (const auto& m : o.markers) {
    if (!std::isfinite(m.x)) continue;
    a.x0 = std::min(a.x0, m.x);
    a.x1 = std::max(a.x1, m.x);
  }
  if (!std::isfinite(a.y0)) {
    a.y0 = 0;
    a.y1 = 1;
  }
  if (!std::isfinite(a.x0)) {
    a.x0 = 0;
    a.x1 = 1;
  }
  if (o.log_y) {
    a.y0 = std::floor(a.y0);
    a.y1 = std::max(std::ceil(a.y1), a.y0 + 1);
  } else {
    const double pad = 0.05 * std::max(a.y1 - a.y0, 1e-300);
    a.y0 -= pad;
    a.y1 += pad;
  }
  // The legend's rows (only with several series) set the top margin.
  std::vector<std::string> names, colors, styles;
  for (size_t k = 0; k < series.size(); ++k) {
    names.push_back(series[k].name);
    colors.push_back(Color(series[k].color, k));
    styles.push_back(series[k].line ? "line" : "marker");
  }
  const bool legend = series.size() > 1;
  LegendLayout l;
  if (legend) {
    l = LayoutLegend(names, 10, f.width - 10, LegendTop(o));
    f.top = std::max(kMinTop, l.bottom + 8);
  } else if (!o.caption.empty()) {
    f.top = std::max(kMinTop, 52.0);
  }
  if (f.h() < 60) f.height = f.top + 60 + f.bottom;  // keep a usable plot area
  a.h = f.h();
  std::vector<Tick> yt = FitYTicks(a, 5);
  std::vector<Tick> xt = LinearTicks(a.x0, a.x1, 8);
  FitMargins(f, yt, xt.empty() ? 0 : TextWidth(Utf8Length(xt.back().label)));
  a.w = f.w();
  xt = FitXTicks(a.x0, a.x1, a.w, 8);
  FitMargins(f, yt, xt.empty() ? 0 : TextWidth(Utf8Length(xt.back().label)));
  a.w = f.w();
  a.left = f.left;
  a.top = f.top;
  std::string svg = Open(o, f);
  // The axes' mapping, so a reader can turn pixels back into data: x = x0 + (px - left) / w *
  // (x1 - x0); y (log10 of it on a log axis) = y0 + (top + h - py) / h * (y1 - y0).
  svg += fmt::format(
      "<desc class=\"axes-map\" data-left=\"{}\" data-top=\"{}\" data-w=\"{}\" "
      "data-h=\"{}\" data-x0=\"{}\" data-x1=\"{}\" data-y0=\"{}\" data-y1=\"{}\" "
      "data-log-y=\"{}\">axes</desc>\n",
      a.left, a.top, a.w, a.h, a.x0, a.x1, a.y0, a.y1, o.log_y ? 1 : 0);
  svg += Grid(a, xt, yt);
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const std::string& color = colors[k];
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
        "data-style=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\" points=\"{}\"/>\n",
        Escape(s.name), keep.size(), valid.size(), first, s.line ? "line" : "markers", color,
        s.line ? 1.5 : 0, points);
    if (s.markers) {
      // Open circles: a measured point stays distinct from a line of the same colour.
      for (size_t j : keep) {
        const size_t i = valid[j];
        svg += fmt::format(
            "<circle class=\"marker\" data-series=\"{}\" cx=\"{:.2f}\" "
            "cy=\"{:.2f}\" r=\"3.5\" fill=\"white\" stroke=\"{}\" "
            "stroke-width=\"1.5\"/>\n",
            Escape(s.name), a.X(s.x[i]), a.Y(s.y[i]), color);
      }
    }
  }
  // Vertical markers, labels stacked from the top of the plot area, on the side with room.
  for (size_t k = 0; k < o.markers.size(); ++k) {
    const auto& m = o.markers[k];
    if (!std::isfinite(m.x)) continue;
    const double x = a.X(m.x);
    const double lw = TextWidth(Utf8Length(m.label), 11);
    const bool right = x + 4 + lw <= a.left + a.w - 2;
    svg += fmt::format(
        "<g class=\"vmarker\" data-x=\"{}\"><line x1=\"{:.1f}\" x2=\"{:.1f}\" y1=\"{:.1f}\" "
        "y2=\"{:.1f}\" stroke=\"{}\" stroke-width=\"1.5\" stroke-dasharray=\"5,3\"/>"
        "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\" fill=\"{}\" text-anchor=\"{}\">{}</text>"
        "</g>\n",
        m.x, x, x, a.top, a.top + a.h, m.color, right ? x + 4 : x - 4,
        a.top + 13 + 14 * static_cast<double>(k), m.color, right ? "start" : "end",
        Escape(m.label));
  }
  if (legend) svg += LegendSvg(l, names, colors, styles);
  return svg + "</svg>\n";
}

std::string Histogram(const PlotOptions& o, const std::vector<double>& edges,
                      const std::vector<double>& counts, const std::string& color, double overflow,
                      const std::string& overflow_note) {
  Frame f;
  f.width = o.width;
  f.height = o.height;
  if (!o.caption.empty()) f.top = 52;
  Axes a{
      edges.empty() ? 0 : edges.front(), edges.empty() ? 1 : edges.back(), 0, 1, false, 0, f.h()};
  double top = 0;
  for (double c : counts) top = std::max(top, c);
  // Room above the bars for the overflow label.
  a.y1 = top > 0 ? top * (overflow > 0 ? 1.25 : 1.08) : 1;
  const std::vector<Tick> yt = FitYTicks(a, 5);
  std::vector<Tick> xt = LinearTicks(a.x0, a.x1, 8);
  FitMargins(f, yt, xt.empty() ? 0 : TextWidth(Utf8Length(xt.back().label)));
  xt = FitXTicks(a.x0, a.x1, f.w(), 8);
  FitMargins(f, yt, xt.empty() ? 0 : TextWidth(Utf8Length(xt.back().label)));
  a.w = f.w();
  a.left = f.left;
  a.top = f.top;
  std::string svg = Open(o, f) + Grid(a, xt, yt);
  for (size_t i = 0; i < counts.size() && i + 1 < edges.size(); ++i) {
    const double x0 = a.X(edges[i]), x1 = a.X(edges[i + 1]);
    const double y = a.Y(counts[i]);
    const bool last = i + 1 == counts.size() || i + 2 == edges.size();
    svg += fmt::format(
        "<rect class=\"bar\" data-count=\"{}\" data-from=\"{}\" data-to=\"{}\"{} "
        "x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\" "
        "fill=\"{}\"/>\n",
        counts[i], edges[i], edges[i + 1],
        last && overflow > 0 ? fmt::format(" data-overflow=\"{}\"", overflow) : "", x0 + 0.5, y,
        std::max(0.5, x1 - x0 - 1), a.top + a.h - y,
        last && overflow > 0 ? std::string("#c62828") : Color(color, 0));
  }
  if (overflow > 0 && edges.size() >= 2) {
    const std::string text =
        fmt::format("last bin: + {:.0f} beyond {}{}", overflow, Num(edges.back()),
                    overflow_note.empty() ? "" : " " + overflow_note);
    svg += fmt::format(
        "<text class=\"overflow-label\" x=\"{:.1f}\" y=\"{:.1f}\" "
        "text-anchor=\"end\" font-size=\"11\" fill=\"#c62828\" "
        "data-overflow=\"{}\">{} ▸</text>\n",
        a.left + a.w - 4, a.top + 14, overflow, Escape(text));
  }
  return svg + "</svg>\n";
}

std::string BarChart(const PlotOptions& o, const std::vector<std::string>& categories,
                     const std::vector<Series>& series) {
  Frame f;
  f.width = o.width;
  f.height = o.height;
  std::vector<std::string> names, colors;
  for (size_t j = 0; j < series.size(); ++j) {
    names.push_back(series[j].name);
    colors.push_back(Color(series[j].color, j));
  }
  LegendLayout l;
  if (!series.empty()) {
    l = LayoutLegend(names, 10, f.width - 10, LegendTop(o));
    f.top = std::max(kMinTop, l.bottom + 8);
  }
  double top = 0;
  for (const Series& s : series) {
    for (double v : s.y) top = std::max(top, v);
  }
  // Category labels: horizontal when they fit their group, else vertical (every k-th one when
  // even that is too dense); the bottom margin takes the longest.
  size_t longest = 0;
  for (const auto& c : categories) longest = std::max(longest, Utf8Length(c));
  const double ncat = std::max<double>(1, static_cast<double>(categories.size()));
  const double group0 = (f.width - kMinLeft - kMinRight) / ncat;
  const bool horizontal = TextWidth(longest, 10) + 6 <= group0;
  const size_t every =
      horizontal ? 1 : static_cast<size_t>(std::ceil(16.0 / std::max(group0, 1e-9)));
  f.bottom = horizontal
                 ? kBottom
                 : std::max(kBottom, TextWidth(longest, 10) + 24 + (o.x_label.empty() ? 0 : 16));
  if (f.h() < 100) f.height = f.top + 100 + f.bottom;
  Axes a{0, ncat, 0, 1, false, 0, f.h()};
  a.y1 = top > 0 ? top * 1.1 : 1;
  const std::vector<Tick> yt = FitYTicks(a, 5);
  FitMargins(f, yt, 0);
  a.w = f.w();
  a.left = f.left;
  a.top = f.top;
  std::string svg = Open(o, f) + Grid(a, {}, yt);
  const double group = a.w / ncat;
  const double bar = 0.8 * group / std::max<double>(1, static_cast<double>(series.size()));
  for (size_t i = 0; i < categories.size(); ++i) {
    const double gx = a.left + static_cast<double>(i) * group;
    for (size_t j = 0; j < series.size(); ++j) {
      const double v = i < series[j].y.size() ? series[j].y[i] : 0.0;
      const double y = a.Y(v);
      svg += fmt::format(
          "<rect class=\"bar\" data-category=\"{}\" data-series=\"{}\" "
          "data-value=\"{}\" x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" "
          "height=\"{:.2f}\" fill=\"{}\"/>\n",
          Escape(categories[i]), Escape(series[j].name), v,
          gx + 0.1 * group + static_cast<double>(j) * bar, y, bar, a.top + a.h - y, colors[j]);
    }
    if (i % every != 0) continue;
    const double cx = gx + group / 2, cy = a.top + a.h + 14;
    if (horizontal) {
      svg += fmt::format(
          "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" "
          "text-anchor=\"middle\">{}</text>\n",
          cx, cy, Escape(categories[i]));
    } else {
      svg += fmt::format(
          "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" text-anchor=\"end\" "
          "transform=\"rotate(-90 {:.1f} {:.1f})\">{}</text>\n",
          cx + 4, a.top + a.h + 6, cx + 4, a.top + a.h + 6, Escape(categories[i]));
    }
  }
  if (!series.empty()) svg += LegendSvg(l, names, colors, {});
  return svg + "</svg>\n";
}

std::string Timeline(const PlotOptions& o, double begin, double end,
                     const std::vector<TimelineEvent>& events) {
  std::vector<std::string> lanes;
  for (const auto& e : events) {
    if (std::find(lanes.begin(), lanes.end(), e.lane) == lanes.end()) lanes.push_back(e.lane);
  }
  Frame f;
  f.width = o.width;
  f.height = o.height;
  if (!o.caption.empty()) f.top = 52;
  double lane_w = 0;
  for (const auto& l : lanes) lane_w = std::max(lane_w, TextWidth(Utf8Length(l), 11));
  Axes a{begin, end > begin ? end : begin + 1, 0, 1, false, 0, 0};
  std::vector<Tick> xt = LinearTicks(a.x0, a.x1, 8);
  f.left = std::max(kMinLeft, 30 + lane_w);
  f.right = std::max(kMinRight, TextWidth(xt.empty() ? 0 : Utf8Length(xt.back().label)) / 2 + 6);
  a.w = f.w();
  a.left = f.left;
  xt = FitXTicks(a.x0, a.x1, a.w, 8);
  // Labels in rows per lane so none overlaps another: each label takes the first row where it
  // fits after the previous one, to the right of its marker (to the left near the right edge).
  struct Placed {
    double x_text;
    bool anchor_end;
    size_t row;
  };
  std::vector<Placed> placed(events.size());
  std::vector<size_t> rows(lanes.size(), 1);
  std::vector<std::vector<double>> row_end(lanes.size());
  std::vector<size_t> order(events.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t p, size_t q) { return events[p].at < events[q].at; });
  for (size_t k : order) {
    const auto& e = events[k];
    const size_t l =
        static_cast<size_t>(std::find(lanes.begin(), lanes.end(), e.lane) - lanes.begin());
    const double x = a.X(std::clamp(e.at, a.x0, a.x1));
    const double lw = TextWidth(Utf8Length(e.label), 10);
    const bool anchor_end = x + 5 + lw > f.width - 4;
    const double from = anchor_end ? x - 5 - lw : x + 5;
    const double to = anchor_end ? x - 5 : x + 5 + lw;
    size_t r = 0;
    auto& ends = row_end[l];
    while (r < ends.size() && ends[r] + 4 > from) ++r;
    if (r == ends.size()) ends.push_back(0);
    ends[r] = to;
    rows[l] = std::max(rows[l], r + 1);
    placed[k] = {anchor_end ? x - 5 : x + 5, anchor_end, r};
  }
  std::vector<double> lane_top(lanes.size()), lane_h(lanes.size());
  double y = f.top;
  for (size_t l = 0; l < lanes.size(); ++l) {
    lane_h[l] = std::max(36.0, 14.0 * static_cast<double>(rows[l]) + 18);
    lane_top[l] = y;
    y += lane_h[l];
  }
  const double needed = y - f.top;
  if (needed > f.h()) f.height = f.top + needed + f.bottom;
  a.h = f.h();
  a.top = f.top;
  std::string svg = Open(o, f) + Grid(a, xt, {});
  for (size_t l = 0; l < lanes.size(); ++l) {
    svg += fmt::format(
        "<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\" font-size=\"11\">{}"
        "</text>\n",
        a.left - 6, lane_top[l] + lane_h[l] - 8, Escape(lanes[l]));
  }
  for (size_t k = 0; k < events.size(); ++k) {
    const auto& e = events[k];
    const auto l =
        static_cast<size_t>(std::find(lanes.begin(), lanes.end(), e.lane) - lanes.begin());
    const double x = a.X(std::clamp(e.at, a.x0, a.x1));
    const double base = lane_top[l] + lane_h[l] - 8;  // the marker's line
    const double ty = base - 10 - 14.0 * static_cast<double>(placed[k].row);
    svg += fmt::format(
        "<g class=\"event\" data-at=\"{}\" data-lane=\"{}\"><line x1=\"{:.1f}\" "
        "x2=\"{:.1f}\" y1=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\"/>"
        "<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"4\" fill=\"{}\"/>"
        "<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" text-anchor=\"{}\">{}</text></g>\n",
        e.at, Escape(e.lane), x, x, lane_top[l] + 4, base + 4, Color("", l), x, base - 4,
        Color("", l), placed[k].x_text, ty, placed[k].anchor_end ? "end" : "start",
        Escape(e.label));
  }
  return svg + "</svg>\n";
}

}  // namespace dofc::report
