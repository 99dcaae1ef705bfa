#include "report/html_report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "report/svg_plot.hpp"

namespace dofc::report {
namespace {

using nlohmann::json;

std::string Text(const json& j) {
  if (j.is_string()) return j.get<std::string>();
  if (j.is_null()) return "—";
  if (j.is_number_float()) return fmt::format("{:.6g}", j.get<double>());
  return j.dump();
}

double Num(const json& j, const char* key, double fallback = 0.0) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

// A table; `head` empty: none (no blank header row).
std::string Table(const std::vector<std::string>& head,
                  const std::vector<std::vector<std::string>>& rows, const std::string& id) {
  std::string s = fmt::format("<table id=\"{}\">", id);
  if (!head.empty()) {
    s += "<tr>";
    for (const auto& h : head) s += "<th>" + Escape(h) + "</th>";
    s += "</tr>";
  }
  s += "\n";
  for (const auto& r : rows) {
    s += "<tr>";
    for (const auto& c : r) s += "<td>" + Escape(c) + "</td>";
    s += "</tr>\n";
  }
  return s + "</table>\n";
}

// A list of numbers as text: "0.05, 0.025".
std::string List(const json& v) {
  if (!v.is_array()) return Text(v);
  std::string out;
  for (const auto& x : v) out += (out.empty() ? "" : ", ") + Text(x);
  return out;
}

// The design targets in words (report.json `design`), never raw JSON.
std::string DesignTargets(const json& design) {
  if (!design.is_object()) return Text(design);
  std::vector<std::string> parts;
  auto add = [&](const char* key, const char* what) {
    const json v = design.value(key, json());
    if (v.is_array() && !v.empty()) parts.push_back(fmt::format("{} {}", what, List(v)));
  };
  add("added_damping", "added damping ratios");
  add("rate_diag", "Λ* [1/s]");
  add("displacement_diag", "Ω̄ [1/s²]");
  if (parts.empty()) return "—";
  std::string out;
  for (const auto& p : parts) out += (out.empty() ? "" : "; ") + p;
  return out;
}

// p50 / p99 / max of report.json loop.latency_us, "n/a" for each without a sample.
std::string LatencyCell(const json& lat) {
  const bool none = !lat.is_object() || (lat.contains("samples") && lat["samples"].is_number() &&
                                         lat["samples"].get<double>() <= 0.0);
  auto one = [&](const char* key) {
    if (none || !lat.contains(key) || !lat[key].is_number()) return std::string("n/a");
    return fmt::format("{:.0f}", lat[key].get<double>());
  };
  return fmt::format("{} / {} / {}", one("p50"), one("p99"), one("max"));
}

std::string Summary(const RunData& d) {
  const json& r = d.report;
  const json& loop = r.value("loop", json::object());
  std::vector<std::vector<std::string>> rows = {
      {"scenario", Text(r.value("scenario", json()))},
      {"stations", List(r.value("stations", json()))},
      {"design targets", DesignTargets(r.value("design", json()))},
      {"certificate", Text(r.value("certificate", json::object()).value("basis", json()))},
      {"clock", Text(loop.value("mode", json())) + ", " + Text(loop.value("rate_hz", json())) +
                    " Hz, " + Text(loop.value("steps", json())) + " steps"},
      {"energy [J]", fmt::format("{:.6g} → {:.6g}", Num(r.value("energy", json()), "initial"),
                                 Num(r.value("energy", json()), "final"))},
      {"latency p50 / p99 / max [µs]", LatencyCell(loop.value("latency_us", json()))},
      {"late / missing / held / too old",
       fmt::format("{} / {} / {} / {}", Text(loop.value("late", json())),
                   Text(loop.value("missing", json())), Text(loop.value("held", json())),
                   Text(loop.value("too_old", json())))},
      {"sampled spectral radius", Text(r.value("sampled_spectral_radius", json()))}};
  return Table({}, rows, "summary");
}

// The run's verdict in words a reader cannot miss: what was predicted, what was observed, and
// whether they agree; red when the plant diverged or tripped, amber when they disagree.
std::string VerdictBanner(const RunData& d) {
  const json v = d.report.value("verdict", json::object());
  if (!v.is_object() || !v.contains("observed")) return "";
  const std::string observed = Text(v["observed"]);
  const bool failed = observed == "diverged" || observed == "interlocked";
  const bool disagree = v.value("agrees", json()).is_boolean() && !v["agrees"].get<bool>();
  const char* color = failed ? "#b71c1c" : disagree || observed == "interrupted" ? "#e65100"
                                                                                   : "#1b5e20";
  std::string headline;
  if (observed == "decaying") headline = "STABLE: the structure's energy decayed";
  else if (observed == "diverged") headline = "DIVERGED: the plant went unstable";
  else if (observed == "interlocked") headline = "INTERLOCKED: the plant's safety limit tripped";
  else if (observed == "interrupted") headline = "INTERRUPTED: the run did not finish";
  else if (observed == "at_rest") headline = "NOTHING TO OBSERVE: the structure stayed at rest";
  else headline = "NOT DECAYING: the energy neither decayed nor grew";
  const std::string prediction = v.value("predicted_stable", false)
                                     ? "predicted stable"
                                     : "predicted unstable";
  const std::string agreement = !v.value("agrees", json()).is_boolean() ? "nothing to compare"
                                : v["agrees"].get<bool>() ? "the observation agrees"
                                                          : "the observation DISAGREES";
  return fmt::format(
      "<div id=\"verdict\" data-observed=\"{}\" style=\"border:3px solid {};background:{}1a;"
      "padding:10px 14px;margin:12px 0\"><div style=\"font-size:20px;font-weight:bold;color:{}\">"
      "{}</div><div>{}; {}.{}</div><div>{}</div></div>\n",
      Escape(observed), color, color, color, Escape(headline), Escape(prediction),
      Escape(agreement),
      v.value("step", json()).is_number() ? Escape(fmt::format(" At step {}.", Text(v["step"])))
                                          : "",
      Escape(Text(v.value("reason", json()))));
}

std::string Damping(const RunData& d) {
  std::vector<std::vector<std::string>> rows;
  for (const auto& m : d.report.value("modes", json::array())) {
    const bool measured = m.value("measured_damping_ratio", json()).is_number();
    rows.push_back({Text(m["mode"]), fmt::format("{:.4f}", Num(m, "frequency")),
                    fmt::format("{:.5f}", Num(m, "continuous_damping_ratio")),
                    fmt::format("{:.5f}", Num(m, "predicted_damping_ratio")),
                    measured ? fmt::format("{:.5f}", Num(m, "measured_damping_ratio"))
                             : "n/a: " + Text(m.value("measured_note", json()))});
  }
  std::string html =
      Table({"mode", "ω [rad/s]", "ζ continuous", "ζ predicted (sampled)", "ζ measured"}, rows,
            "damping");
  // A degraded run (a crash, a cut link: several gain epochs) is compared with the undegraded
  // prediction; say so, and what the measurement is.
  const json epochs = d.report.value("epochs", json::array());
  const json faults = d.report.value("faults", json::array());
  if ((epochs.is_array() && epochs.size() > 1) || (faults.is_array() && !faults.empty())) {
    const std::string method = Text(d.report.value("measured_method", json("envelope")));
    html += fmt::format(
        "<p id=\"damping-note\">This run had {} fault event(s) and {} gain epoch(s): the "
        "prediction is the undegraded design's loop; the measurement ({}) is taken over the whole "
        "run, degraded epochs included, so the two are not expected to agree.</p>\n",
        faults.is_array() ? faults.size() : 0, epochs.is_array() ? epochs.size() : 0,
        Escape(method == "envelope" ? "each mode's energy envelope" : method));
  }
  return html;
}

std::string Nodes(const RunData& d) {
  std::vector<std::vector<std::string>> rows;
  const json hosts = d.report.value("hosts", json::object());
  const json addresses = hosts.value("netns", json::object()).value("nodes", json::object());
  const json links = hosts.value("links", json::object());
  for (const auto& n : d.report.value("nodes", json::array())) {
    const std::string name = n["name"].get<std::string>();
    const json a = addresses.value(name, json::object());
    const json l = links.value(name, json::object());
    rows.push_back({Text(n["name"]), Text(n["pid"]), Text(n["exit_code"]),
                    a.contains("address") ? Text(a["address"]) : "127.0.0.1",
                    l.contains("tx_packets")
                        ? fmt::format("{} / {}", Text(l["tx_packets"]), Text(l["rx_packets"]))
                        : "–"});
  }
  std::string html =
      Table({"node", "pid", "exit code", "address", "packets sent / received"}, rows, "nodes");
  const json sec = d.report.value("security", json::object());
  if (sec.value("enabled", false)) {
    const json p = sec.value("participants", json::object());
    const json c = sec.value("command_authority", json::object());
    html += Table(
        {"DDS Security", ""},
        {{"participants discovered / matched",
          fmt::format("{} / {}", Text(p.value("discovered", json())),
                      Text(p.value("matched", json())))},
         {"participants refused (never matched)", Text(p.value("rejected_participants", json()))},
         {"commands refused (wrong station for the writer's partition)",
          Text(c.value("rejected", json()))}},
        "security");
  }
  return html;
}

// report.json network.refused {topic: {reason: count}} and, per writer, refused_writers.
std::string Refusals(const RunData& d) {
  const json network = d.report.value("network", json::object());
  const json refused = network.value("refused", json::object());
  if (refused.empty()) return "<p id=\"refused\">No sample was refused.</p>\n";
  std::vector<std::vector<std::string>> rows;
  for (const auto& [topic, reasons] : refused.items()) {
    for (const auto& [reason, count] : reasons.items()) rows.push_back({topic, reason, Text(count)});
  }
  std::string html = Table({"topic", "reason", "samples refused"}, rows, "refused");
  std::vector<std::vector<std::string>> writers;
  const json by_writer = network.value("refused_writers", json::array());
  for (const auto& w : by_writer) {
    writers.push_back({Text(w.value("node", json())), Text(w.value("topic", json())),
                       Text(w.value("reason", json())), Text(w.value("writer", json())),
                       Text(w.value("partition", json())), Text(w.value("count", json()))});
  }
  return html + Table({"refused by", "topic", "reason", "writer (GUID)", "partition", "samples"},
                      writers, "refused-writers");
}

// Every mode on one scale; each of the first kOwnScale on its own scale, the caption saying
// which are shown.
std::string ModalFigures(const RunData& d) {
  constexpr size_t kOwnScale = 10;
  std::vector<Series> all;
  const size_t modes = d.modal.size();
  for (size_t i = 0; i < modes; ++i) {
    all.push_back(Line(fmt::format("x{}", i + 1), d.time_s, d.modal[i]));
  }
  PlotOptions same = Plot("fig-modes-same", "Modal responses on one scale (thesis Fig. 2.3)",
                          "time [s]", "modal displacement [m√kg]");
  same.caption = fmt::format("all {} simulated modes", modes);
  const size_t shown = std::min(modes, kOwnScale);
  std::string own =
      fmt::format("<div id=\"fig-modes-own\" data-shown=\"{}\" data-modes=\"{}\">\n", shown, modes);
  if (shown < modes) {
    own += fmt::format(
        "<p class=\"caption\">Modes 1–{} of {} on their own scale; modes {}–{} "
        "are drawn in the figure above and are in trajectory.csv.</p>\n",
        shown, modes, shown + 1, modes);
  }
  for (size_t i = 0; i < shown; ++i) {
    own += LinePlot(Plot(fmt::format("fig-mode-{}", i + 1),
                         fmt::format("Mode {} on its own scale", i + 1), "time [s]",
                         fmt::format("x{} [m√kg]", i + 1), 170),
                    {Line(fmt::format("x{}", i + 1), d.time_s, d.modal[i])});
  }
  own += "</div>\n";
  if (modes > 12) same.height = 300 + 16 * std::ceil(static_cast<double>(modes) / 12.0);
  return LinePlot(same, all) + "<h3>Each mode on its own scale (Fig. 2.4)</h3>\n" + own;
}

std::string LatencyFigure(const RunData& d) {
  const json h = d.plant.value("latency_histogram_us", json::object());
  std::vector<double> edges = h.value("edges", std::vector<double>{0, 1});
  std::vector<double> counts = h.value("counts", std::vector<double>{0});
  // The last bin also holds everything beyond the last edge: labelled with the count and max.
  const double beyond = h.value("beyond_last_edge", 0.0);
  const json lat = d.report.value("loop", json::object()).value("latency_us", json::object());
  const std::string note = lat.is_object() && lat.contains("max") && lat["max"].is_number()
                               ? fmt::format("µs (max {:.0f} µs)", lat["max"].get<double>())
                               : "µs";
  PlotOptions o =
      Plot("fig-latency", "Sample → command latency at the plant", "latency [µs]", "commands");
  if (counts.size() == 1 && counts[0] == 0) o.caption = "no latency sample (n/a)";
  return Histogram(o, edges, counts, "", beyond, note);
}

std::string AgeFigure(const RunData& d) {
  const json age = d.report.value("network", json::object()).value("command_age_steps", json());
  const std::vector<double> hist = age.is_object() ? age.value("histogram", std::vector<double>{})
                                                   : std::vector<double>{};
  std::vector<double> edges;
  for (size_t i = 0; i <= hist.size(); ++i) edges.push_back(static_cast<double>(i) - 0.5);
  return Histogram(Plot("fig-age", "Age of the applied commands (data-age discipline)",
                        "age [steps]", "commands"),
                   edges.size() > 1 ? edges : std::vector<double>{-0.5, 0.5},
                   hist.empty() ? std::vector<double>{0} : hist, "#2ca02c");
}

std::string LossFigure(const RunData& d) {
  std::vector<std::string> cats;
  Series injected = Line("injected drops", {}, {}, "#d62728");
  Series never = Line("never arrived", {}, {}, "#7f7f7f");
  Series delayed = Line("delayed", {}, {}, "#ff7f0e");
  for (const auto& l : d.report.value("network", json::object()).value("links", json::array())) {
    cats.push_back(fmt::format("{}→{} {}", Text(l["from"]), Text(l["to"]),
                               Text(l["topic"]).substr(5)));
    injected.y.push_back(Num(l.value("injected_dropped", json()), "total"));
    never.y.push_back(Num(l, "not_arrived"));
    delayed.y.push_back(Num(l, "delayed"));
  }
  double any = 0;
  for (const auto* s : {&injected, &never, &delayed}) {
    for (double v : s->y) any += v;
  }
  if (cats.empty() || any == 0) {
    // An empty 0-1 chart says nothing: say it in words.
    return fmt::format(
        "<p id=\"fig-loss\" class=\"no-figure\" data-links=\"{}\">{}</p>\n", cats.size(),
        cats.empty() ? "No link counters: no fault injection in this run (a crash or a cut link "
                       "is in the timeline below)."
                     : fmt::format("No injected drop, no delay and no sample that never arrived "
                                   "on any of the {} links.",
                                   cats.size()));
  }
  return BarChart(Plot("fig-loss", "Loss and delay per link and topic (injected ≠ lost in DDS)",
                       "", "samples", 340),
                  cats, {injected, never, delayed});
}

// Faults, epochs, watchdog events and fault windows on the run's time axis [s], as every other
// figure.
std::string TimelineFigure(const RunData& d) {
  std::vector<TimelineEvent> ev;
  const json& r = d.report;
  const double rate = Num(r.value("loop", json()), "rate_hz", 0);
  const double period = rate > 0 ? 1.0 / rate : 1.0;
  const double steps = Num(r.value("loop", json()), "steps", 1);
  for (const auto& e : r.value("epochs", json::array())) {
    ev.push_back(
        {Num(e, "first_step") * period, "epochs",
         fmt::format("epoch {} {{{}}}", Text(e["epoch"]), List(e.value("stations", json())))});
  }
  for (const auto& f : r.value("faults", json::array())) {
    ev.push_back({Num(f, "step") * period, "faults", Text(f["event"]) + " " + Text(f["node"])});
  }
  for (const auto& e : r.value("loop", json()).value("events", json::array())) {
    ev.push_back(
        {Num(e, "step") * period, "watchdog", Text(e["event"]) + " " + Text(e["station"])});
  }
  for (const auto& w : d.report.value("fault_windows", json::array())) {
    ev.push_back({Num(w, "start_s"), "network", Text(w["what"]) + " from"});
    if (w.contains("end_s") && w["end_s"].is_number()) {
      ev.push_back({Num(w, "end_s"), "network", Text(w["what"]) + " until"});
    }
  }
  return Timeline(
      Plot("fig-timeline", "Faults, gain epochs and watchdog events", "time [s]", "", 220), 0,
      steps * period, ev);
}

}  // namespace

std::string HtmlReport(const RunData& d) {
  std::vector<double> e = d.energy;
  const PlotOptions energy =
      Plot("fig-energy", "Total energy (thesis eq. 2.66, Fig. 2.2)", "time [s]", "E [J]", 300, true);
  std::vector<Series> forces;
  const json stations = d.report.value("stations", json::array());
  for (size_t i = 0; i < d.force.size(); ++i) {
    forces.push_back(Line(i < stations.size() ? "u at " + Text(stations[i]) : fmt::format("u{}", i),
                          d.time_s, d.force[i]));
  }
  const PlotOptions fo = Plot("fig-forces", "Applied actuator forces", "time [s]", "force [N]");
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>dofc report: " +
      Escape(Text(d.report.value("scenario", json()))) +
      "</title>\n<style>body{font-family:'DejaVu Sans',sans-serif;margin:24px;color:#222;"
      "max-width:1100px}h1{font-size:22px}h2{font-size:17px;margin-top:28px;border-bottom:1px "
      "solid #ddd}table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;"
      "padding:3px 8px;font-size:13px;text-align:left}th{background:#f3f3f3}svg.figure{display:"
      "block;margin:8px 0}</style>\n</head><body>\n";
  html += "<h1>dofc testbed report — " + Escape(Text(d.report.value("scenario", json()))) +
          "</h1>\n" + VerdictBanner(d) + "<h2>Run</h2>\n" + Summary(d);
  html += "<h2>Damping per mode: predicted vs measured</h2>\n" + Damping(d);
  html += "<p>" + Escape(Text(d.report.value("modes_method", json()))) + "</p>\n";
  html += "<h2>Energy</h2>\n" + LinePlot(energy, {Line("E(t)", d.time_s, e)});
  html += "<h2>Modal responses</h2>\n" + ModalFigures(d);
  html += "<h2>Actuator forces</h2>\n" + LinePlot(fo, forces);
  html += "<h2>Latency and data age</h2>\n" + LatencyFigure(d) + AgeFigure(d);
  html += "<h2>Network: loss per link</h2>\n" + LossFigure(d);
  html += "<h2>Network: refused samples</h2>\n" + Refusals(d);
  html += "<h2>Faults and epochs</h2>\n" + TimelineFigure(d);
  html += "<h2>Nodes</h2>\n" + Nodes(d);
  html += "</body></html>\n";
  return html;
}

nlohmann::json HistogramJson(std::vector<double> v) {
  nlohmann::json h = {{"edges", nlohmann::json::array()}, {"counts", nlohmann::json::array()}};
  if (v.empty()) return h;
  std::sort(v.begin(), v.end());
  const double top =
      std::max(1.2 * v[std::min(v.size() - 1, static_cast<size_t>(0.999 * static_cast<double>(v.size())))], 1e-9);
  const int n = 40;
  std::vector<uint64_t> counts(n, 0);
  for (double x : v) {
    ++counts[static_cast<size_t>(std::clamp(x / top * n, 0.0, n - 1.0))];
  }
  for (int i = 0; i <= n; ++i) h["edges"].push_back(top * i / n);
  h["counts"] = counts;
  h["beyond_last_edge"] = static_cast<uint64_t>(
      v.end() - std::upper_bound(v.begin(), v.end(), top));
  return h;
}

void WriteHtmlReport(const RunData& data, const std::string& path) {
  std::ofstream f(path);
  if (!f) {
    throw std::runtime_error(
        fmt::format("report: cannot write '{}': {}", path, std::strerror(errno)));
  }
  f << HtmlReport(data);
  if (!f) throw std::runtime_error(fmt::format("report: writing '{}' failed", path));
}

}  // namespace dofc::report
